"""Single-step tasks for one skill: a scene, the skill's targets, and its goal.

:func:`sample_task` draws a *feasible* task for any registered skill: a random scene
graph (the table and 2..5 objects with real-world sizes jittered a little, a camera near
the default pose, a little point noise) that holds what the skill's PDDL action needs
(objects of its parameters' concrete types; an object beyond the workspace when its
precondition asks that of target i), in which the action ``(k, i, j)`` applies
symbolically (on the grounded domain), its goal does not hold already (as perception
reads it: ``nextto`` both ways), and both the scene and the scene its effect leaves pass
:func:`~atr_tamp.sim.generate.check_realisable`: a goal that cannot physically exist
(``push-under`` of an object taller than the rack's opening, a box balanced on a can)
is no task. Building the scene in PyBullet may still fail (rejection sampling can run
out of attempts); callers draw again then.

:func:`task_from_problem` reads a single-step problem file instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from atr_tamp.grounding import ground_effects
from atr_tamp.pddl import make_problem
from atr_tamp.scene_graph import EnvironmentContext, SceneGraph, from_pddl_problem
from atr_tamp.sim.generate import InfeasibleScene, check_realisable
from atr_tamp.sim.objects import TABLE_SIZE, default_size, sample_size
from atr_tamp.skill_action import SkillAction, skill_action

#: Relative jitter applied to every default size.
SIZE_JITTER = 0.12
#: Largest displacement of the camera from its default position, m.
CAMERA_JITTER = 0.05
#: Largest point-cloud noise, m.
MAX_POINT_NOISE = 0.003
#: Chance that a random scene holds a container (pull-with's scenes hold a hook instead).
CONTAINER_CHANCE = 0.15
#: Chance that an object of a scene with a rack stands next to the rack. The evaluation
#: distribution's is 0: its one ``nextto`` fact joins two objects on the table.
BESIDE_RACK_CHANCE = 0.0
#: Chance that a random scene holds a rack when the skill does not need one.
RACK_CHANCE = 0.3
#: Products a random scene draws its boxes and cans from.
_PRODUCTS = ("sugar", "yogurt", "cream", "milk", "icecream", "pasta", "salt")
_PRODUCT_TYPES = {"salt": "can"}


@dataclass(frozen=True)
class SkillTask:
    """One single-step task ``w``: the initial scene, the skill context and the environment."""

    skill: str
    """The skill to run."""
    scene: SceneGraph
    """The initial scene graph, with sizes."""
    i: str
    """The skill's first target object."""
    j: str
    """The skill's second target object."""
    env_context: EnvironmentContext = field(default_factory=EnvironmentContext)
    """Camera pose and point noise."""
    name: str = "sampled"
    """Where the task came from (a problem name, or ``"sampled"``)."""

    @property
    def goal(self) -> tuple[tuple, ...]:
        """Return the goal literals the skill must make true (see ``SkillAction.goal``)."""
        return skill_action(self.skill).goal(self.i, self.j)


def applicable_actions(graph: SceneGraph, skill: str) -> list[tuple[str, str]]:
    """Return, sorted, every ``(i, j)`` for which ``skill``'s action applies in ``graph``."""
    return skill_action(skill).applicable_actions(graph)


def applicable(graph: SceneGraph, skill: str, i: str, j: str) -> bool:
    """Return whether the PDDL action ``(skill i j)`` is applicable in ``graph``."""
    return (i, j) in applicable_actions(graph, skill)


def successors(graph: SceneGraph, action: SkillAction, pairs: Sequence[tuple[str, str]]
               ) -> list[SceneGraph]:
    """Return the scene each action ``(i, j)``'s effect leaves of ``graph`` (sizes kept)."""
    facts = graph.to_propositions()
    problem = make_problem(action.domain, graph.objects(), facts, [])
    effects = ground_effects(action.domain, problem, action.name, pairs)
    return [SceneGraph.from_propositions(graph.objects(), (facts - deletes) | adds,
                                         graph.sizes()) for adds, deletes in effects]


def realisable_effects(graph: SceneGraph, action: SkillAction,
                       pairs: Sequence[tuple[str, str]]) -> list[tuple[str, str]]:
    """Return the pairs whose effect leaves a scene that passes ``check_realisable``."""
    kept = []
    for pair, after in zip(pairs, successors(graph, action, pairs), strict=True):
        try:
            check_realisable(after)
        except InfeasibleScene:
            continue
        kept.append(pair)
    return kept


def _jittered(rng: np.random.Generator, type_: str, name: str) -> tuple[float, float, float]:
    size = np.asarray(default_size(type_, name), dtype=float)
    size = np.round(size * rng.uniform(1 - SIZE_JITTER, 1 + SIZE_JITTER, 3), 3)
    if type_ == "can":
        size[1] = size[0]
    return (float(size[0]), float(size[1]), float(size[2]))


def _env_context(rng: np.random.Generator) -> EnvironmentContext:
    base = EnvironmentContext()
    position = np.asarray(base.camera_position) + rng.uniform(-CAMERA_JITTER, CAMERA_JITTER, 3)
    return EnvironmentContext(tuple(float(v) for v in position), base.camera_target,
                              float(rng.uniform(0.0, MAX_POINT_NOISE)))


