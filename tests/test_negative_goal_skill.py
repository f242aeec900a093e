"""A skill whose goal is a deletion (move-apart) samples tasks, succeeds, trains and plans."""

import sys
from pathlib import Path

import numpy as np
import pytest

from atr_tamp.skill import REGISTRY
from atr_tamp.skill_action import skill_action

HERE = Path(__file__).parent / "data" / "move_apart"


@pytest.fixture
def move_apart(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))
    sys.modules.pop("move_apart_plugin", None)
    import move_apart_plugin

    REGISTRY.names()  # load the installed ones first
    REGISTRY.register(move_apart_plugin.skill, "tests/data/move_apart")
    yield move_apart_plugin.skill
    REGISTRY.unregister("move-apart")


def test_its_goal_is_the_deleted_atoms(move_apart):
    action = skill_action(move_apart)
    assert action.goal("milk", "sugar") == (("not", ("nextto", "milk", "sugar")),
                                            ("not", ("nextto", "sugar", "milk")))


def test_sampled_tasks_start_together_and_the_scripted_push_separates_them(move_apart):
    from atr_tamp.sim.env import SkillEnv
    from atr_tamp.sim.tasks import sample_task

    rng = np.random.default_rng(0)
    for _ in range(5):
        task = sample_task("move-apart", rng)
        assert task.scene.has("nextto", task.i, task.j)
    env = SkillEnv("move-apart", points_per_object=16)
    try:
        rewards, reasons = [], []
        for seed in range(6):
            env.reset(seed=seed)
            reward, info = env.execute(
                env.scripted_action())
            rewards.append(reward)
            reasons += info["reasons"]
        assert sum(rewards) >= 4, reasons
        # Doing nothing leaves them together: no success.
        env.reset(seed=0)
        reward, info = env.execute(np.zeros(6))
        assert reward == 0.0 and any("still holds" in r for r in info["reasons"])
    finally:
        env.close()


def test_it_trains_with_atr_train(move_apart, tmp_path):
    from atr_tamp.train_cli import train_main

    assert train_main(["--skill", "move-apart", "--iterations", "3", "--eval-every", "3",
                       "--eval-episodes", "0", "--eval-sampled-episodes", "2",
                       "--points-per-object", "16", "--set", "sampler_batch=8",
                       "--out", str(tmp_path / "run"), "--quiet"]) == 0
    assert (tmp_path / "run" / "policy.pt").is_file()
