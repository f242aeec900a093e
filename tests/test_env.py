"""Each skill as a gymnasium.Env: spaces, the reset/step contract and check_env."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from conftest import BUILTIN_SKILLS
from gymnasium.utils.env_checker import check_env

from atr_tamp.sim.env import SkillEnv
from atr_tamp.sim.perception import perceive
from atr_tamp.sim.tasks import sample_task
from atr_tamp.skill import SkillError
from atr_tamp.vocabulary import MAX_OBJECTS


@pytest.fixture(scope="module", params=BUILTIN_SKILLS)
def env(request: pytest.FixtureRequest) -> Iterator[SkillEnv]:
    environment = SkillEnv(request.param, points_per_object=32)
    yield environment
    environment.close()


def test_check_env_passes(env: SkillEnv) -> None:
    check_env(env, skip_render_check=True)


def test_reset_returns_the_task_and_an_observation_in_the_space(env: SkillEnv) -> None:
    task = sample_task(env.skill, np.random.default_rng(5))
    obs, info = env.reset(seed=5, options={"task": task})
    assert info["task"] is task
    assert env.observation_space.contains(obs)
    assert obs["points"].shape == (MAX_OBJECTS, 32, 3)
    assert obs["mask"].sum() == len(task.scene.objects())
    order = env.layout.slot_order(task.scene)
    assert [order[k] for k in obs["targets"]] == [task.i, task.j]
    # The target objects are seen: their clouds are not all zeros.
    for slot in obs["targets"]:
        assert np.abs(obs["points"][slot]).sum() > 0


def test_step_terminates_with_a_binary_reward_and_the_outcome(env: SkillEnv) -> None:
    env.reset(seed=11)
    action = env.scripted_action()
    obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
    assert reward in (0.0, 1.0)
    assert terminated is True and truncated is False
    assert {"clipped", "message", "steps"} <= set(info)
    assert info["steps"] > 100
    assert env.observation_space.contains(obs)


def test_execute_is_step_without_the_final_observation(env: SkillEnv) -> None:
    """Same reward and outcome; the next episode of the same seed is the same too."""
    outcomes = []
    for run in (env.step, env.execute):
        env.reset(seed=11)
        action = env.scripted_action()
        result = run(action.astype(np.float32))
        reward, info = (result[1], result[4]) if len(result) == 5 else result
        obs, _ = env.reset(seed=12)
        outcomes.append((reward, info["steps"], info["success"], obs["points"].sum()))
    assert outcomes[0] == outcomes[1]
    assert outcomes[0][1] > 100


def test_out_of_bounds_action_is_reported_as_clipped() -> None:
    env = SkillEnv("place-onto", points_per_object=16)
    try:
        env.reset(seed=2)
        _, reward, _, _, info = env.step(np.full(6, 10.0))
        assert info["clipped"] is True
        assert reward == 0.0
    finally:
        env.close()


def test_task_of_another_skill_is_refused() -> None:
    env = SkillEnv("push-under", points_per_object=16)
    try:
        with pytest.raises(ValueError, match="place-onto"):
            env.reset(options={"task": sample_task("place-onto", np.random.default_rng(0))})
    finally:
        env.close()


def test_unknown_skill_names_the_known_ones() -> None:
    with pytest.raises(SkillError, match="unknown skill 'juggle'.*place-onto"):
        SkillEnv("juggle")


def test_a_task_with_an_object_beside_the_rack_is_built_and_perceived_as_drawn() -> None:
    task = sample_task("push-under", np.random.default_rng(3), beside_rack_chance=1.0)
    [neighbour] = [a for _, a, b in task.scene.relations("nextto") if b == "rack"]
    env = SkillEnv("push-under", points_per_object=16)
    try:
        env.reset(seed=3, options={"task": task})
        assert perceive(env.world).has("nextto", neighbour, "rack")
    finally:
        env.close()