def _random_scene(rng: np.random.Generator, action: SkillAction,
                  container_chance: float = CONTAINER_CHANCE,
                  beside_rack_chance: float = BESIDE_RACK_CHANCE,
                  wide: bool = False) -> SceneGraph:
    """Return a random scene that holds what ``action`` needs (a rack, a hook, ...).

    Sizes are the objects' real-world ones jittered by ``SIZE_JITTER``, or with ``wide``
    drawn over each type's whole range (``sample_size``).
    """
    needed = action.required_types
    beyond = "beyondworkspace" in action.target_facts
    graph = SceneGraph()
    graph.add_object("table", "table", TABLE_SIZE)
    count = int(rng.integers(2, 6))
    fixed: list[str] = []
    if "rack" in needed or rng.random() < RACK_CHANCE:
        fixed.append("rack")
    if "hook" in needed:
        fixed.append("hook")
    # A scene with a hook draws no container: pulling one in is rare enough as it is.
    if "container" in needed or ("hook" not in needed and rng.random() < container_chance):
        fixed.append("container")
    products = [str(name) for name in rng.permutation(_PRODUCTS)]
    names = fixed + products[: max(count - len(fixed), 1)]
    if beyond and len(names) < 3 and rng.random() < 0.5:
        names.append(products[len(names)])
    types = {name: _PRODUCT_TYPES.get(name, "box") if name in _PRODUCTS else name
             for name in names}
    for name in names:
        workspace = None if types[name] == "rack" else "inworkspace"
        size = sample_size(types[name], rng) if wide else _jittered(rng, types[name], name)
        graph.add_object(name, types[name], size, workspace)
    movable = [name for name in names if types[name] != "rack"]
    for name in names:
        support = "table"
        if types[name] in ("box", "can"):
            draw = rng.random()
            if "rack" in types and draw < 0.2:
                support = "rack"
            elif "container" in types and draw < 0.35:
                support = "container"
        graph.add_relation("on", name, support)
    if beyond:
        far = [n for n in movable if types[n] in ("box", "can", "container")
               and graph.targets("on", n) == ("table",)]
        if far:
            graph.set_workspace(str(rng.choice(far)), "beyondworkspace")
    standing = [n for n in movable if graph.targets("on", n) == ("table",)
                and graph.workspace(n) == "inworkspace"]
    if len(standing) >= 2 and rng.random() < 0.3:
        a, b = rng.choice(standing, 2, replace=False)
        graph.add_relation("nextto", str(a), str(b))
    # Drawn last, and only when it can happen, so that a chance of 0 leaves every other
    # draw (and so every seeded task) as it was.
    if (beside_rack_chance > 0 and "rack" in names and standing
            and rng.random() < beside_rack_chance):
        graph.add_relation("nextto", str(rng.choice(standing)), "rack")
    return graph


def sample_task(skill: str, rng: np.random.Generator, max_tries: int = 200,
                container_chance: float = CONTAINER_CHANCE,
                beside_rack_chance: float = BESIDE_RACK_CHANCE,
                wide: bool = False) -> SkillTask:
    """Return a random feasible single-step task for a registered skill (module docstring).

    ``container_chance`` is the chance that a scene holds a container (not one with a
    hook), ``beside_rack_chance`` the chance that one of the objects standing on the
    table in a scene with a rack is next to it (as ``place-nextto(i, rack)`` leaves it
    before a push under the rack); the defaults are the evaluation distribution's.
    ``wide`` draws every size over its type's whole range (``SIZE_RANGES``) instead of
    jittering the real-world ones.

    Raises:
        SkillError: If the skill is not registered.
        RuntimeError: If no feasible task was found in ``max_tries`` scenes.
    """
    action = skill_action(skill)
    for _ in range(max_tries):
        graph = _random_scene(rng, action, container_chance, beside_rack_chance, wide)
        try:
            check_realisable(graph)
        except InfeasibleScene:
            continue
        candidates = [(i, j) for i, j in action.applicable_actions(graph)
                      if not action.goal_held(graph, i, j)]
        pairs = realisable_effects(graph, action, candidates) if candidates else []
        if not pairs:
            continue
        i, j = pairs[int(rng.integers(len(pairs)))]
        return SkillTask(skill, graph, i, j, _env_context(rng))
    raise RuntimeError(f"no feasible {skill} task in {max_tries} random scenes")


def task_from_problem(path: str | Path, skill: str | None = None) -> SkillTask:
    """Return the single-step task of a problem file whose goal is one skill's effect.

    The skill's targets are those of the first applicable action whose goal atoms are
    all in the problem's goal (for a skill whose goal only deletes atoms, whose negated
    atoms are); ``skill`` defaults to the name of the problem's folder
    (``problems/single_step/<skill>/...``).

    Raises:
        ValueError: If the goal is not the effect of one applicable action of the skill.
        SkillError: If the skill is not registered.
    """
    path = Path(path)
    skill = skill or path.parent.name
    action = skill_action(skill)
    parsed = from_pddl_problem(path.read_text(), str(path))
    graph = parsed.start
    for i, j in action.applicable_actions(graph):
        literals = action.goal(i, j)
        asked = [literal for literal in literals if literal[0] != "not"] or literals
        if all(literal in parsed.goal for literal in asked):
            return SkillTask(skill, graph, i, j, EnvironmentContext(), parsed.name)
    raise ValueError(f"{path}: no applicable {skill} action achieves the goal "
                     f"{sorted(parsed.goal)}")
