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

The goal is any goal the planner takes: a conjunction of literals is tested atom by atom
(:func:`goal_holds`), any other formula (``or``, ``imply``, ``exists``, ``forall``,
``=``) by grounding it over the perceived scene's objects. The perceived graph is
perception's, plus the workspace fact of each fixed object (a rack, the table) that the
generated scene states (``sim.generate.perceive_generated``), so that a problem's
``(inworkspace rack)`` holds in the closed loop as it does in ``atr-plan --symbolic``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pddlpy import pddl as _pp

from atr_tamp import skill as _skills
from atr_tamp.acting import POLICIES, PolicyUnavailable, SkillPolicies
from atr_tamp.grounding import _formula, _Grounder
from atr_tamp.pddl import Domain, Problem, make_problem
from atr_tamp.planner import plan
from atr_tamp.scene_graph import GoalAtoms, SceneGraph
from atr_tamp.sim.control import Panda
from atr_tamp.sim.generate import perceive_generated
from atr_tamp.sim.handles import perceived_view
from atr_tamp.sim.success import check, fallen
from atr_tamp.sim.world import World
from atr_tamp.skill import Skill, SkillRegistry

__all__ = ["MAX_SKILLS", "POLICIES", "Execution", "Executor", "Goal", "Policy",
           "PolicyUnavailable", "Step", "execute_problem", "goal_atoms", "goal_holds",
           "initial_scene", "problem_goal"]

Atom = tuple[str, ...]
#: A goal the closed loop pursues: literals (``("not", atom)`` negates one), or a pddlpy
#: condition tree such as ``Problem.goal`` for goals beyond a conjunction of literals.
Goal = Iterable[Any] | _pp.Condition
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

    goal: tuple[Atom, ...] | _pp.Condition
    """The goal's literals, or the condition tree of a goal beyond a conjunction of them."""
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


def goal_holds(graph: SceneGraph, goal: Goal, domain: Domain | None = None) -> bool:
    """Return whether a scene graph satisfies a goal.

    Args:
        graph: The scene, e.g. a perceived one.
        goal: Goal literals (``("not", atom)`` negates one), or a pddlpy condition tree
            (a problem's ``goal``), which is grounded over the scene's objects.
        domain: The domain, whose types a condition's quantifiers range over; needed
            for a condition tree only.

    Raises:
        ValueError: For a condition tree without a domain.
    """
    if isinstance(goal, _pp.Condition):
        if domain is None:
            raise ValueError("a goal formula needs its domain (the types its quantifiers "
                             "range over): goal_holds(graph, goal, domain)")
        problem = _scene_problem(domain, graph, goal)
        return _Grounder(domain, problem).holds(_formula(goal), {})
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
                 registry: SkillRegistry | None = None, arm: Panda | None = None,
                 max_skills: int = MAX_SKILLS, planner: str = "astar") -> None:
        self.world = world
        self.arm = arm if arm is not None else Panda(world)
        self.domain = domain
        # The process-wide registry unless one is given (looked up now, not at import).
        self.registry = registry if registry is not None else _skills.REGISTRY
        self.max_skills = max_skills
        self.planner = planner
        registered = set(self.registry.names())
        skills = [self.registry.get(action) for action in domain.actions
                  if action in registered]
        self.policies = SkillPolicies(policy, skills)
        #: Picks each skill's action; replace it to act with a policy of your own.
        self.policy: Policy = self.policies

    def run(self, goal: Goal,
            on_step: Callable[[Step], None] | None = None) -> Execution:
        """Drive the world to ``goal``; return the record of every step.

        ``goal`` is literals (``("not", atom)`` negates one, see :func:`goal_atoms`) or a
        problem's condition tree (see :func:`problem_goal`).
        """
        if isinstance(goal, GoalAtoms):
            if not goal.is_conjunction_of_literals:
                raise ValueError(f"goal {goal!r} has conditions beyond literals, which a "
                                 "GoalAtoms holds as text; run the problem's own goal "
                                 "(problem_goal(load_problem(...)))")
            goal = goal.literals
        formula = isinstance(goal, _pp.Condition)
        execution = Execution(goal=goal if formula else tuple(
            (atom[0], tuple(atom[1])) if atom[0] == "not" else tuple(atom) for atom in goal))
        if self.policies.learned:
            # Each run's point clouds follow from the world's seed, not from earlier runs.
            self.policies.reseed(int(self.world.rng.integers(2**63)))
        while True:
            # A fixed object's workspace fact, where the scene states it, is read too.
            graph = perceive_generated(self.world)
            execution.final = graph
            if goal_holds(graph, execution.goal, self.domain):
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
            action, done, message, steps = self._act(skill, graph, i, j, retry)
            step = Step(perceived=graph, plan=[tuple(s) for s in result.plan],
                        action=(name, i, j), parameters=[float(x) for x in action],
                        success=done, message=message, physics_steps=steps,
                        policy=(self.policies.source(skill) if self.policy is self.policies
                                else "custom"))
            execution.steps.append(step)
            if on_step is not None:
                on_step(step)

    def _act(self, skill: Skill, before: SceneGraph, i: str, j: str, retry: bool
             ) -> tuple[np.ndarray, bool, str, int]:
        """Pick the skill's action, run it and check it: (action, success, message, steps).

        A skill whose policy, primitive or success predicate raises fails this step, with
        the error as its message; the loop replans from what it finds next.
        """
        action = np.zeros(6)
        try:
            if self.policy is self.policies:
                action, view = self.policies.act(skill, self.world, i, j, explore=retry)
            else:
                action = np.asarray(self.policy(skill, self.world, i, j), dtype=float)
                view = perceived_view(self.world, rng=self.policies.rng)
            outcome = skill.execute(self.world, self.arm, i, j, action, view)
            verdict = check(self.world, skill.name, i, j, before=before,
                            registry=self.registry)
        except PolicyUnavailable:
            raise
        except Exception as error:  # noqa: BLE001 - a plugin's failure is that step's
            return action, False, f"{skill.name} raised {type(error).__name__}: {error}", 0
        message = getattr(outcome, "message", "") or "; ".join(verdict.reasons)
        return action, verdict.success, message, getattr(outcome, "steps", 0)

    def _problem(self, graph: SceneGraph, goal: tuple[Atom, ...] | _pp.Condition):
        """Build the planning problem from a perceived graph."""
        if isinstance(goal, _pp.Condition):
            return _scene_problem(self.domain, graph, goal)
        return make_problem(self.domain, graph.objects(), graph.to_propositions(), goal,
                            name="perceived")


