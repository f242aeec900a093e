import json
import random
import time

import pytest
from conftest import BENCHMARKS, REPO
from validation import validate

from atr_tamp import fast_downward
from atr_tamp.grounding import Operator, StripsTask, ground
from atr_tamp.heuristics import HEURISTICS, INFINITY, compiled_core
from atr_tamp.limits import LimitReached
from atr_tamp.pddl import load, make_problem
from atr_tamp.planner import astar, gbfs, plan, plan_task

DOMAIN = REPO / "domains" / "tabletop.pddl"
SEQUENTIAL = sorted((REPO / "problems").glob("*.pddl"))
SINGLE_STEP = sorted((REPO / "problems" / "single_step").glob("*/*.pddl"))
OPTIMAL = json.loads((BENCHMARKS / "optimal_lengths.json").read_text()) if BENCHMARKS else {}
# Instances whose optimal search takes more than a few seconds in pure Python (none since
# the search runs over orbits of symmetric states; keep the hook for new instances).
LONG_INSTANCES: set[str] = set()


# -- the search on toy state spaces, no PDDL involved -------------------------------------

def _chain_task(length: int, shortcut: bool) -> StripsTask:
    """Facts 0..length; op i moves 'at i' to 'at i+1'; optionally a costly shortcut 0 -> end."""
    ops = [Operator(f"step{i}", (), 1 << i, 0, 1 << (i + 1), 1 << i) for i in range(length)]
    if shortcut:
        ops.append(Operator("jump", (), 1, 0, 1 << length, 1, cost=length + 3))
    return StripsTask(facts=tuple((f"at{i}",) for i in range(length + 1)), init=1,
                      goal=1 << length, goal_neg=0, operators=tuple(ops))


@pytest.mark.parametrize("heuristic", sorted(HEURISTICS))
def test_astar_finds_the_cheapest_path_on_a_chain(heuristic):
    task = _chain_task(6, shortcut=True)
    result = plan_task(task, "astar", heuristic)
    assert result.solved
    assert [step[0] for step in result.plan] == [f"step{i}" for i in range(6)]
    assert result.cost == 6


def test_negative_preconditions_and_goals_are_respected():
    # Fact 0 'door-open' forbids 'walk'; goal: at (fact 1) and door closed.
    close = Operator("close", (), 1, 0, 0, 1)
    walk = Operator("walk", (), 0, 1, 2, 0)
    task = StripsTask(facts=(("door-open",), ("at",)), init=1, goal=2, goal_neg=1,
                      operators=(walk, close))
    result = plan_task(task)
    assert result.plan == [("close",), ("walk",)]


def test_exhausted_space_proves_unsolvability():
    # Two states that toggle forever; the goal fact is never added.
    flip = Operator("flip", (), 1, 0, 2, 1)
    flop = Operator("flop", (), 2, 0, 1, 2)
    task = StripsTask(facts=(("a",), ("b",), ("goal",)), init=1, goal=4, goal_neg=0,
                      operators=(flip, flop))
    for search in ("astar", "gbfs"):
        assert plan_task(task, search).status == "unsolvable"


def test_unsolvable_only_through_deletes_is_found_by_search():
    # The relaxed task is solvable (h is finite) but each op destroys what the other needs.
    use_key = Operator("use-key", (), 1, 0, 4, 1 | 2)
    use_card = Operator("use-card", (), 2, 0, 8, 1 | 2)
    task = StripsTask(facts=(("key",), ("card",), ("door1",), ("door2",)), init=3,
                      goal=4 | 8, goal_neg=0, operators=(use_key, use_card))
    assert HEURISTICS["lmcut"](task)(task.init) == 2
    assert plan_task(task).status == "unsolvable"


