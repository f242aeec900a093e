"""Task parameters ``w = (O, E, C, u)`` and the prior ``p(w)`` the task samplers draw from.

A :class:`TaskParams` is one training task as the paper parameterises it: the initial
:class:`~atr_tamp.scene_graph.SceneGraph` holds the objects ``O`` (types and sizes)
and the initial relations ``E`` (``on``, ``under``, ``nextto`` and the workspace
facts), ``skill_contexts`` is ``C`` (triples ``(skill, i, j)``) and ``env_context`` is
``u`` (camera pose and point-cloud noise). It converts to and from the fixed-length
task vector of :class:`~atr_tamp.scene_graph.TaskVectorLayout`.

:class:`TaskPrior` is ``p(w)``: it draws every part of ``w`` independently of whether
the task can be built or solved, so that it proposes infeasible tasks as well as
feasible ones; telling them apart is the task sampler's job. (For evaluation,
:func:`atr_tamp.sim.tasks.sample_task` draws feasible tasks instead.)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from atr_tamp.scene_graph import (
    EnvironmentContext,
    Proposition,
    SceneGraph,
    SceneGraphError,
    SkillContext,
    TaskVectorLayout,
)
from atr_tamp.sim.objects import TABLE_SIZE, sample_size
from atr_tamp.vocabulary import FIXED_TYPES, OBJECT_TYPES

if TYPE_CHECKING:
    from atr_tamp.skill_action import SkillAction

#: Types the prior draws objects from (every type but the table, uniformly).
PRIOR_TYPES: tuple[str, ...] = tuple(type_ for type_ in OBJECT_TYPES if type_ != "table")


@dataclass(frozen=True)
class TaskParams:
    """One task ``w = (O, E, C, u)``.

    The scene is copied on construction, so changing the graph passed in does not
    change the task. Tasks compare by value; they are not hashable (scene graphs are
    mutable).
    """

    scene: SceneGraph
    """The initial scene graph: objects ``O`` with types and sizes, relations ``E``."""
    skill_contexts: tuple[SkillContext, ...] = ()
    """The skill contexts ``C``, triples ``(skill, i, j)`` naming objects of the scene."""
    env_context: EnvironmentContext = field(default_factory=EnvironmentContext)
    """The environment context ``u``: camera pose and point-cloud noise."""

    def __post_init__(self) -> None:
        if not isinstance(self.scene, SceneGraph):
            raise TypeError(f"scene must be a SceneGraph, got {type(self.scene).__name__}")
        contexts = tuple(tuple(context) for context in self.skill_contexts)
        for context in contexts:
            if len(context) != 3:
                raise SceneGraphError(f"skill context {context!r} must be a triple (skill, i, j)")
            for obj in context[1:]:
                if obj not in self.scene:
                    raise SceneGraphError(
                        f"skill context {context!r} names {obj!r}, which is not in the scene"
                    )
        object.__setattr__(self, "scene", self.scene.copy())
        object.__setattr__(self, "skill_contexts", contexts)

    @classmethod
    def _adopt(cls, scene: SceneGraph, skill_contexts: tuple[SkillContext, ...],
               env_context: EnvironmentContext) -> TaskParams:
        """Return a task that owns ``scene`` (no defensive copy) with trusted contexts.

        For the prior, which builds a fresh scene per task and draws its contexts from
        the scene's objects: the copy was a third of a draw's time.
        """
        task = object.__new__(cls)
        object.__setattr__(task, "scene", scene)
        object.__setattr__(task, "skill_contexts", skill_contexts)
        object.__setattr__(task, "env_context", env_context)
        return task

    # -- the paper's names -------------------------------------------------------------

    @property
    def objects(self) -> dict[str, str]:
        """Return ``O``: object name to type (sizes: ``scene.sizes()``)."""
        return self.scene.objects()

    @property
    def relations(self) -> frozenset[Proposition]:
        """Return ``E``: the initial atoms, relations and workspace facts."""
        return self.scene.to_propositions()

    @property
    def skill(self) -> str:
        """Return the skill of the first skill context.

        Raises:
            ValueError: If the task has no skill context.
        """
        return self._first()[0]

    @property
    def i(self) -> str:
        """Return the first target object of the first skill context."""
        return self._first()[1]

    @property
    def j(self) -> str:
        """Return the second target object of the first skill context."""
        return self._first()[2]

    def _first(self) -> SkillContext:
        if not self.skill_contexts:
            raise ValueError("the task has no skill context")
        return self.skill_contexts[0]

    # -- conversions -------------------------------------------------------------------

    def to_vector(self, layout: TaskVectorLayout | None = None) -> np.ndarray:
        """Return the task vector of ``w`` in ``layout`` (default ``TaskVectorLayout()``).

        Raises:
            SceneGraphError: If the task does not fit the layout.
        """
        layout = TaskVectorLayout() if layout is None else layout
        return layout.encode(self.scene, self.skill_contexts, self.env_context)

    @classmethod
    def from_vector(
        cls,
        vector: Sequence[float] | np.ndarray,
        layout: TaskVectorLayout | None = None,
        names: Sequence[str] | None = None,
    ) -> TaskParams:
        """Rebuild a task from its vector; see :meth:`TaskVectorLayout.decode` for ``names``.

        Raises:
            SceneGraphError: If the vector is not one the layout could write.
        """
        layout = TaskVectorLayout() if layout is None else layout
        scene, contexts, env_context = layout.decode(vector, names)
        return cls(scene, contexts, env_context)

    def to_skill_task(self):  # -> atr_tamp.sim.tasks.SkillTask
        """Return the single-step :class:`~atr_tamp.sim.tasks.SkillTask` of this task.

        Raises:
            ValueError: If the task does not have exactly one skill context.
        """
        from atr_tamp.sim.tasks import SkillTask

        if len(self.skill_contexts) != 1:
            raise ValueError(
                f"a single-step task has one skill context, this one has "
                f"{len(self.skill_contexts)}"
            )
        skill, i, j = self.skill_contexts[0]
        return SkillTask(skill, self.scene, i, j, self.env_context, name="prior")


def to_vectors(tasks: Sequence[TaskParams], layout: TaskVectorLayout | None = None) -> np.ndarray:
    """Return the task vectors of ``tasks`` stacked into a ``(len(tasks), length)`` array."""
    layout = TaskVectorLayout() if layout is None else layout
    if not tasks:
        return np.zeros((0, layout.length), dtype=np.float64)
    return np.stack([task.to_vector(layout) for task in tasks])


# ----------------------------------------------------------------------------- prior


def _or(value: float | None, default: float) -> float:
    """Return ``value``, or ``default`` when it is None."""
    return default if value is None else value


@dataclass
class PriorConfig:
    """Hyperparameters of :class:`TaskPrior`."""

    min_objects: int = 2
    """Fewest objects in a scene, the table included."""
    max_objects: int | None = None
    """Most objects in a scene, the table included; ``None`` means the layout's limit."""
    p_on_table: float = 0.7
    """Chance that a movable object rests on the table rather than on another object."""
    p_under: float = 0.15
    """Chance that a movable object is also under a rack (when the scene has one)."""
    p_nextto: float = 0.15
    """Chance that a movable object is also next to another object."""
    p_beyond_workspace: float = 0.25
    """Chance that a movable object is beyond the workspace rather than in it."""
    camera_jitter: float = 0.1
    """Largest displacement of the camera along each axis from its default position, m."""
    target_jitter: float = 0.05
    """Largest displacement of the camera's look-at point along each axis, m."""
    max_point_noise: float = 0.005
    """Largest standard deviation of the point-cloud noise, m."""
    typed_targets: bool = True
    """Draw i and j among the objects whose types fit the skill's targets, the types its
    PDDL action's parameters declare (a movable i, a rack for push-under's j, a hook for
    pull-with's j), instead of among all objects. The domain's own information, not an
    oracle; False draws among all objects, as the paper's uniform draw."""
    applicable_targets: bool = False
    """Draw the skill context among the pairs ``(i, j)`` for which the skill's PDDL action
    applies in the drawn scene, drawing the scene anew (at most ``max_scene_draws``
    times) while none does: the prior ``p(w | the action applies)``. It reads only the
    drawn task's own facts against the domain (the planner never calls a skill whose
    precondition fails), no simulator truth and no feasibility oracle, so it is not an
    aid. Off, the paper's prior: measured on 2000 typed draws, the action applies to the
    drawn targets in 19% of place-onto's draws and 3% of pull-with's, whose untrained
    policy then meets a task it solves a few times in 10,000 iterations."""
    max_scene_draws: int = 200
    """Most scenes ``applicable_targets`` draws for one task before it keeps the last."""
    p_generator: float = 0.0
    """Chance that a draw is instead a feasible task of the evaluation generator
    :func:`~atr_tamp.sim.tasks.sample_task` (its objects renamed to the layout's canonical
    names). 0, the paper's prior, draws every part independently of feasibility; a
    domain-specific deviation for small budgets: measured on 100-200 typed draws, 6% of the
    prior's place-onto tasks and 1% of its pull-with tasks are solvable even by the
    scripted oracle, so a 1000-iteration run collects some 20 successes to learn from."""
    generator_container_chance: float | None = None
    """Chance that a scene of those feasible draws holds a container (see
    :func:`~atr_tamp.sim.tasks.sample_task`); ``None`` keeps the evaluation generator's
    own (``CONTAINER_CHANCE``). A deviation for push-under, whose closed-loop problems
    push a container while the generator's tasks push one in about 1 of 9."""
    generator_beside_rack_chance: float | None = None
    """Chance that one object of those feasible draws' scenes with a rack stands next to
    it (see :func:`~atr_tamp.sim.tasks.sample_task`); ``None`` keeps the evaluation
    generator's own (``BESIDE_RACK_CHANCE``, 0). A deviation for push-under: in
    ``unstack_and_store`` the plan first puts the cream next to the rack, a fact the
    generator's scenes never hold. Measured at 0.5, it did not help the learned push
    there (docs/benchmarks.md), and no shipped recipe uses it."""


