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
skill is checked when it is registered; a bad one raises ``SkillError`` naming it.
The registry is the package's only global mutable state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from atr_tamp.pddl import Domain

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
        action = np.asarray(action, dtype=float).reshape(6)
        clipped = np.clip(action, self.low, self.high)
        return clipped, bool(np.any(clipped != action))

    def contains(self, action: np.ndarray) -> bool:
        """Return whether ``action`` lies inside the bounds."""
        action = np.asarray(action, dtype=float).reshape(6)
        return bool(np.all(action >= self.low) and np.all(action <= self.high))



class SkillError(ValueError):
    """A skill that breaks the plugin contract, or a call that breaks the skill's."""


Primitive = Callable[..., Any]
"""``primitive(world, arm, i, j, action) -> Outcome``: run the skill's motion."""
SuccessPredicate = Callable[..., bool]
"""``succeeded(before, world, i, j) -> bool``: ``before`` is the scene graph perceived
before execution, ``world`` the simulated world after it."""
ScriptedPolicy = Callable[..., np.ndarray]
"""``policy(world, i, j) -> action``: a heuristic that reads the simulator's state."""


@dataclass(frozen=True)
class Skill:
    """A manipulation skill: its PDDL action, primitive, success predicate and policies."""

    name: str
    """The PDDL action this skill executes, e.g. ``"place-onto"``."""
    primitive: Primitive
    """Runs the motion for an action already validated and clipped."""
    succeeded: SuccessPredicate
    """Tells whether an execution reached the skill's effect."""
    bounds: ActionBounds
    """Bounds of the 6-D action; actions outside are clipped."""
    scripted_policy: ScriptedPolicy
    """The heuristic policy, used to bootstrap data and as an oracle in tests."""
    arity: int = 2
    """Number of PDDL parameters: the target objects (i, j)."""
    checkpoint: Path | None = None
    """A trained policy checkpoint, when one ships with the skill."""
    domain: Path | None = None
    """A PDDL domain declaring the action, for skills beyond the tabletop domain."""
    description: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def execute(self, world: Any, arm: Any, i: str, j: str, action: np.ndarray) -> Any:
        """Check the call, clip the action into the bounds and run the primitive.

        Returns:
            The primitive's outcome; its ``clipped`` flag also reports clipping here.

        Raises:
            SkillError: if an object is unknown, the targets coincide, or the action has
                the wrong size or non-finite entries.
        """
        for role, name in (("i", i), ("j", j)):
            if name != "table" and name not in world.objects:
                known = ", ".join(sorted(world.objects)) or "none"
                raise SkillError(f"{self.name}: target {role}={name!r} is not in the world "
                                 f"(objects: {known})")
        if i == j:
            raise SkillError(f"{self.name}: the two targets must differ, got {i!r} twice")
        values = np.asarray(action, dtype=float)
        if values.size != ACTION_SIZE:
            raise SkillError(f"{self.name}: an action has {ACTION_SIZE} numbers "
                             f"(p_i and p_j), got {values.size}")
        if not np.all(np.isfinite(values)):
            raise SkillError(f"{self.name}: the action has non-finite entries: {values}")
        clipped, was_clipped = self.bounds.clip(values)
        outcome = self.primitive(world, arm, i, j, clipped)
        if was_clipped and hasattr(outcome, "clipped"):
            outcome.clipped = True
        return outcome


def _check(skill: Any, origin: str) -> Skill:
    """Return ``skill`` if it keeps the plugin contract; raise SkillError naming ``origin``."""
    if not isinstance(skill, Skill):
        raise SkillError(f"skill plugin {origin} gave {type(skill).__name__}, not an "
                         f"atr_tamp.skill.Skill")
    problems = []
    if not skill.name or skill.name != skill.name.lower() or " " in skill.name:
        problems.append(f"its name {skill.name!r} is not a lowercase PDDL action name")
    for field_name in ("primitive", "succeeded", "scripted_policy"):
        if not callable(getattr(skill, field_name)):
            problems.append(f"its {field_name} is not callable")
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
        return skill

    def load_entry_points(self, entry_points: Iterable[Any] | None = None) -> None:
        """Load every skill declared in the ``atr_tamp.skills`` entry-point group.

        Args:
            entry_points: objects with ``name``, ``value`` and ``load()``; the installed
                ones when None (tests pass fakes).

        Raises:
            SkillError: naming the plugin that fails to import or breaks the contract.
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
                loaded = entry.load()
            except Exception as error:  # noqa: BLE001 - any import failure is the plugin's
                raise SkillError(f"skill plugin {origin} failed to load: "
                                 f"{type(error).__name__}: {error}") from error
            if callable(loaded) and not isinstance(loaded, Skill):
                loaded = loaded()
            skill = self.register(loaded, origin)
            if skill.name != entry.name:
                del self._skills[skill.name]
                del self._origins[skill.name]
                raise SkillError(f"skill plugin {origin} is registered as {entry.name!r} "
                                 f"but its skill is named {skill.name!r}")

    def _ensure_loaded(self) -> None:
        if not self._loaded:
            self.load_entry_points()

    def get(self, name: str) -> Skill:
        """Return the skill called ``name``.

        Raises:
            SkillError: if no such skill is registered; the message lists those that are.
        """
        self._ensure_loaded()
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

    def unregister(self, name: str) -> None:
        """Remove a skill (for tests and interactive sessions)."""
        self._skills.pop(name, None)
        self._origins.pop(name, None)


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