def test_lmcut_is_admissible_and_dominates_hmax_on_random_tasks():
    rng = random.Random(0)
    for _ in range(30):
        n = 8
        ops = []
        for k in range(12):
            pre = sum(1 << f for f in rng.sample(range(n), rng.randint(0, 2)))
            add = sum(1 << f for f in rng.sample(range(n), rng.randint(1, 2)))
            delete = sum(1 << f for f in rng.sample(range(n), rng.randint(0, 2)))
            ops.append(Operator(f"o{k}", (), pre, 0, add, delete, cost=rng.randint(1, 3)))
        task = StripsTask(facts=tuple((f"f{i}",) for i in range(n)), init=1,
                          goal=(1 << 6) | (1 << 7), goal_neg=0, operators=tuple(ops))
        optimal = plan_task(task, "astar", "hmax")
        lmcut = HEURISTICS["lmcut"](task)(task.init)
        hmax = HEURISTICS["hmax"](task)(task.init)
        assert hmax <= lmcut
        if optimal.solved:
            assert lmcut <= optimal.cost
            assert plan_task(task, "astar", "lmcut").cost == optimal.cost
        else:
            assert plan_task(task, "astar", "lmcut").status == "unsolvable"


def _toggle_task(n: int) -> StripsTask:
    """2^n reachable states; the goal needs bit 0 both set and clear, which only the
    delete relaxation (ignoring negative preconditions) believes possible."""
    ops = [Operator(f"set{i}", (), 0, 1 << i, 1 << i, 0) for i in range(n)]
    ops.append(Operator("finish", (), (1 << n) - 1, 1, 1 << n, 0))
    return StripsTask(facts=tuple((f"b{i}",) for i in range(n + 1)), init=0,
                      goal=1 << n, goal_neg=0, operators=tuple(ops))


def test_time_limit_is_reported_as_timeout():
    def slow_blind(state):
        time.sleep(0.001)
        return 0

    big = _toggle_task(14)
    for search in (astar, gbfs):
        with pytest.raises(LimitReached):
            search(big, slow_blind, time_limit=0.05)
    assert plan_task(big, "astar", "lmcut", time_limit=0.05).status == "timeout"
    assert plan_task(_toggle_task(6), "astar", "lmcut").status == "unsolvable"


# -- grounding and planning on the tabletop domain ----------------------------------------

def _tabletop(name):
    return load(DOMAIN, REPO / "problems" / name)


def test_salt_in_container_has_the_papers_optimal_plan():
    result = plan(*_tabletop("salt_in_container.pddl"))
    assert result.plan == [("pull-with", "salt", "hook"), ("place-onto", "salt", "container"),
                           ("push-under", "container", "rack")]
    assert result.optimal and result.cost == 3


@pytest.mark.parametrize("path", SEQUENTIAL + SINGLE_STEP, ids=lambda p: p.stem)
@pytest.mark.parametrize("search", ["astar", "gbfs"])
def test_tabletop_plans_validate(path, search):
    result = plan(*load(DOMAIN, path), search=search)
    assert result.solved
    assert validate(DOMAIN, path, result.plan)


@pytest.mark.parametrize("path", SINGLE_STEP, ids=lambda p: p.stem)
def test_single_step_tasks_need_exactly_their_skill(path):
    result = plan(*load(DOMAIN, path))
    assert len(result.plan) == 1 and result.plan[0][0] == path.parent.name


def test_sequential_problems_use_all_four_skills():
    used = {step[0] for path in SEQUENTIAL for step in plan(*load(DOMAIN, path)).plan}
    assert used == {"place-onto", "place-nextto", "push-under", "pull-with"}


def test_grounding_prunes_unreachable_instances():
    domain, problem = _tabletop("salt_in_container.pddl")
    task = ground(domain, problem)
    names = {(op.name, *op.args) for op in task.operators}
    # Never a hook as a surface, the table or the rack as moved objects, or a push under a box.
    assert not any(step[0] == "place-onto" and step[2] == "hook" for step in names)
    assert ("pull-with", "salt", "hook") in names
    assert ("pull-with", "hook", "hook") not in names
    # The Cartesian product would have 5 movables x 5 objects per place action; far fewer here.
    assert len(task.operators) < 40