class DrawnTasks(Sequence[TaskParams]):
    """The tasks of one batch of prior draws; those drawn as vectors are decoded when read."""

    def __init__(self, drawn: list[TaskParams | np.ndarray],
                 decode: Callable[[np.ndarray], TaskParams]) -> None:
        self._drawn = drawn
        self._decode = decode

    def __len__(self) -> int:
        return len(self._drawn)

    def __getitem__(self, index: int | slice) -> Any:  # type: ignore[override]
        if isinstance(index, slice):
            return [self[k] for k in range(*index.indices(len(self)))]
        task = self._drawn[index]
        if isinstance(task, np.ndarray):
            task = self._drawn[index] = self._decode(task)
        return task


@dataclass
class _ScenePlan:
    """A drawn scene as plain data: the prior's draw before it becomes a scene graph.

    ``facts`` are the atoms :meth:`SceneGraph.to_propositions` of the built scene gives.
    """

    names: list[str]
    types: list[str]
    sizes: list[tuple[float, float, float]]
    workspaces: list[str | None]
    relations: list[tuple[str, str, str]]

    @property
    def objects(self) -> dict[str, str]:
        """Return each object's type."""
        return dict(zip(self.names, self.types, strict=True))

    @property
    def facts(self) -> frozenset[Proposition]:
        """Return the scene's atoms: its relations and workspace facts."""
        return frozenset([*self.relations,
                          *((workspace, name) for name, workspace
                            in zip(self.names, self.workspaces, strict=True) if workspace)])

    def build(self) -> SceneGraph:
        """Return the scene graph (every object and fact checked as ``SceneGraph`` does)."""
        scene = SceneGraph()
        for name, type_, size, workspace in zip(self.names, self.types, self.sizes,
                                                self.workspaces, strict=True):
            scene.add_object(name, type_, size, workspace)
        for relation in self.relations:
            scene.add_relation(*relation)
        return scene


