import pytest
from conftest import BENCHMARKS
from validation import validate

from atr_tamp.grounding import ground
from atr_tamp.pddl import load
from atr_tamp.planner import plan
from atr_tamp.symmetry import find_symmetries

needs_ipc = pytest.mark.skipif(BENCHMARKS is None, reason="IPC benchmarks not found")


def _load(name):
    return load(BENCHMARKS / name.split("/")[0] / "domain.pddl", BENCHMARKS / name)


@needs_ipc
def test_gripper_balls_and_grippers_are_interchangeable():
    task = ground(*_load("gripper/prob01.pddl"))
    classes = sorted(cls.objects for cls in find_symmetries(task).classes)
    assert classes == [("ball1", "ball2", "ball3", "ball4"), ("left", "right")]


@needs_ipc
def test_blocks_with_distinct_goals_have_no_symmetry():
    task = ground(*_load("blocks/probBLOCKS-6-0.pddl"))
    assert not find_symmetries(task)


@needs_ipc
def test_canonical_states_are_symmetric_images_with_equal_heuristic_values():
    from atr_tamp.heuristics import lmcut_heuristic

    task = ground(*_load("gripper/prob02.pddl"))
    symmetries = find_symmetries(task)
    h = lmcut_heuristic(task)
    state = task.init
    for _ in range(6):  # walk a few steps and compare each state with its representative
        op, state = next(iter(task.successors(state)))
        canonical, renaming = symmetries.canonical(state)
        assert symmetries.rename_state(state, renaming) == canonical
        assert len(list(task.successors(canonical))) == len(list(task.successors(state)))
        assert h(canonical) == h(state)
        assert symmetries.canonical(canonical)[0] == canonical


@needs_ipc
@pytest.mark.parametrize("name", ["gripper/prob03.pddl", "logistics00/probLOGISTICS-4-0.pddl",
                                  "depot/p01.pddl"])
def test_orbit_search_keeps_plans_optimal_and_valid(name):
    domain, problem = _load(name)
    reduced = plan(domain, problem, symmetry=True)
    full = plan(domain, problem, symmetry=False)
    assert reduced.cost == full.cost
    assert reduced.expanded <= full.expanded
    domain_path = BENCHMARKS / name.split("/")[0] / "domain.pddl"
    assert validate(domain_path, BENCHMARKS / name, reduced.plan)


def test_a_goal_marked_unreachable_by_grounding_has_no_symmetries():
    from atr_tamp.grounding import StripsTask

    task = StripsTask(facts=(("a",),), init=1, goal=1 << 1, goal_neg=0, operators=())
    assert not find_symmetries(task)