@pytest.mark.parametrize("init, goal, why", [
    # The salt is beyond the workspace and there is no hook to fetch it.
    ([("on", "salt", "table"), ("on", "container", "table"), ("beyondworkspace", "salt"),
      ("inworkspace", "container")], [("on", "salt", "container")], "no tool"),
    # The table is never moved.
    ([("on", "sugar", "table"), ("inworkspace", "sugar")], [("on", "table", "sugar")],
     "fixed furniture"),
])
def test_physically_impossible_goals_are_proven_unsolvable(init, goal, why):
    domain, _ = _tabletop("salt_in_container.pddl")
    objects = {"table": "table", "salt": "can", "container": "container", "sugar": "box"}
    objects = {o: t for o, t in objects.items() if any(o in atom for atom in init + goal)}
    problem = make_problem(domain, objects, init, goal)
    for search in ("astar", "gbfs"):
        assert plan(domain, problem, search=search).status == "unsolvable", why


def test_boxes_must_be_cleared_before_they_are_picked():
    domain, _ = _tabletop("salt_in_container.pddl")
    objects = {"table": "table", "sugar": "box", "cream": "box", "milk": "box"}
    init = [("on", "sugar", "table"), ("on", "cream", "sugar"), ("on", "milk", "table"),
            ("inworkspace", "sugar"), ("inworkspace", "cream"), ("inworkspace", "milk")]
    result = plan(domain, make_problem(domain, objects, init, [("on", "sugar", "milk")]))
    assert len(result.plan) == 2 and result.plan[-1] == ("place-onto", "sugar", "milk")
    assert result.plan[0][1] == "cream"


# -- IPC instances: optimal lengths and validated plans ----------------------------------

def _ipc_params():
    params = []
    for name in sorted(OPTIMAL):
        marks = [pytest.mark.slow] if name in LONG_INSTANCES else []
        params.append(pytest.param(name, marks=marks, id=name))
    return params


@pytest.mark.skipif(BENCHMARKS is None, reason="IPC benchmarks not found beside the repo")
@pytest.mark.parametrize("name", _ipc_params())
def test_ipc_instances_are_solved_optimally(name):
    domain_path = BENCHMARKS / name.split("/")[0] / "domain.pddl"
    problem_path = BENCHMARKS / name
    result = plan(*load(domain_path, problem_path), time_limit=120)
    assert result.solved and result.optimal
    assert result.cost == OPTIMAL[name]
    assert validate(domain_path, problem_path, result.plan)


@pytest.mark.skipif(BENCHMARKS is None, reason="IPC benchmarks not found beside the repo")
@pytest.mark.parametrize("name", ["blocks/probBLOCKS-8-0.pddl",
                                  "logistics00/probLOGISTICS-6-0.pddl",
                                  "depot/p02.pddl", "gripper/prob04.pddl"])
def test_gbfs_finds_valid_plans_quickly(name):
    domain_path = BENCHMARKS / name.split("/")[0] / "domain.pddl"
    result = plan(*load(domain_path, BENCHMARKS / name), search="gbfs", time_limit=60)
    assert result.solved and not result.optimal
    assert result.cost >= OPTIMAL[name]
    assert validate(domain_path, BENCHMARKS / name, result.plan)


# -- the Fast Downward backend ------------------------------------------------------------

needs_fd = pytest.mark.skipif(not fast_downward.available(), reason="up-fast-downward absent")


@needs_fd
def test_fast_downward_agrees_on_the_tabletop_and_falls_back_from_lmcut():
    result = fast_downward.solve_files(DOMAIN, REPO / "problems" / "salt_in_container.pddl")
    assert result.solved and result.cost == 3
    assert "blind" in result.planner  # the domain's negated quantifiers become axioms
    assert validate(DOMAIN, REPO / "problems" / "salt_in_container.pddl", result.plan)


@needs_fd
@pytest.mark.skipif(BENCHMARKS is None, reason="IPC benchmarks not found beside the repo")
def test_fast_downward_uses_lmcut_on_strips():
    name = "blocks/probBLOCKS-5-0.pddl"
    result = fast_downward.solve_files(BENCHMARKS / "blocks" / "domain.pddl", BENCHMARKS / name)
    assert result.solved and result.cost == OPTIMAL[name] and "lmcut" in result.planner


