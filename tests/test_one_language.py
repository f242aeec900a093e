"""One language: what ``atr-plan --symbolic`` plans, the closed loop runs in simulation.

Negative goals and goal formulas (``or``, ``imply``, quantifiers) run in the closed loop;
a fixed object's stated workspace fact (``(inworkspace rack)``) is built, perceived back
and planned with, as the symbolic planner takes it. Every episode is seeded and scripted.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import REPO
from pddlpy import pddl as pp

from atr_tamp.executor import (
    Executor,
    execute_problem,
    goal_atoms,
    goal_holds,
    initial_scene,
    problem_goal,
)
from atr_tamp.pddl import load_domain, load_problem, make_problem
from atr_tamp.planner import plan
from atr_tamp.scene_graph import GoalAtoms, from_pddl_problem
from atr_tamp.sim import layout
from atr_tamp.sim.generate import (
    InfeasibleScene,
    check_realisable,
    fixed_workspace_fact,
    generate_scene,
    perceive_generated,
    stated_workspace_facts,
)
from atr_tamp.sim.objects import bbox_pose
from atr_tamp.sim.perception import perceive

DOMAIN = load_domain(REPO / "domains" / "tabletop.pddl")
DATA = REPO / "tests" / "data" / "one_language"


def _load(name: str):
    path = DATA / name
    return load_problem(path, DOMAIN), from_pddl_problem(path.read_text(), str(path))


def _run(world, problem, seed: int = 0):
    executor = Executor(world, DOMAIN, policy="scripted")
    execution, _ = execute_problem(DOMAIN, problem, seed=seed, executor=executor)
    return execution


# ------------------------------------------------------------------- goal formulas


def test_a_negative_goal_runs_in_closed_loop(world) -> None:
    problem, parsed = _load("milk_apart.pddl")
    assert parsed.goal == {("on", "milk", "table")}
    assert parsed.goal.negated == {("nextto", "milk", "sugar")}
    symbolic = plan(DOMAIN, problem)
    assert symbolic.solved and symbolic.plan == [("place-onto", "sugar", "milk")]
    execution = _run(world, problem)
    assert execution.success, execution.reason
    assert execution.goal == (("on", "milk", "table"), ("not", ("nextto", "milk", "sugar")))
    # The goal did not hold at the start: one skill, the one --symbolic plans, reached it.
    assert execution.first_plan == symbolic.plan and execution.skills_used == 1
    assert not execution.final.has("nextto", "milk", "sugar")


def test_a_goal_formula_runs_in_closed_loop(world) -> None:
    problem, parsed = _load("milk_apart_formula.pddl")
    assert parsed.goal == set() and len(parsed.goal.conditions) == 3
    with pytest.raises(ValueError, match=r"\(forall \.\.\.\) in the goal of problem "
                                         r"'milk-apart-formula' \(.*milk_apart_formula.pddl\)"):
        goal_atoms(problem)
    assert problem_goal(problem) is problem.goal
    symbolic = plan(DOMAIN, problem)
    assert symbolic.plan == [("place-onto", "sugar", "milk")]
    execution = _run(world, problem)
    assert execution.success, execution.reason
    assert isinstance(execution.goal, pp.Condition)
    assert execution.first_plan == symbolic.plan and execution.skills_used == 1
    assert execution.final.has("on", "sugar", "milk")


def test_atr_plan_runs_a_negative_goal_in_simulation(capsys) -> None:
    from atr_tamp.cli import plan_main

    path = DATA / "milk_apart.pddl"
    assert plan_main([str(path), "--policy", "scripted", "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["success"] and report["plan"] == [["place-onto", "sugar", "milk"]]


def test_goal_holds_grounds_a_formula_over_the_scene() -> None:
    problem, _ = _load("milk_apart_formula.pddl")
    scene = initial_scene(problem)
    assert not goal_holds(scene, problem.goal, DOMAIN)
    scene.remove_relation("on", "sugar", "table")
    scene.remove_relation("nextto", "milk", "sugar")
    scene.add_relation("on", "sugar", "milk")
    assert goal_holds(scene, problem.goal, DOMAIN)
    scene.set_workspace("milk", "beyondworkspace")  # the imply's consequent fails
    assert not goal_holds(scene, problem.goal, DOMAIN)
    with pytest.raises(ValueError, match="needs its domain"):
        goal_holds(scene, problem.goal)


def test_literal_goals_keep_their_atoms() -> None:
    problem = make_problem(DOMAIN, {"table": "table", "milk": "box", "sugar": "box"},
                           [("on", "milk", "table")],
                           [("on", "milk", "table"), ("not", ("on", "sugar", "milk"))])
    assert goal_atoms(problem) == problem_goal(problem) == (
        ("on", "milk", "table"), ("not", ("on", "sugar", "milk")))


def test_run_takes_a_goal_read_by_the_scene_graph(world) -> None:
    problem, parsed = _load("milk_apart.pddl")
    world.reset(seed=0)
    generate_scene(world, parsed.start, world.rng)
    execution = Executor(world, DOMAIN, policy="scripted").run(parsed.goal)
    assert execution.success and ("not", ("nextto", "milk", "sugar")) in execution.goal
    _, formula = _load("milk_apart_formula.pddl")
    with pytest.raises(ValueError, match="conditions beyond literals"):
        Executor(world, DOMAIN, policy="scripted").run(formula.goal)
    assert isinstance(formula.goal, GoalAtoms)


# --------------------------------------------------- workspace facts of fixed objects


def test_a_rack_stated_in_the_workspace_is_built_perceived_and_reached(world) -> None:
    problem, parsed = _load("sugar_on_rack.pddl")
    assert ("inworkspace", "rack") in parsed.start.to_propositions()
    execution = _run(world, problem)
    assert execution.success, execution.reason
    assert execution.first_plan == plan(DOMAIN, problem).plan == [("place-onto", "sugar", "rack")]
    # The closed loop perceived the fact from the start, as the problem states it.
    assert execution.steps[0].perceived.workspace("rack") == "inworkspace"
    assert execution.final.has("inworkspace", "rack")
    centre, _ = bbox_pose(world, "rack")
    assert layout.WORKSPACE.contains(float(centre[0]), float(centre[1]))
    # Perception itself still gives a fixed object no workspace fact.
    assert perceive(world).workspace("rack") is None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_rack_stated_beyond_the_workspace_stands_beyond_it(world, seed: int) -> None:
    problem, parsed = _load("sugar_beside_far_rack.pddl")
    world.reset(seed=seed)
    generate_scene(world, parsed.start, np.random.default_rng(seed))
    centre, _ = bbox_pose(world, "rack")
    assert not layout.WORKSPACE.contains(float(centre[0]), float(centre[1]))
    assert fixed_workspace_fact(world, "rack") == "beyondworkspace"
    assert stated_workspace_facts(world) == {"rack": "beyondworkspace"}
    assert perceive_generated(world).workspace("rack") == "beyondworkspace"


def test_a_far_rack_blocks_place_nextto_in_both_planners(world) -> None:
    problem, _ = _load("sugar_beside_far_rack.pddl")
    assert not plan(DOMAIN, problem).solved
    execution = _run(world, problem)
    assert not execution.success and execution.skills_used == 0
    assert "no plan" in execution.reason


def test_scenes_that_state_no_fixed_fact_are_perceived_as_before(world) -> None:
    path = REPO / "problems" / "salt_in_container.pddl"
    graph = from_pddl_problem(path.read_text(), str(path)).start
    world.reset(seed=0)
    generate_scene(world, graph, np.random.default_rng(0))
    assert stated_workspace_facts(world) == {}
    assert perceive_generated(world) == perceive(world)
    assert perceive_generated(world).workspace("rack") is None


def test_stated_facts_are_forgotten_with_their_scene(world) -> None:
    _, parsed = _load("sugar_on_rack.pddl")
    world.reset(seed=0)
    generate_scene(world, parsed.start, np.random.default_rng(0))
    assert stated_workspace_facts(world) == {"rack": "inworkspace"}
    world.reset(seed=0)
    assert stated_workspace_facts(world) == {}


def test_the_table_is_in_the_workspace_and_never_beyond_it(world) -> None:
    _, parsed = _load("milk_apart.pddl")
    graph = parsed.start.copy()
    graph.set_workspace("table", "inworkspace")
    world.reset(seed=0)
    generate_scene(world, graph, np.random.default_rng(0))
    assert perceive_generated(world).workspace("table") == "inworkspace"
    graph.set_workspace("table", "beyondworkspace")
    with pytest.raises(InfeasibleScene, match=r"\(beyondworkspace table\): the workspace is "
                                              "part of the table's top"):
        check_realisable(graph)


def test_a_rack_and_its_load_must_agree_on_the_workspace() -> None:
    graph = from_pddl_problem("""(define (problem p) (:domain tabletop)
      (:objects table - table rack - rack salt - can)
      (:init (on rack table) (on salt table) (under salt rack)
             (inworkspace rack) (beyondworkspace salt))
      (:goal (and)))""").start
    with pytest.raises(InfeasibleScene, match=r"\(inworkspace rack\) and \(beyondworkspace "
                                              r"salt\): salt is under rack"):
        check_realisable(graph)