class TaskPrior:
    """The prior ``p(w)`` over single-step tasks of one skill.

    Every draw is independent of feasibility:

    * the number of objects, the table included, is uniform in
      ``min_objects..max_objects`` (default 2..6);
    * every object but the table has a type drawn uniformly from
      :data:`PRIOR_TYPES` (``rack``, ``container``, ``hook``, ``box``, ``can``) and a
      size drawn uniformly from :data:`~atr_tamp.sim.objects.SIZE_RANGES`
      (:func:`~atr_tamp.sim.objects.sample_size`); the table has its fixed size;
    * a rack stands on the table and has no workspace fact; every movable object is
      ``on`` the table with probability ``p_on_table``, otherwise on another non-table
      object drawn uniformly (a rack, a hook, itself carried by it: stacks and cycles
      are allowed); it is also ``under`` a rack drawn uniformly with probability
      ``p_under`` (if the scene has a rack) and ``nextto`` an object drawn uniformly
      among the others but the table with probability ``p_nextto``; it is
      ``beyondworkspace`` with probability ``p_beyond_workspace``, else
      ``inworkspace``;
    * the skill context is ``(skill, i, j)`` with ``i`` and ``j`` two distinct objects
      drawn uniformly from all of them, the table included (or, with
      ``typed_targets``, among the objects whose types fit the skill's targets; with
      ``applicable_targets``, among the pairs the skill's action applies to);
    * the camera position and look-at point are the defaults of
      :class:`~atr_tamp.scene_graph.EnvironmentContext` plus independent uniform
      offsets of at most ``camera_jitter`` and ``target_jitter`` per axis, and the
      point noise is uniform in ``[0, max_point_noise]``.

    With ``p_generator``, a share of the draws are feasible tasks of the evaluation
    generator instead (a documented deviation, off by default).

    Every sample is a well-formed scene that the layout encodes (one ``on`` and at
    most one ``under`` per object); many cannot be built (see
    :func:`~atr_tamp.sim.generate.check_realisable`) or do not let the skill apply.
    Objects get the layout's canonical names (``table``, ``box_3``, ...), so that
    ``TaskParams.from_vector(task.to_vector())`` gives ``task`` back.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        config: PriorConfig | None = None,
        layout: TaskVectorLayout | None = None,
    ) -> None:
        self.rng = rng
        self.config = PriorConfig() if config is None else config
        self.layout = TaskVectorLayout() if layout is None else layout
        if self.layout.max_skill_contexts < 1:
            raise ValueError("the prior draws one skill context; the layout holds none")
        high = self.layout.max_objects if self.config.max_objects is None else (
            self.config.max_objects)
        if not 2 <= self.config.min_objects <= high <= self.layout.max_objects:
            raise ValueError(
                f"need 2 <= min_objects <= max_objects <= {self.layout.max_objects} (the "
                f"layout's limit), got {self.config.min_objects} and {high}"
            )
        self._max_objects = high

    def sample(self, skill: str) -> TaskParams:
        """Return one task for ``skill`` drawn from the prior.

        Raises:
            KeyError: If the layout does not know the skill.
        """
        task, vector = self._draw(skill)
        return self._decoded(vector) if task is None else task

    def _draw(self, skill: str) -> tuple[TaskParams | None, np.ndarray | None]:
        """Return a task of ``sample`` and, when the draw computed it, its vector.

        A generator draw returns its vector alone (the task is ``_decoded`` from it).
        """
        if skill not in self.layout.skills:
            raise KeyError(
                f"unknown skill {skill!r}; known skills: {', '.join(self.layout.skills)}"
            )
        rng, cfg = self.rng, self.config
        if cfg.p_generator and rng.random() < cfg.p_generator:
            return None, self._generated(skill)
        action = self._action(skill) if cfg.applicable_targets else None
        for _ in range(cfg.max_scene_draws if action is not None else 1):
            plan = self._scene_plan()
            # Most drawn scenes are rejected: ask the action of the plan's plain facts and
            # build the scene graph only for the one kept.
            pairs = (action.applicable_pairs(plan.objects, plan.facts)
                     if action is not None else [])
            if pairs:
                i, j = pairs[int(rng.integers(len(pairs)))]
                break
        else:
            i, j = self._targets(skill, plan.names, plan.types)
        return TaskParams._adopt(plan.build(), ((skill, i, j),), self._env_context()), None

    @staticmethod
    def _action(skill: str) -> SkillAction:
        from atr_tamp.skill_action import skill_action

        return skill_action(skill)

    def _scene(self) -> tuple[SceneGraph, list[str], list[str]]:
        """Draw one scene of the prior; return it, its object names and their types."""
        plan = self._scene_plan()
        return plan.build(), plan.names, plan.types

    def _scene_plan(self) -> _ScenePlan:
        """Draw one scene of the prior as plain data (see :class:`_ScenePlan`)."""
        rng, cfg = self.rng, self.config
        count = int(rng.integers(cfg.min_objects, self._max_objects + 1))
        drawn = [PRIOR_TYPES[k] for k in rng.integers(len(PRIOR_TYPES), size=count - 1)]
        # Slot order is type code order; canonical names then sort in slot order too.
        types = ["table", *sorted(drawn, key=OBJECT_TYPES.index)]
        names = self.layout.canonical_names(types)

        sizes: list[tuple[float, float, float]] = []
        workspaces: list[str | None] = []
        for type_ in types:
            if type_ == "table":
                sizes.append(TABLE_SIZE)
                workspaces.append(None)
                continue
            workspace = None
            if type_ not in FIXED_TYPES:
                beyond = rng.random() < cfg.p_beyond_workspace
                workspace = "beyondworkspace" if beyond else "inworkspace"
            workspaces.append(workspace)
            sizes.append(sample_size(type_, rng))

        relations: list[tuple[str, str, str]] = []
        racks = [name for name, type_ in zip(names, types, strict=True) if type_ == "rack"]
        for index, (name, type_) in enumerate(zip(names, types, strict=True)):
            if type_ == "table":
                continue
            if type_ in FIXED_TYPES:
                relations.append(("on", name, "table"))
                continue
            others = [other for k, other in enumerate(names) if k not in (0, index)]
            if others and rng.random() >= cfg.p_on_table:
                relations.append(("on", name, others[int(rng.integers(len(others)))]))
            else:
                relations.append(("on", name, "table"))
            if racks and rng.random() < cfg.p_under:
                relations.append(("under", name, racks[int(rng.integers(len(racks)))]))
            if others and rng.random() < cfg.p_nextto:
                relations.append(("nextto", name, others[int(rng.integers(len(others)))]))
        return _ScenePlan(names, types, sizes, workspaces, relations)

    def _generated(self, skill: str) -> np.ndarray:
        """Return the vector of a feasible task from ``sample_task``.

        Decoded (``_decoded``), the vector gives the task with its objects named as the
        layout names them (table, box_1, ...); renaming does not change the vector.
        """
        from atr_tamp.sim.tasks import BESIDE_RACK_CHANCE, CONTAINER_CHANCE, sample_task

        cfg = self.config
        task = sample_task(skill, self.rng,
                           container_chance=_or(cfg.generator_container_chance,
                                                CONTAINER_CHANCE),
                           beside_rack_chance=_or(cfg.generator_beside_rack_chance,
                                                  BESIDE_RACK_CHANCE))
        # The environment context comes from the prior's own distribution: the
        # generator's (its camera target never moves) would tell its tasks apart.
        drawn = TaskParams._adopt(task.scene, ((skill, task.i, task.j),), self._env_context())
        return drawn.to_vector(self.layout)

    def _decoded(self, vector: np.ndarray) -> TaskParams:
        """Return the task of a vector the layout encoded (its scene is new, so adopted)."""
        return TaskParams._adopt(*self.layout.decode(vector))

    def _targets(self, skill: str, names: list[str], types: list[str]) -> tuple[str, str]:
        """Draw the skill's two targets (see ``PriorConfig.typed_targets``)."""
        rng = self.rng
        if not self.config.typed_targets:
            first, second = rng.choice(len(names), size=2, replace=False)
            return names[int(first)], names[int(second)]
        from atr_tamp.skill_action import skill_action

        allowed_i, allowed_j = skill_action(skill).target_types

        def pick(allowed, exclude: str | None) -> str:
            # Among the fitting objects when there are any, else among all the others.
            candidates = [n for n in names if n != exclude]
            fitting = [n for n, t in zip(names, types, strict=True)
                       if n != exclude and (allowed is None or t in allowed)]
            pool = fitting or candidates
            return pool[int(rng.integers(len(pool)))]

        i = pick(allowed_i, None)
        return i, pick(allowed_j, i)

    def sample_batch(self, skill: str, n: int) -> list[TaskParams]:
        """Return ``n`` independent tasks for ``skill`` drawn from the prior."""
        return [self.sample(skill) for _ in range(n)]

    def sample_batch_vectors(self, skill: str, n: int) -> tuple[DrawnTasks, np.ndarray]:
        """Return the tasks of ``sample_batch`` and their vectors ``(n, length)``.

        The same draws as ``sample_batch``, for scoring candidates by their vectors: the
        generator's tasks come as the vector that renaming them computed, and are
        decoded only when read from the returned sequence (a sampler reads the one it
        picks).

        Raises:
            KeyError: If the layout does not know the skill.
        """
        drawn: list[TaskParams | np.ndarray] = []
        vectors = np.zeros((n, self.layout.length), dtype=np.float64)
        for row in range(n):
            task, vector = self._draw(skill)
            drawn.append(vector if task is None else task)
            vectors[row] = task.to_vector(self.layout) if vector is None else vector
        return DrawnTasks(drawn, self._decoded), vectors

    def _env_context(self) -> EnvironmentContext:
        rng, cfg = self.rng, self.config
        base = EnvironmentContext()
        position = np.asarray(base.camera_position) + rng.uniform(
            -cfg.camera_jitter, cfg.camera_jitter, 3)
        target = np.asarray(base.camera_target) + rng.uniform(
            -cfg.target_jitter, cfg.target_jitter, 3)
        noise = float(rng.uniform(0.0, cfg.max_point_noise))
        return EnvironmentContext(
            (float(position[0]), float(position[1]), float(position[2])),
            (float(target[0]), float(target[1]), float(target[2])),
            noise,
        )
