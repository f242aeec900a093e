"""Skills as plugins: one object per skill, and the registry that finds them.

A ``Skill`` bundles what the planner and the robot need to use a manipulation skill: the
name and arity of its PDDL action, its primitive (how a 6-D action moves the robot), its
success predicate, its action bounds and its policies (a scripted heuristic; a learned
checkpoint when one exists). ``Skill.execute`` checks the call, clips the action into
the bounds and then runs the primitive.

Skills are found through the entry-point group ``atr_tamp.skills``: a plugin package
declares, in its own ``pyproject.toml``,

    [project.entry-points."atr_tamp.skills"]
    my-skill = "my_package.my_module:skill"

where ``skill`` is a ``Skill`` (or a function returning one). The built-in skills in
``skills/`` register exactly like that. Scripts may also call ``register_skill``. Every
skill is checked when it is registered; a bad one raises ``SkillError`` naming it. A
plugin that fails to load is reported (``SkillRegistry.failures``), and only asking for
its skill fails: the other skills work. The registry is the one list of skills, and
the package's only global mutable state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from atr_tamp.pddl import Domain

if TYPE_CHECKING:
    import numpy as np

#: The entry-point group that plugins register skills under.
ENTRY_POINT_GROUP = "atr_tamp.skills"
#: Length of a skill's action: two 3-D end-effector positions.
ACTION_SIZE = 6


@dataclass(frozen=True)
class ActionBounds:
    """Box bounds on a skill's 6-D action ``(p_i, p_j)``."""

    low: tuple[float, ...]
    high: tuple[float, ...]

    def clip(self, action: np.ndarray) -> tuple[np.ndarray, bool]:
        """Return the action clipped into the bounds and whether clipping changed it."""
        import numpy as np  # here: symbolic planning reads the registry without numpy

        action = np.asarray(action, dtype=float).reshape(6)
        clipped = np.clip(action, self.low, self.high)
        return clipped, bool(np.any(clipped != action))

    def contains(self, action: np.ndarray) -> bool:
        """Return whether ``action`` lies inside the bounds."""
        import numpy as np

        action = np.asarray(action, dtype=float).reshape(6)
        return bool(np.all(action >= self.low) and np.all(action <= self.high))



class SkillError(ValueError):
    """A skill that breaks the plugin contract, or a call that breaks the skill's."""


Primitive = Callable[..., Any]
"""``primitive(world, arm, i, j, action) -> Outcome``: run the skill's motion on the
handles of ``atr_tamp.plugin`` (``SkillWorld``, ``Arm``)."""
SuccessPredicate = Callable[..., Any]
"""``succeeded(before, world, i, j) -> bool | Verdict``: checked on top of the PDDL
effect; ``before`` is the scene graph perceived before execution, ``world`` the
``SkillWorld`` after it."""
ScriptedPolicy = Callable[..., "np.ndarray"]
"""``policy(world, i, j) -> action``: a heuristic that may read the simulator's truth."""


