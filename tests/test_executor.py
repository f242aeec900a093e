import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO

from atr_tamp.executor import Executor, goal_atoms, goal_holds, initial_scene
from atr_tamp.pddl import load_domain, make_problem
from atr_tamp.sim.generate import generate_scene
from atr_tamp.sim.perception import perceive

DOMAIN = load_domain(REPO / "domains" / "tabletop.pddl")
OBJECTS = {"table": "table", "rack": "rack", "container": "container", "sugar": "box",
           "yogurt": "box"}
INIT = [("on", "rack", "table"), ("on", "container", "table"), ("on", "sugar", "table"),
        ("on", "yogurt", "table"), ("inworkspace", "container"), ("inworkspace", "sugar"),
        ("inworkspace", "yogurt")]
GOAL = [("on", "sugar", "container"), ("nextto", "yogurt", "rack")]


def _problem(goal=GOAL):
    return make_problem(DOMAIN, OBJECTS, INIT, goal, name="tidy")


def _world_with_scene(world, problem, seed=0):
    world.reset(seed=seed)
    generate_scene(world, initial_scene(problem), world.rng)
    return world


def test_goal_atoms_and_goal_test():
    problem = _problem([("on", "sugar", "container"), ("not", ("on", "yogurt", "rack"))])
    atoms = goal_atoms(problem)
    assert ("on", "sugar", "container") in atoms
    assert ("not", ("on", "yogurt", "rack")) in atoms
    scene = initial_scene(problem)
    assert not goal_holds(scene, atoms)
    scene.remove_relation("on", "sugar", "table")
    scene.add_relation("on", "sugar", "container")
    assert goal_holds(scene, atoms)


def test_closed_loop_reaches_a_two_skill_goal(world):
    problem = _problem()
    _world_with_scene(world, problem)
    steps = []
    execution = Executor(world, DOMAIN, policy="scripted").run(goal_atoms(problem), steps.append)
    assert execution.success, execution.reason
    assert sorted(s.action[0] for s in execution.steps) == ["place-nextto", "place-onto"]
    assert steps == execution.steps
    # Every step recorded the perceived graph and the plan made from it.
    assert execution.steps[0].plan[0] == execution.steps[0].action
    assert execution.steps[0].perceived.has("on", "sugar", "table")
    assert len(execution.steps[1].plan) == 1
    assert goal_holds(perceive(world), GOAL)


def test_a_failed_skill_is_recovered_by_replanning(world):
    problem = _problem([("on", "sugar", "container")])
    _world_with_scene(world, problem)
    executor = Executor(world, DOMAIN, policy="scripted")
    scripted = executor.policy
    calls = []

    def clumsy(skill, w, i, j):
        calls.append((skill.name, i, j))
        if len(calls) == 1:  # grasp 9 cm beside the sugar: the fingers close on nothing
            action = scripted(skill, w, i, j)
            return action + np.array([0.09, 0.09, 0, 0, 0, 0])
        return scripted(skill, w, i, j)

    executor.policy = clumsy
    execution = executor.run(goal_atoms(problem))
    assert execution.success
    assert [s.success for s in execution.steps] == [False, True]
    assert len(calls) == 2


def test_the_loop_stops_when_the_skill_budget_is_spent(world):
    problem = _problem([("on", "sugar", "container")])
    _world_with_scene(world, problem)
    executor = Executor(world, DOMAIN, policy="scripted", max_skills=2)
    executor.policy = lambda skill, w, i, j: np.array([0.1, 0.1, 0.0, 0, 0, 0.05])
    execution = executor.run(goal_atoms(problem))
    assert not execution.success
    assert execution.skills_used == 2 and "budget of 2 skills" in execution.reason


def test_unreachable_goal_stops_without_acting(world):
    problem = _problem([("on", "rack", "sugar")])
    _world_with_scene(world, problem)
    execution = Executor(world, DOMAIN, policy="scripted").run(goal_atoms(problem))
    assert not execution.success and execution.skills_used == 0
    assert "no plan" in execution.reason


def test_the_loop_stops_without_acting_when_the_goal_needs_an_object_that_fell_off(world):
    import pybullet

    problem = _problem([("on", "sugar", "container")])
    _world_with_scene(world, problem)
    pybullet.resetBasePositionAndOrientation(world.objects["sugar"].body, [0.5, 0.0, -2.0],
                                             [0, 0, 0, 1], physicsClientId=world.client)
    # Below the workspace the sugar is perceived beyond it and on nothing: no skill
    # applies to it, and the reason says why.
    execution = Executor(world, DOMAIN, policy="scripted").run(goal_atoms(problem))
    assert not execution.success and execution.skills_used == 0
    assert execution.final.workspace("sugar") == "beyondworkspace"
    assert "no plan" in execution.reason and "sugar fell off the table" in execution.reason