def test_infinity_is_returned_for_relaxed_dead_ends():
    task = StripsTask(facts=(("a",), ("b",)), init=1, goal=2, goal_neg=0, operators=())
    for name, factory in HEURISTICS.items():
        assert factory(task)(task.init) == INFINITY, name


@needs_fd
@pytest.mark.skipif(BENCHMARKS is None, reason="IPC benchmarks not found beside the repo")
def test_fast_downward_time_out_leaves_no_process_behind(tmp_path):
    import subprocess as sp

    # Gripper with 30 balls: translated in a moment, but blind search would take Fast
    # Downward hours, so it is cut off mid-search on any machine (logistics-6-0, used
    # before, was solved within the second on a fast one).
    balls = [f"ball{k}" for k in range(1, 31)]
    problem = tmp_path / "gripper-30-balls.pddl"
    problem.write_text(
        "(define (problem gripper-30-balls) (:domain gripper-strips)\n"
        f" (:objects rooma roomb left right {' '.join(balls)})\n"
        " (:init (room rooma) (room roomb) (at-robby rooma) (free left) (free right)"
        " (gripper left) (gripper right)"
        + "".join(f" (ball {b}) (at {b} rooma)" for b in balls) + ")\n"
        " (:goal (and" + "".join(f" (at {b} roomb)" for b in balls) + ")))\n")
    result = fast_downward.solve_files(BENCHMARKS / "gripper" / "domain.pddl", problem,
                                       search="astar(blind())", time_limit=1.0)
    assert result.status == "timeout"
    time.sleep(0.2)
    running = sp.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert "gripper-30-balls" not in running and "--internal-plan-file" not in running


def test_applicable_groundings_match_the_full_grounding_on_random_scenes():
    import numpy as np

    from atr_tamp.grounding import applicable_groundings
    from atr_tamp.sim import tasks
    from atr_tamp.skill_action import skill_action, skills_domain

    rng = np.random.default_rng(7)
    domain = skills_domain()
    found = 0
    for k in range(120):
        skill = ("place-onto", "place-nextto", "push-under", "pull-with")[k % 4]
        graph = tasks._random_scene(rng, skill_action(skill))
        problem = make_problem(domain, graph.objects(), graph.to_propositions(),
                               sorted(graph.to_propositions())[:1])
        strips = ground(domain, problem)
        expected = sorted(op.args for op in strips.operators
                          if op.name == skill and op.applicable(strips.init))
        assert sorted(applicable_groundings(domain, problem, skill)) == expected
        found += len(expected)
    assert found > 200  # the scenes offer many applicable actions, not none


# -- bounds: every stage checks the clock and the memory -----------------------------------------

def test_symmetry_detection_checks_the_clock():
    from atr_tamp.limits import Limits
    from atr_tamp.symmetry import find_symmetries

    domain_path = REPO / "domains" / "tabletop.pddl"
    task = ground(*load(domain_path, REPO / "problems" / "unstack_and_store.pddl"))
    with pytest.raises(LimitReached) as reached:
        find_symmetries(task, Limits(0.0))
    assert reached.value.bound == "time" and reached.value.stage == "symmetry detection"


def test_reading_and_grounding_check_the_limits(tmp_path):
    from atr_tamp.limits import Limits, resident_bytes

    problem = tmp_path / "p.pddl"
    problem.write_text("(define (problem p) (:domain tabletop) (:objects table - table)\n"
                       " (:init " + "(on table table) " * 20_000 + ") (:goal (and)))")
    with pytest.raises(LimitReached) as reached:
        load(DOMAIN, problem, Limits(0.0))
    assert reached.value.stage == f"reading {problem}"
    domain, salt = _tabletop("salt_in_container.pddl")
    with pytest.raises(LimitReached, match="memory limit of 1 MB was reached during grounding"):
        ground(domain, salt, Limits(max_memory_mb=1))
    result = plan(domain, salt, limits=Limits(max_memory_mb=resident_bytes() / 2**20 / 2))
    assert result.status == "memory-limit" and "grounding" in result.message