@dataclass(frozen=True, kw_only=True)
class Skill:
    """A manipulation skill: its PDDL action, primitive, bounds, success check and policies.

    The PDDL action named ``name`` (in the tabletop domain, or in ``domain``) says what
    the skill needs and achieves: its parameters' types are the target types, its effect
    on them the goal that the success check asks perception for (see
    ``atr_tamp.skill_action``).
    """

    name: str
    """The PDDL action this skill executes, e.g. ``place-onto``."""
    primitive: Primitive
    """Runs the motion for an action already validated and clipped."""
    bounds: ActionBounds
    """Bounds of the 6-D action; actions outside are clipped."""
    succeeded: SuccessPredicate | None = None
    """A check beyond the action's effect and the shared physical checks; None adds none."""
    scripted_policy: ScriptedPolicy | None = None
    """A heuristic policy (an oracle), to bootstrap data when asked and for tests."""
    arity: int = 2
    """Number of PDDL parameters: the target objects (i, j)."""
    checkpoint: Path | None = None
    """A trained policy checkpoint, when one ships with the skill."""
    domain: Path | None = None
    """A PDDL fragment declaring the action, for skills beyond the tabletop domain."""
    problems: Path | None = None
    """A folder of single-step problems (``*.pddl``) that training and evaluation run
    the skill on; None uses atr-tamp's ``problems/single_step/<name>/`` when it exists."""
    description: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def execute(self, world: Any, arm: Any, i: str, j: str, action: np.ndarray,
                view: Any = None) -> Any:
        """Check the call, clip the action into the bounds and run the primitive.

        Args:
            world: The simulated world (a ``World``).
            arm: Its arm (a ``Panda``).
            i: The first target object.
            j: The second target object.
            action: The 6-D action ``(p_i, p_j)``.
            view: The world handle the primitive reads (a ``SkillWorld``): perception's
                estimates in the environment and the closed loop
                (``atr_tamp.sim.handles.perceived_view``); None reads the simulator's
                truth (for tests of a primitive's geometry).

        Returns:
            The primitive's outcome; its ``clipped`` flag also reports clipping here.
            Targets the skill's action cannot take (types its parameters exclude), or
            that the view does not see, give a failed outcome without a motion.

        Raises:
            SkillError: if an object is unknown, the targets coincide, or the action has
                the wrong size or non-finite entries.
        """
        from atr_tamp.sim.handles import handles
        from atr_tamp.sim.motions import Outcome

        for role, name in (("i", i), ("j", j)):
            if name != "table" and name not in world.objects:
                known = ", ".join(sorted(world.objects)) or "none"
                raise SkillError(f"{self.name}: target {role}={name!r} is not in the world "
                                 f"(objects: {known})")
        if i == j:
            raise SkillError(f"{self.name}: the two targets must differ, got {i!r} twice")
        import numpy as np

        values = np.asarray(action, dtype=float)
        if values.size != ACTION_SIZE:
            raise SkillError(f"{self.name}: an action has {ACTION_SIZE} numbers "
                             f"(p_i and p_j), got {values.size}")
        if not np.all(np.isfinite(values)):
            raise SkillError(f"{self.name}: the action has non-finite entries: {values}")
        clipped, was_clipped = self.bounds.clip(values)
        problem = self.target_problem(world, i, j)
        if not problem and view is not None:
            unseen = [name for name in (i, j) if name != "table" and name not in view.objects]
            if unseen:
                problem = f"{self.name}: the camera does not see {', '.join(unseen)}"
        if problem:
            return Outcome(False, was_clipped, clipped, 0, problem)
        world_view, arm_view = handles(world, arm, view)
        outcome = self.primitive(world_view, arm_view, i, j, clipped)
        if was_clipped and hasattr(outcome, "clipped"):
            outcome.clipped = True
        return outcome

    def target_problem(self, world: Any, i: str, j: str) -> str:
        """Return why the skill's action cannot take ``(i, j)`` in ``world``, or ''."""
        from atr_tamp.skill_action import skill_action

        types = {name: obj.type for name, obj in world.objects.items()}
        types["table"] = "table"
        return skill_action(self).target_problem(types, i, j)

    def scripted_action(self, world: Any, i: str, j: str, view: Any = None) -> np.ndarray:
        """Return the scripted policy's action for ``(i, j)``, clipped into the bounds.

        The scripted policy is an oracle: it reads the simulator's truth. Its offsets
        are from the objects' true reference points; with ``view`` (perception's
        estimates, which the primitive will act on) they are re-expressed from the
        view's, so that the action points where the oracle meant. Targets the action
        cannot take get the neutral action (zeros, clipped).

        Raises:
            SkillError: If the skill has no scripted policy.
        """
        import numpy as np

        from atr_tamp.sim.handles import SkillWorld
        from atr_tamp.sim.motions import reference_point

        if self.scripted_policy is None:
            raise SkillError(f"{self.name} has no scripted policy")
        if self.target_problem(world, i, j):
            return self.bounds.clip(np.zeros(ACTION_SIZE))[0]
        truth = SkillWorld(world)
        action = np.asarray(self.scripted_policy(truth, i, j), dtype=float).copy()
        if view is not None and view.perceived:
            for name, part in ((i, slice(0, 3)), (j, slice(3, 6))):
                if name in view.objects or name == "table":
                    action[part] += reference_point(truth, name) - reference_point(view, name)
        return self.bounds.clip(action)[0]


