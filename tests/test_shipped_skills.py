"""The checkpoints that ship in skills/ load for this package and act well."""

from __future__ import annotations

import pytest
from conftest import BUILTIN_SKILLS, REPO

from atr_tamp.acting import SkillPolicies
from atr_tamp.skill import get_skill

pytestmark = pytest.mark.usefixtures("torch_single_thread")
SHIPPED = [name for name in BUILTIN_SKILLS
           if (REPO / "skills" / f"{name.replace('-', '_')}.pt").is_file()]
#: Successes of 6 generated tasks a shipped checkpoint must reach: most, but for
#: push-under, whose checkpoint solves about half (0.48 of the default suite,
#: docs/benchmarks.md), half; its untrained network solves 0.10.
LEAST_SUCCESSES = {"push-under": 3}


def test_shipped_checkpoints_are_the_registered_ones():
    for name in BUILTIN_SKILLS:
        skill = get_skill(name)
        assert (skill.checkpoint is not None) == (name in SHIPPED), name


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_checkpoint_loads_and_acts_under_auto(name):
    skill = get_skill(name)
    policies = SkillPolicies("auto", [skill])
    assert policies.source(skill) == "learned"
    network = policies.learned[name]
    assert network.skill == name


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_checkpoint_solves_most_generated_tasks(name):
    from atr_tamp.sim.env import SkillEnv

    skill = get_skill(name)
    policies = SkillPolicies("learned", [skill])
    env = SkillEnv(name)
    try:
        rewards = []
        for seed in range(6):
            _, info = env.reset(seed=3000 + seed)
            task = info["task"]
            policies.reseed(seed)
            action = policies(skill, env.world, task.i, task.j, task.env_context)
            rewards.append(env.step(action)[1])
    finally:
        env.close()
    assert sum(rewards) >= LEAST_SUCCESSES.get(name, 4), rewards


@pytest.mark.skipif("place-nextto" not in SHIPPED, reason="no place-nextto checkpoint ships")
def test_the_shipped_place_nextto_leaves_the_opening_of_the_rack_to_the_next_push():
    # unstack_and_store at seed 2: the cream comes off the sugar to go beside the rack, and
    # the sugar is pushed under the rack next, through the side that faces the cream.
    # Released by the middle of that side (the "beside" frame's checkpoint), the cream was
    # pushed under with the sugar, and no plan reached the goal from there. The learned
    # place-nextto acts; the other skills act with their scripted heuristics, so that
    # only place-nextto is under test.
    from atr_tamp.executor import Executor, execute_problem
    from atr_tamp.pddl import load
    from atr_tamp.scene_graph import from_pddl_problem
    from atr_tamp.sim.recording import RecordingWorld

    path = REPO / "problems" / "unstack_and_store.pddl"
    domain, problem = load(REPO / "domains" / "tabletop.pddl", path)
    sizes = from_pddl_problem(path.read_text(), str(path)).start.sizes()
    executor = Executor(RecordingWorld(seed=2), domain, policy="auto")
    learned = executor.policies

    def act(skill, world, i, j):
        if skill.name == "place-nextto":
            return learned(skill, world, i, j)
        return skill.scripted_action(world, i, j)

    executor.policy = act
    try:
        assert learned.source(get_skill("place-nextto")) == "learned"
        execution, _ = execute_problem(domain, problem, sizes=sizes, seed=2,
                                       executor=executor)
    finally:
        executor.world.close()
    assert execution.success, execution.reason
    assert "place-nextto" in [step.action[0] for step in execution.steps]