# -- action costs and conditional effects ----------------------------------------------------------

IPC_FEATURES = BENCHMARKS / "ipc-features" if BENCHMARKS else None
OPTIMAL_COSTS = (json.loads((IPC_FEATURES / "optimal_costs.json").read_text())
                 if IPC_FEATURES is not None and IPC_FEATURES.is_dir() else {})


def _feature_domain(problem):
    domain = problem.parent / "domain.pddl"
    return domain if domain.is_file() else problem.parent / f"{problem.stem}-domain.pddl"


@pytest.mark.skipif(not OPTIMAL_COSTS, reason="ipc-features not found beside the repo")
@pytest.mark.parametrize("name", sorted(OPTIMAL_COSTS))
def test_ipc_feature_instances_are_solved_at_their_optimal_cost(name):
    from validation import validated_cost

    problem_path = IPC_FEATURES / name
    domain_path = _feature_domain(problem_path)
    result = plan(*load(domain_path, problem_path), time_limit=120)
    assert result.solved and result.optimal
    assert result.cost == OPTIMAL_COSTS[name]
    assert validated_cost(domain_path, problem_path, result.plan) == result.cost


def test_costs_count_only_under_the_metric(tmp_path):
    from test_pddl import COSTED, COSTED_PROBLEM
    from validation import validated_cost

    # In the sections' standard order and spacing, which unified-planning reads.
    domain_path = tmp_path / "roads.pddl"
    domain_path.write_text(COSTED.replace("(at?a)", "(at ?a)").replace(
        "  (:predicates (at ?p - place) (road ?a ?b - place))\n  (:types place - object)",
        "  (:types place - object)\n  (:predicates (at ?p - place) (road ?a ?b - place))"))
    with_metric = tmp_path / "trip.pddl"
    lines = COSTED_PROBLEM.splitlines()
    with_metric.write_text("\n".join([lines[0], lines[-1][:-1], *lines[3:5], lines[2],
                                      lines[1], ")"]))
    result = plan(*load(domain_path, with_metric))
    assert result.plan == [("drive", "a", "b"), ("drive", "b", "c")] and result.cost == 5
    assert validated_cost(domain_path, with_metric, result.plan) == 5
    for heuristic in ("hmax", "lmcut"):
        assert plan(*load(domain_path, with_metric), heuristic=heuristic).cost == 5
    plain = tmp_path / "plain.pddl"
    plain.write_text(COSTED_PROBLEM.replace("(:metric minimize (total-cost))", ""))
    result = plan(*load(domain_path, plain))
    assert result.cost == 1 and result.plan[0][0] == "fly"  # without a metric, length counts


def _conditional_task(rng, n=7):
    """A random task whose operators have conditional effects (fact 6 is the goal)."""
    def some(k):
        return sum(1 << f for f in rng.sample(range(n), k))

    ops = []
    for k in range(9):
        effects = tuple((some(rng.randint(1, 2)), 0, some(1), some(rng.randint(0, 1)))
                        for _ in range(rng.randint(0, 2)))
        ops.append(Operator(f"o{k}", (), some(rng.randint(0, 2)), 0, some(rng.randint(0, 1)),
                            some(rng.randint(0, 1)), cost=rng.randint(0, 3), effects=effects))
    return StripsTask(facts=tuple((f"f{i}",) for i in range(n)), init=1 | 2, goal=1 << 6,
                      goal_neg=0, operators=tuple(ops))


def _blind(task):
    return lambda state: 0 if task.goal_reached(state) else 0


def test_conditional_effects_fire_in_the_state_they_are_applied_in():
    # 'press' lights the lamp only when the power is on; 'switch' turns the power on.
    press = Operator("press", (), 0, 0, 0, 0, effects=((1, 0, 2, 0),))
    switch = Operator("switch", (), 0, 0, 1, 0)
    task = StripsTask(facts=(("power",), ("lamp",)), init=0, goal=2, goal_neg=0,
                      operators=(press, switch))
    assert press.apply(0) == 0 and press.apply(1) == 3
    for heuristic in sorted(HEURISTICS):
        assert plan_task(task, "astar", heuristic).plan == [("switch",), ("press",)]