def _check(skill: Any, origin: str) -> Skill:
    """Return ``skill`` if it keeps the plugin contract; raise SkillError naming ``origin``."""
    if not isinstance(skill, Skill):
        raise SkillError(f"skill plugin {origin} gave {type(skill).__name__}, not an "
                         f"atr_tamp.plugin.Skill")
    problems = []
    if not skill.name or skill.name != skill.name.lower() or " " in skill.name:
        problems.append(f"its name {skill.name!r} is not a lowercase PDDL action name")
    if not callable(skill.primitive):
        problems.append("its primitive is not callable")
    for field_name in ("succeeded", "scripted_policy"):
        value = getattr(skill, field_name)
        if value is not None and not callable(value):
            problems.append(f"its {field_name} is neither callable nor None")
    if not isinstance(skill.bounds, ActionBounds) or len(skill.bounds.low) != ACTION_SIZE or len(
            skill.bounds.high) != ACTION_SIZE:
        problems.append(f"its bounds are not {ACTION_SIZE}-D ActionBounds")
    elif any(lo > hi or not (math.isfinite(lo) and math.isfinite(hi))
             for lo, hi in zip(skill.bounds.low, skill.bounds.high, strict=True)):
        problems.append("its bounds are empty or not finite")
    if skill.arity != 2:
        problems.append(f"its arity is {skill.arity}; skills act on two targets (i, j)")
    if problems:
        raise SkillError(f"skill plugin {origin} ({skill.name!r}) is invalid: "
                         + "; ".join(problems))
    return skill


class SkillRegistry:
    """Registered skills by name, loaded from entry points and ``register``."""

    def __init__(self) -> None:
        self._skills: dict[str, Skill] = {}
        self._origins: dict[str, str] = {}
        self._failures: dict[str, str] = {}
        self._loaded = False

    def register(self, skill: Skill, origin: str = "register_skill()") -> Skill:
        """Check and add a skill.

        Raises:
            SkillError: if it breaks the contract or its name is taken.
        """
        skill = _check(skill, origin)
        if skill.name in self._skills:
            raise SkillError(f"skill plugin {origin} registers {skill.name!r}, which "
                             f"{self._origins[skill.name]} registered already")
        self._skills[skill.name] = skill
        self._origins[skill.name] = origin
        self._failures.pop(skill.name, None)
        return skill

    def load_entry_points(self, entry_points: Iterable[Any] | None = None) -> None:
        """Load every skill declared in the ``atr_tamp.skills`` entry-point group.

        A plugin that fails to import, or gives something that breaks the contract, is
        not registered: its entry point and the reason are kept in :attr:`failures`, and
        asking for its skill raises that reason. The other skills load regardless.

        Args:
            entry_points: objects with ``name``, ``value`` and ``load()``; the installed
                ones when None (tests pass fakes).
        """
        if entry_points is None:
            entry_points = metadata.entry_points(group=ENTRY_POINT_GROUP)
        # Loaded means "looked": a failing plugin must not be retried behind the caller's back.
        self._loaded = True
        for entry in sorted(entry_points, key=lambda e: e.name):
            origin = f"'{entry.name}' ({entry.value})"
            if entry.name in self._skills and self._origins[entry.name] == origin:
                continue
            try:
                self._load_one(entry, origin)
            except SkillError as error:
                self._failures[entry.name] = str(error)

    def _load_one(self, entry: Any, origin: str) -> None:
        try:
            loaded = entry.load()
            if callable(loaded) and not isinstance(loaded, Skill):
                loaded = loaded()
        except Exception as error:  # noqa: BLE001 - any import failure is the plugin's
            raise SkillError(f"skill plugin {origin} failed to load: "
                             f"{type(error).__name__}: {error}") from error
        skill = _check(loaded, origin)
        if skill.name != entry.name:
            raise SkillError(f"skill plugin {origin} is registered as {entry.name!r} "
                             f"but its skill is named {skill.name!r}")
        self.register(skill, origin)

    @property
    def failures(self) -> dict[str, str]:
        """Return, by entry-point name, why each plugin that failed to load failed."""
        self._ensure_loaded()
        return dict(self._failures)

    def _ensure_loaded(self) -> None:
        if not self._loaded:
            self.load_entry_points()

    def get(self, name: str) -> Skill:
        """Return the skill called ``name``.

        Raises:
            SkillError: if no such skill is registered (the message lists those that
                are), or its plugin failed to load (the message says why).
        """
        self._ensure_loaded()
        if name in self._failures and name not in self._skills:
            raise SkillError(self._failures[name])
        if name not in self._skills:
            known = ", ".join(sorted(self._skills)) or "none"
            raise SkillError(f"unknown skill {name!r}; registered skills: {known} (plugins "
                             f"register through the '{ENTRY_POINT_GROUP}' entry-point group)")
        return self._skills[name]

    def names(self) -> list[str]:
        """Return the names of all registered skills, sorted."""
        self._ensure_loaded()
        return sorted(self._skills)

    def check_domain(self, domain: Domain, names: Iterable[str] | None = None) -> None:
        """Check that each skill's action exists in ``domain`` with the skill's arity.

        Raises:
            SkillError: naming the skill and the domain.
        """
        for name in self.names() if names is None else names:
            skill = self.get(name)
            action = domain.actions.get(name)
            where = domain.path or domain.name
            if action is None:
                raise SkillError(f"skill {name!r} ({self._origins[name]}) has no action in "
                                 f"the PDDL domain {where}; add (:action {name} ...) there or "
                                 f"give the skill a domain")
            if len(action.parameters) != skill.arity:
                raise SkillError(f"skill {name!r} takes {skill.arity} targets but the action "
                                 f"in {where} has {len(action.parameters)} parameters")

    def with_checkpoints(self, checkpoints: Mapping[str, Path]) -> SkillRegistry:
        """Return a registry of the same skills, those named acting with other checkpoints.

        A skill library for the closed loop: e.g. the policies one sampler trained. The
        registry itself is not changed.

        Raises:
            SkillError: for a name that is not a registered skill.
            ValueError: for a checkpoint file that does not exist.
        """
        import dataclasses

        library = SkillRegistry()
        library._loaded = True
        library._failures = self.failures
        for name in self.names():
            library._skills[name], library._origins[name] = self._skills[name], self._origins[name]
        for name, path in checkpoints.items():
            skill = self.get(name)
            if not Path(path).is_file():
                raise ValueError(f"no checkpoint file {path} (for skill {name!r})")
            library._skills[name] = dataclasses.replace(skill, checkpoint=Path(path))
        return library

    def unregister(self, name: str) -> None:
        """Remove a skill (for tests and interactive sessions)."""
        self._skills.pop(name, None)
        self._origins.pop(name, None)
        self._failures.pop(name, None)

    def origin(self, name: str) -> str:
        """Return where skill ``name`` came from: its entry point, or ``register_skill()``."""
        self.get(name)
        return self._origins[name]