def _scene_problem(domain: Domain, graph: SceneGraph, goal: _pp.Condition) -> Problem:
    """Return the problem whose init is the scene and whose goal is the condition ``goal``."""
    problem = make_problem(domain, graph.objects(), graph.to_propositions(), (),
                           name="perceived")
    return dataclasses.replace(problem, goal=goal)


def _construct(node) -> str:
    """Name the PDDL construct of a goal node that is not a literal, e.g. ``(or ...)``."""
    if isinstance(node, _pp.Not):
        return f"(not {_construct(node.child)})"
    names = {_pp.Or: "or", _pp.And: "and", _pp.Exists: "exists", _pp.Forall: "forall",
             _pp.Equality: "="}
    for kind, name in names.items():
        if isinstance(node, kind):
            return f"({name} ...)"
    return repr(node)


def _conjuncts(node) -> list:
    """Return the conjuncts of a goal tree, nested ``and`` flattened."""
    if isinstance(node, _pp.And):
        return [leaf for child in node.children for leaf in _conjuncts(child)]
    return [node]


def goal_atoms(problem) -> tuple[Atom, ...]:
    """Return a problem's goal as atoms (``("not", atom)`` for negated ones).

    Raises:
        ValueError: if the goal is not a conjunction of literals; the message names the
            first other construct. :func:`problem_goal` gives any goal in the form
            :meth:`Executor.run` takes.
    """
    def literal(node) -> Atom:
        if isinstance(node, _pp.Lit):
            return tuple(node.atom.predicate)
        if isinstance(node, _pp.Not) and isinstance(node.child, _pp.Lit):
            return ("not", tuple(node.child.atom.predicate))
        where = f" ({problem.path})" if getattr(problem, "path", None) else ""
        raise ValueError(f"{_construct(node)} in the goal of problem {problem.name!r}{where}: "
                         "goal_atoms gives a conjunction of literals; run the goal formula "
                         "itself with problem_goal(problem)")

    return tuple(literal(child) for child in _conjuncts(problem.goal))


def problem_goal(problem) -> tuple[Atom, ...] | _pp.Condition:
    """Return a problem's goal in the form :meth:`Executor.run` takes.

    A conjunction of literals comes back as its atoms (:func:`goal_atoms`), tested atom
    by atom; any other goal (``or``, ``imply``, ``exists``, ``forall``, ``=``) as the
    problem's condition tree, grounded over the perceived objects at each test.
    """
    try:
        return goal_atoms(problem)
    except ValueError:
        return problem.goal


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
                    registry: SkillRegistry | None = None,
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
        registry: the skills of a new executor (the process-wide registry when None;
            e.g. ``REGISTRY.with_checkpoints(...)`` for another skill library).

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
        executor = Executor(RecordingWorld(gui=gui, seed=seed), domain, policy=policy,
                            registry=registry)
    world = executor.world
    try:
        world.reset(seed=seed)
        generate_scene(world, initial_scene(problem, sizes), world.rng)
        goal = problem_goal(problem)
        if not record:
            return executor.run(goal, on_step), []
        with Recorder(world) as recorder:
            execution = executor.run(goal, on_step)
        return execution, recorder.frames
    finally:
        if owned:
            world.close()