def test_lmcut_stays_admissible_with_conditional_effects():
    rng = random.Random(3)
    checked = 0
    for _ in range(300):
        task = _conditional_task(rng)
        ops, _ = astar(task, _blind(task))
        if ops is None:
            assert plan_task(task, "astar", "lmcut").status == "unsolvable"
            continue
        optimal = sum(op.cost for op in ops)
        for heuristic in ("lmcut", "hmax"):
            assert HEURISTICS[heuristic](task)(task.init) <= optimal
            assert plan_task(task, "astar", heuristic).cost == optimal
        checked += 1
    assert checked > 50


def test_conditional_effects_are_simplified_against_the_precondition(tmp_path):
    domain_path = IPC_FEATURES / "schedule" / "domain.pddl" if IPC_FEATURES else None
    if domain_path is None or not domain_path.is_file():
        pytest.skip("ipc-features not found beside the repo")
    task = ground(*load(domain_path, IPC_FEATURES / "schedule" / "probschedule-2-0.pddl"))
    # (when (not (objscheduled)) (objscheduled)) is an add, (when (painted ?x ?c) (not
    # (painted ?x ?c))) a delete: schedule keeps no conditional effect at all.
    assert task.operators and not any(op.effects for op in task.operators)
    miconic = ground(*load(IPC_FEATURES / "miconic-fulladl" / "domain.pddl",
                           IPC_FEATURES / "miconic-fulladl" / "f2-0.pddl"))
    assert any(op.effects for op in miconic.operators)


# -- the compiled core of h_max and LM-cut -----------------------------------------------------

needs_core = pytest.mark.skipif(compiled_core() is None, reason="no C compiler")


@needs_core
def test_the_compiled_core_computes_what_the_python_code_computes():
    from atr_tamp.heuristics import hmax_heuristic, lmcut_heuristic

    rng = random.Random(11)
    tasks = [_conditional_task(rng) for _ in range(150)]
    for name in ["blocks/probBLOCKS-6-0.pddl", "depot/p01.pddl"] if BENCHMARKS else []:
        tasks.append(ground(*load(BENCHMARKS / name.split("/")[0] / "domain.pddl",
                                  BENCHMARKS / name)))
    tasks.append(ground(*_tabletop("unstack_and_store.pddl")))
    for task in tasks:
        states = [task.init]
        for _ in range(20):  # a random walk through the task's states
            moves = [op.apply(states[-1]) for op in task.operators
                     if op.applicable(states[-1])]
            states.append(rng.choice(moves) if moves else task.init)
        for factory in (lmcut_heuristic, hmax_heuristic):
            python, compiled = factory(task, compiled=False), factory(task, compiled=True)
            assert [python(s) for s in states] == [compiled(s) for s in states]


def test_a_goal_too_large_in_disjunctive_normal_form_is_refused_naming_the_file(tmp_path):
    from atr_tamp.grounding import MAX_DISJUNCTS
    from atr_tamp.pddl import PDDLError

    pairs = [f"(or (on {a} {b}) (on {b} {a}))" for a, b in
             [("box1", "box2"), ("box2", "box3"), ("box3", "box1")] * 6]
    assert 2 ** len(pairs) > MAX_DISJUNCTS
    problem = tmp_path / "wide.pddl"
    problem.write_text("(define (problem wide) (:domain tabletop)\n"
                       " (:objects table - table box1 box2 box3 - box)\n"
                       " (:init (on box1 table) (on box2 table) (on box3 table) (inworkspace box1)"
                       " (inworkspace box2) (inworkspace box3))\n"
                       f" (:goal (and {' '.join(pairs)})))\n")
    with pytest.raises(PDDLError) as info:
        plan(*load(DOMAIN, problem))
    assert info.value.path == str(problem)
    assert f"the goal has more than {MAX_DISJUNCTS} disjuncts" in info.value.message