#: The process-wide registry (the package's one piece of global mutable state).
REGISTRY = SkillRegistry()


#: The package of the built-in skills, whose actions are in the tabletop domain already.
BUILTIN_PACKAGE = "atr_tamp_skills"


def domain_fragments(registry: SkillRegistry | None = None) -> list[Path]:
    """Return the PDDL fragments of registered skills that bring their own action.

    Without third-party plugins installed this imports nothing (the built-in skills'
    actions are in the tabletop domain), so symbolic planning does not pay for loading
    the simulator.
    """
    registry = registry or REGISTRY
    if registry is REGISTRY and not registry._loaded:
        installed = metadata.entry_points(group=ENTRY_POINT_GROUP)
        if all(entry.value.startswith(BUILTIN_PACKAGE + ".") for entry in installed):
            return []
    return [registry.get(name).domain for name in registry.names()
            if registry.get(name).domain is not None]


def load_warnings(registry: SkillRegistry | None = None) -> list[str]:
    """Return a warning for each skill plugin that failed to load (if the registry loaded)."""
    registry = registry or REGISTRY
    if not registry._loaded:
        return []
    return [f"warning: {message}; its skill is unavailable"
            for _, message in sorted(registry._failures.items())]


def entry_point_names() -> list[str]:
    """Return, sorted, the names of the installed skill plugins' entry points.

    It imports no plugin: for listings (``--help``, Gymnasium ids) that must stay cheap.
    Skills registered with ``register_skill`` are added when the registry is loaded.
    """
    names = {entry.name for entry in metadata.entry_points(group=ENTRY_POINT_GROUP)}
    if REGISTRY._loaded:
        names = (names | set(REGISTRY._skills)) - set(REGISTRY._failures)
    return sorted(names)


def register_skill(skill: Skill) -> Skill:
    """Register a skill from a script; see ``SkillRegistry.register``."""
    REGISTRY._ensure_loaded()
    return REGISTRY.register(skill)


def get_skill(name: str) -> Skill:
    """Return a registered skill; see ``SkillRegistry.get``."""
    return REGISTRY.get(name)


def skill_names() -> list[str]:
    """Return the names of the registered skills."""
    return REGISTRY.names()
