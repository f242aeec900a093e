"""Single-step tasks for one skill: a scene, the skill's targets, and its goal.

:func:`sample_task` draws a *feasible* task for a skill: a random scene graph (the
table and 2..5 objects with real-world sizes jittered a little, a camera near the
default pose, a little point noise) in which the skill's PDDL action ``(k, i, j)`` is
applicable symbolically (checked on the grounded domain) and which
:func:`~atr_tamp.sim.generate.check_realisable` accepts. Building it in PyBullet may
still fail (rejection sampling can run out of attempts); callers draw again then.

Symbolic applicability ignores sizes, so the sampler adds the geometric rules a skill
needs to be physically possible at all:

* ``push-under(i, j)``: i, with everything it carries, must pass below rack j's plate
  with ``UNDER_HEADROOM`` to spare, and its narrower side must pass between two of the
  rack's legs (as :func:`~atr_tamp.sim.generate.check_realisable` demands of an object
  requested under a rack).

:func:`task_from_problem` reads a single-step problem file instead.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from atr_tamp.grounding import applicable_groundings
from atr_tamp.pddl import Domain, load_domain, make_problem
from atr_tamp.scene_graph import EnvironmentContext, SceneGraph, from_pddl_problem
from atr_tamp.sim.generate import UNDER_HEADROOM, InfeasibleScene, check_realisable
from atr_tamp.sim.objects import (
    CONTAINER_FLOOR,
    CONTAINER_WALL,
    RACK_LEG_WIDTH,
    RACK_PLATE_THICKNESS,
    TABLE_SIZE,
    default_size,
)
from atr_tamp.sim.success import goal_atom
from atr_tamp.vocabulary import BUILTIN_SKILLS, default_domain_path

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
#: Scene structures (typed objects and facts, canonically renamed) whose applicable
#: actions ``applicable_actions`` remembers.
APPLICABLE_CACHE_SIZE = 1 << 15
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
    def goal(self) -> tuple[str, ...]:
        """Return the atom the skill must make true."""
        return goal_atom(self.skill, self.i, self.j)


@functools.lru_cache(maxsize=1)
def _domain() -> Domain:
    return load_domain(default_domain_path())


def applicable_actions(graph: SceneGraph, skill: str) -> list[tuple[str, str]]:
    """Return, sorted, every ``(i, j)`` for which the PDDL action ``(skill i j)`` applies.

    Applicability depends on the objects' types and the facts alone, not on names or
    sizes, so answers are cached per scene structure: the scene is renamed canonically
    (:func:`_canonical_renaming`) before the cache is asked, and the answer renamed back.
    Random scenes repeat their structure far more often than their names (of 4000
    place-onto scenes, 276 structures against 2644 named scenes), and a place-onto draw
    took 0.10 ms against 0.45 when the cache was keyed by names.
    """
    objects = graph.objects()
    facts = graph.to_propositions()
    # A domain constant keeps its name (the shipped domain has none).
    renaming = (_canonical_renaming(objects, facts) if not _domain().constants
                else {name: name for name in objects})
    key_objects = tuple(sorted((renaming[name], type_) for name, type_ in objects.items()))
    key_facts = frozenset((fact[0], *(renaming[name] for name in fact[1:])) for fact in facts)
    original = {new: old for old, new in renaming.items()}
    return sorted((original[i], original[j])
                  for i, j in _applicable_actions(skill, key_objects, key_facts))


def _canonical_renaming(objects: dict[str, str],
                        facts: frozenset[tuple[str, ...]]) -> dict[str, str]:
    """Return a renaming of the objects to ``o0, o1, ...`` that follows the scene's structure.

    Objects are ordered by their type and, twice refined, by the facts that mention them
    (each fact's predicate, the object's place in it and its objects' labels), ties by
    name. The renaming keeps types, so an action applies in the renamed scene exactly
    where it applies in the scene; two scenes that differ only in which names their
    objects carry are mostly renamed to one and the same scene.
    """
    label: dict[str, tuple] = {name: (type_,) for name, type_ in objects.items()}
    for _ in range(2):
        mentions: dict[str, list[tuple]] = {name: [] for name in objects}
        for fact in facts:
            labels = tuple(label[name] for name in fact[1:])
            for place, name in enumerate(fact[1:]):
                mentions[name].append((fact[0], place, labels))
        label = {name: (label[name], tuple(sorted(mentions[name]))) for name in objects}
    order = sorted(objects, key=lambda name: (label[name], name))
    return {name: f"o{index}" for index, name in enumerate(order)}


@functools.lru_cache(maxsize=APPLICABLE_CACHE_SIZE)
def _applicable_actions(skill: str, objects: tuple[tuple[str, str], ...],
                        facts: frozenset[tuple[str, ...]]) -> tuple[tuple[str, str], ...]:
    domain = _domain()
    # The goal does not matter for applicability; any atom of the scene will do.
    problem = make_problem(domain, dict(objects), facts, sorted(facts)[:1])
    return tuple((args[0], args[1]) for args in applicable_groundings(domain, problem, skill))


def applicable(graph: SceneGraph, skill: str, i: str, j: str) -> bool:
    """Return whether the PDDL action ``(skill i j)`` is applicable in ``graph``."""
    return (i, j) in applicable_actions(graph, skill)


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


def _random_scene(rng: np.random.Generator, skill: str,
                  container_chance: float = CONTAINER_CHANCE,
                  beside_rack_chance: float = BESIDE_RACK_CHANCE) -> SceneGraph:
    """Return a random scene that contains what ``skill`` needs (a rack, a hook)."""
    graph = SceneGraph()
    graph.add_object("table", "table", TABLE_SIZE)
    count = int(rng.integers(2, 6))
    fixed: list[str] = []
    if skill == "push-under" or rng.random() < 0.3:
        fixed.append("rack")
    if skill == "pull-with":
        fixed.append("hook")
    elif rng.random() < container_chance:
        fixed.append("container")
    products = [str(name) for name in rng.permutation(_PRODUCTS)]
    names = fixed + products[: max(count - len(fixed), 1)]
    if skill == "pull-with" and len(names) < 3 and rng.random() < 0.5:
        names.append(products[len(names)])
    types = {name: _PRODUCT_TYPES.get(name, "box") if name in _PRODUCTS else name
             for name in names}
    for name in names:
        workspace = None if types[name] == "rack" else "inworkspace"
        graph.add_object(name, types[name], _jittered(rng, types[name], name), workspace)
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
    if skill == "pull-with":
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


def _size(graph: SceneGraph, name: str) -> tuple[float, float, float]:
    size = graph.size(name)
    return size if size is not None else default_size(graph.objects()[name], name)


def _stack_height(graph: SceneGraph, name: str) -> float:
    """Return how high ``name`` and what rests on it reach above its bottom."""
    size = _size(graph, name)
    top = size[2]
    for other in graph.objects():
        if graph.targets("on", other) != (name,):
            continue
        base = size[2]
        if graph.objects()[name] == "container":
            # Inside when its footprint fits the interior, else across the walls.
            wall = min(CONTAINER_WALL, size[0] / 6.0, size[1] / 6.0)
            inner = sorted((size[0] - 2 * wall, size[1] - 2 * wall))
            if all(a <= b for a, b in zip(sorted(_size(graph, other)[:2]), inner, strict=True)):
                base = min(CONTAINER_FLOOR, size[2] / 3.0)
        top = max(top, base + _stack_height(graph, other))
    return top


def fits_under(graph: SceneGraph, i: str, rack: str) -> bool:
    """Return whether ``i``, with what it carries, can pass below ``rack``'s plate and legs."""
    x, y, z = _size(graph, rack)
    underside = z - min(RACK_PLATE_THICKNESS, z / 3.0)
    leg = min(RACK_LEG_WIDTH, x / 4.0, y / 4.0)
    gap = max(x, y) - 2 * leg
    return (_stack_height(graph, i) <= underside - UNDER_HEADROOM
            and min(_size(graph, i)[:2]) <= gap - 2 * UNDER_HEADROOM)


def sample_task(skill: str, rng: np.random.Generator, max_tries: int = 200,
                container_chance: float = CONTAINER_CHANCE,
                beside_rack_chance: float = BESIDE_RACK_CHANCE) -> SkillTask:
    """Return a random feasible single-step task for ``skill``.

    ``container_chance`` is the chance that a scene holds a container (not for
    pull-with), ``beside_rack_chance`` the chance that one of the objects standing on
    the table in a scene with a rack is next to it (as ``place-nextto(i, rack)`` leaves
    it before a push under the rack); the defaults are the evaluation distribution's.

    Raises:
        KeyError: If the skill is unknown.
        RuntimeError: If no feasible task was found in ``max_tries`` scenes.
    """
    if skill not in BUILTIN_SKILLS:
        raise KeyError(f"unknown skill {skill!r}; known skills: {', '.join(BUILTIN_SKILLS)}")
    for _ in range(max_tries):
        graph = _random_scene(rng, skill, container_chance, beside_rack_chance)
        try:
            check_realisable(graph)
        except InfeasibleScene:
            continue
        pairs = applicable_actions(graph, skill)
        if skill == "pull-with":
            pairs = [(i, j) for i, j in pairs if graph.workspace(i) == "beyondworkspace"]
        elif skill == "push-under":
            pairs = [(i, j) for i, j in pairs if fits_under(graph, i, j)]
        elif skill == "place-nextto":
            # Perception reads nextto both ways: with (nextto j i) the goal would hold
            # before the skill runs, which is no task at all.
            pairs = [(i, j) for i, j in pairs if not graph.has("nextto", j, i)]
        if not pairs:
            continue
        i, j = pairs[int(rng.integers(len(pairs)))]
        return SkillTask(skill, graph, i, j, _env_context(rng))
    raise RuntimeError(f"no feasible {skill} task in {max_tries} random scenes")


def task_from_problem(path: str | Path, skill: str | None = None) -> SkillTask:
    """Return the single-step task of a problem file whose goal is one skill's effect.

    The skill's targets are read off the goal atom; ``skill`` defaults to the name of
    the problem's folder (``problems/single_step/<skill>/...``).

    Raises:
        ValueError: If the goal is not the effect of one applicable action of the skill.
    """
    path = Path(path)
    skill = skill or path.parent.name
    parsed = from_pddl_problem(path.read_text(), str(path))
    graph = parsed.start
    for i, j in applicable_actions(graph, skill):
        if goal_atom(skill, i, j) in parsed.goal:
            return SkillTask(skill, graph, i, j, EnvironmentContext(), parsed.name)
    raise ValueError(f"{path}: no applicable {skill} action achieves the goal "
                     f"{sorted(parsed.goal)}")