def test_learned_policy_without_checkpoint_is_refused(world):
    from atr_tamp.executor import PolicyUnavailable
    from atr_tamp.skill import SkillRegistry, get_skill

    registry = SkillRegistry()
    registry._loaded = True  # only the skill registered here, which has no checkpoint
    registry.register(dataclasses.replace(get_skill("place-onto"), checkpoint=None), "test")
    with pytest.raises(PolicyUnavailable, match="place-onto has no learned checkpoint"):
        Executor(world, DOMAIN, policy="learned", registry=registry)


def test_atr_plan_runs_the_closed_loop_in_simulation(tmp_path):
    problem = tmp_path / "tidy.pddl"
    from atr_tamp.scene_graph import to_pddl_problem

    problem.write_text(to_pddl_problem(initial_scene(_problem()), GOAL, name="tidy"))
    gif = tmp_path / "run.gif"
    done = subprocess.run([sys.executable, "-m", "atr_tamp.cli", str(problem), "--json",
                           "--policy", "scripted", "--record", str(gif)],
                          capture_output=True, text=True, cwd=REPO, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["success"] and report["skills_used"] == 2
    assert sorted(map(tuple, report["plan"])) == [("place-nextto", "yogurt", "rack"),
                                                  ("place-onto", "sugar", "container")]
    assert [step["success"] for step in report["steps"]] == [True, True]
    assert gif.stat().st_size > 10_000


def test_readme_main_command_reaches_the_salt_goal_in_simulation():
    """``atr-plan problems/salt_in_container.pddl`` on shipped defaults (seed 0, auto policy)."""
    done = subprocess.run([sys.executable, "-m", "atr_tamp.cli",
                           str(REPO / "problems" / "salt_in_container.pddl"), "--json"],
                          capture_output=True, text=True, cwd=REPO, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["success"] and report["reason"] == "the goal holds"
    attempted = list(dict.fromkeys(tuple(step["action"]) for step in report["steps"]))
    assert attempted == [("pull-with", "salt", "hook"), ("place-onto", "salt", "container"),
                         ("push-under", "container", "rack")]


def test_atr_plan_rejects_an_unrealisable_scene(tmp_path, capsys):
    from atr_tamp.cli import plan_main

    problem = tmp_path / "tower.pddl"
    problem.write_text("""(define (problem tower) (:domain tabletop)
      (:objects table - table salt - can sugar yogurt - box)
      (:init (on salt table) (on sugar salt) (on yogurt salt)
             (inworkspace salt) (inworkspace sugar) (inworkspace yogurt))
      (:goal (on sugar table)))""")
    assert plan_main([str(problem)]) == 2
    assert "salt" in capsys.readouterr().err


def test_atr_eval_reports_sequential_tasks(tmp_path, capsys):
    from atr_tamp.eval_cli import eval_main
    from atr_tamp.scene_graph import to_pddl_problem

    problem = tmp_path / "tidy.pddl"
    problem.write_text(to_pddl_problem(initial_scene(_problem()), GOAL[:1], name="tidy"))
    assert eval_main([str(problem), "--episodes", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    (row,) = report["tasks"]
    assert row["problem"] == "tidy" and row["episodes"] == 2
    assert row["success_rate"] == 1.0 and row["mean_skills"] == 1.0


def test_atr_eval_counts_an_episode_whose_scene_cannot_be_built(tmp_path, capsys,
                                                                monkeypatch):
    from atr_tamp import executor
    from atr_tamp.eval_cli import eval_main
    from atr_tamp.scene_graph import to_pddl_problem
    from atr_tamp.sim.generate import InfeasibleScene

    problem = tmp_path / "tidy.pddl"
    problem.write_text(to_pddl_problem(initial_scene(_problem()), GOAL[:1], name="tidy"))
    real = executor.execute_problem

    def unlucky_second_seed(*args, seed, **kwargs):
        if seed == 1:
            raise InfeasibleScene("no valid scene in 20 attempts")
        return real(*args, seed=seed, **kwargs)

    monkeypatch.setattr(executor, "execute_problem", unlucky_second_seed)
    assert eval_main([str(problem), "--episodes", "2", "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert "episode 2/2: failure: the initial state could not be built" in lines[1]
    (row,) = json.loads(lines[-1])["tasks"]
    assert row["success_rate"] == 0.5 and row["unbuilt_episodes"] == 1


def test_atr_eval_needs_either_a_skill_or_problems(capsys):
    from atr_tamp.eval_cli import eval_main

    for argv in ([], ["--skill", "place-onto", str(REPO / "problems" / "salt_in_container.pddl")]):
        with pytest.raises(SystemExit) as exit_info:
            eval_main(argv)
        assert exit_info.value.code == 2
