"""Closed-loop execution: perceive, plan, act, perceive again.

Each step perceives the scene graph of the simulated world, plans from it to the goal,
runs the first planned skill (its policy picks the action from the current state, its
primitive moves the robot) and checks the skill's success predicate. A failed skill is
recovered by replanning from whatever state it left; when the new plan begins with the
same skill on the same targets, a learned policy then samples its Gaussian instead of
acting with its mean, which from a state the failure barely changed would repeat it
(measured: a learned pull-with stopped 1.1 cm short of the same out-of-reach point ten
times over). The loop stops when the perceived graph holds the goal, when no plan exists
from the perceived state, when the next planned skill acts on an object that fell off the
table (out of the arm's reach for good), or after ``max_skills`` skills (10, the paper's
limit). Every step is recorded.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from atr_tamp.acting import POLICIES, PolicyUnavailable, SkillPolicies
from atr_tamp.pddl import Domain, make_problem
from atr_tamp.planner import plan
from atr_tamp.scene_graph import SceneGraph
from atr_tamp.sim.control import Panda
from atr_tamp.sim.perception import perceive
from atr_tamp.sim.success import fallen
from atr_tamp.sim.world import World
from atr_tamp.skill import REGISTRY, Skill, SkillRegistry

__all__ = ["MAX_SKILLS", "POLICIES", "Execution", "Executor", "Policy", "PolicyUnavailable",
           "Step", "execute_problem", "goal_atoms", "goal_holds", "initial_scene"]

Atom = tuple[str, ...]
#: The paper's budget of skills for one task.
MAX_SKILLS = 10
#: A policy maps (skill, world, i, j) to a 6-D action.
Policy = Callable[[Skill, World, str, str], np.ndarray]


@dataclass
class Step:
    """One pass of the loop: what was perceived, planned and done."""

    perceived: SceneGraph
    plan: list[Atom]
    action: Atom
    parameters: list[float]
    success: bool
    message: str = ""
    physics_steps: int = 0
    policy: str = "scripted"
    """Which policy picked the action: ``"scripted"``, ``"learned"`` or ``"custom"`` (one
    set as ``Executor.policy``)."""


@dataclass
class Execution:
    """The record of one closed-loop run."""

    goal: tuple[Atom, ...]
    steps: list[Step] = field(default_factory=list)
    success: bool = False
    reason: str = ""
    final: SceneGraph | None = None

    @property
    def skills_used(self) -> int:
        """Return how many skills were executed."""
        return len(self.steps)

    @property
    def first_plan(self) -> list[Atom] | None:
        """Return the plan made from the initial state, if any."""
        return self.steps[0].plan if self.steps else None


def goal_holds(graph: SceneGraph, goal: Iterable[Atom]) -> bool:
    """Return whether a scene graph satisfies goal atoms (``("not", atom)`` negates one)."""
    facts = graph.to_propositions()
    for atom in goal:
        if atom[0] == "not":
            if tuple(atom[1]) in facts:
                return False
        elif tuple(atom) not in facts:
            return False
    return True


class Executor:
    """Runs skills in closed loop in a simulated world."""

    def __init__(self, world: World, domain: Domain, policy: str = "auto",
                 registry: SkillRegistry = REGISTRY, arm: Panda | None = None,
                 max_skills: int = MAX_SKILLS, planner: str = "astar") -> None:
        self.world = world
        self.arm = arm if arm is not None else Panda(world)
        self.domain = domain
        self.registry = registry
        self.max_skills = max_skills
        self.planner = planner
        registered = set(registry.names())
        skills = [registry.get(action) for action in domain.actions if action in registered]
        self.policies = SkillPolicies(policy, skills)
        #: Picks each skill's action; replace it to act with a policy of your own.
        self.policy: Policy = self.policies

    def run(self, goal: Iterable[Atom],
            on_step: Callable[[Step], None] | None = None) -> Execution:
        """Drive the world to ``goal``; return the record of every step."""
        execution = Execution(goal=tuple(tuple(atom) for atom in goal))
        if self.policies.learned:
            # Each run's point clouds follow from the world's seed, not from earlier runs.
            self.policies.reseed(int(self.world.rng.integers(2**63)))
        while True:
            graph = perceive(self.world)
            execution.final = graph
            if goal_holds(graph, execution.goal):
                execution.success, execution.reason = True, "the goal holds"
                return execution
            if execution.skills_used >= self.max_skills:
                execution.reason = f"the budget of {self.max_skills} skills is spent"
                return execution
            result = plan(self.domain, self._problem(graph, execution.goal),
                          search=self.planner)
            off_table = fallen(self.world)
            if not result.solved:
                execution.reason = ("no plan reaches the goal from the perceived state "
                                    f"({result.status})")
                if off_table:
                    execution.reason += f"; {', '.join(off_table)} fell off the table"
                return execution
            name, i, j = result.plan[0]
            lost = [obj for obj in (i, j) if obj in off_table]
            if lost:
                # Nothing off the table is in the arm's reach: acting on it only spends
                # the budget (a fallen salt drew ten futile place-ontos).
                execution.reason = (f"{', '.join(lost)} fell off the table, and the next "
                                    f"skill {name}({i}, {j}) needs it")
                return execution
            skill = self.registry.get(name)
            retry = bool(execution.steps) and not execution.steps[-1].success and (
                execution.steps[-1].action == (name, i, j))
            action = (self.policies(skill, self.world, i, j, explore=retry)
                      if self.policy is self.policies else self.policy(skill, self.world, i, j))
            outcome = skill.execute(self.world, self.arm, i, j, action)
            done = bool(skill.succeeded(graph, self.world, i, j))
            step = Step(perceived=graph, plan=[tuple(s) for s in result.plan],
                        action=(name, i, j), parameters=[float(x) for x in action],
                        success=done, message=getattr(outcome, "message", ""),
                        physics_steps=getattr(outcome, "steps", 0),
                        policy=(self.policies.source(skill) if self.policy is self.policies
                                else "custom"))
            execution.steps.append(step)
            if on_step is not None:
                on_step(step)

    def _problem(self, graph: SceneGraph, goal: tuple[Atom, ...]):
        """Build the planning problem from a perceived graph."""
        return make_problem(self.domain, graph.objects(), graph.to_propositions(), goal,
                            name="perceived")


def goal_atoms(problem) -> tuple[Atom, ...]:
    """Return a problem's goal as atoms (``("not", atom)`` for negated ones).

    Raises:
        ValueError: if the goal is not a conjunction of literals.
    """
    from pddlpy import pddl as pp

    def literal(node) -> Atom:
        if isinstance(node, pp.Lit):
            return tuple(node.atom.predicate)
        if isinstance(node, pp.Not) and isinstance(node.child, pp.Lit):
            return ("not", tuple(node.child.atom.predicate))
        raise ValueError(f"problem {problem.name!r}: closed-loop execution needs a goal that is "
                         f"a conjunction of literals, not {node!r}")

    node = problem.goal
    children = node.children if isinstance(node, pp.And) else [node]
    return tuple(literal(child) for child in children)


def initial_scene(problem, sizes: dict[str, tuple[float, float, float]] | None = None,
                  ) -> SceneGraph:
    """Return the initial scene graph of a problem, with object sizes where given.

    Objects without a size get their type's default (see ``atr_tamp.sim.objects``) when
    the scene is generated.
    """
    return SceneGraph.from_propositions(dict(problem.objects), problem.init, sizes or {})


def execute_problem(domain: Domain, problem, *, sizes=None, seed: int = 0, gui: bool = False,
                    policy: str = "auto", record: bool = False,
                    on_step: Callable[[Step], None] | None = None,
                    executor: Executor | None = None,
                    ) -> tuple[Execution, list[np.ndarray]]:
    """Build a problem's initial state in simulation and run the closed loop on it.

    Args:
        domain: the domain to plan in.
        problem: the problem whose initial state is built and whose goal is pursued.
        sizes: object sizes by name; the rest get their type's default.
        seed: seed of the scene's random placement.
        gui: open PyBullet's GUI (only when a new world is opened).
        policy: ``scripted``, ``learned`` or ``auto``.
        record: collect frames of the rollout.
        on_step: called after each executed skill.
        executor: reuse this executor and its world (reset first) instead of opening a
            new world; with ``record`` its world must be a ``RecordingWorld``.

    Returns:
        The execution record and, with ``record``, the frames of the rollout.

    Raises:
        InfeasibleScene: if the initial state cannot be realised physically.
        PolicyUnavailable: if a learned policy is asked for and missing.
    """
    from atr_tamp.sim.generate import generate_scene
    from atr_tamp.sim.recording import Recorder, RecordingWorld

    owned = executor is None
    if executor is None:
        executor = Executor(RecordingWorld(gui=gui, seed=seed), domain, policy=policy)
    world = executor.world
    try:
        world.reset(seed=seed)
        generate_scene(world, initial_scene(problem, sizes), world.rng)
        if not record:
            return executor.run(goal_atoms(problem), on_step), []
        with Recorder(world) as recorder:
            execution = executor.run(goal_atoms(problem), on_step)
        return execution, recorder.frames
    finally:
        if owned:
            world.close()
