"""The evaluation suites and the baselines a learned policy must beat."""

import json

import numpy as np
import pytest

from atr_tamp import baselines, suites
from atr_tamp.baselines import ConstantSearch, best_constant, constant_policy, untrained_policy
from atr_tamp.policy import PolicyConfig
from atr_tamp.sim.objects import DEFAULT_SIZES
from atr_tamp.sim.tasks import SIZE_JITTER

pytestmark = pytest.mark.usefixtures("torch_single_thread")


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ATR_TAMP_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_the_wide_suite_is_a_fixed_cached_list_the_scripted_policy_solves(cache, monkeypatch):
    first = suites.wide_episodes("pull-with", 4)
    assert len(first) == 4 and all(episode.task is not None for episode in first)
    [saved] = (cache / "suites").glob("wide-pull-with-*.json")
    record = json.loads(saved.read_text())
    assert len(record["kept"]) == 4 and record["tried"] >= 4
    # Sizes from the types' whole ranges: some hook far from its default's jitter.
    hooks = [episode.task.scene.size(name) for episode in first
             for name, type_ in episode.task.scene.objects().items() if type_ == "hook"]
    default = np.asarray(DEFAULT_SIZES["hook"])
    assert any(np.any(np.abs(np.asarray(size) / default - 1) > SIZE_JITTER) for size in hooks)
    # The list is read back, not searched again.
    monkeypatch.setattr(suites, "_extend", lambda *args: pytest.fail("searched again"))
    again = suites.wide_episodes("pull-with", 4)
    assert [(e.task.i, e.task.j, e.seed) for e in again] == [
        (e.task.i, e.task.j, e.seed) for e in first]


def test_the_wide_suite_keeps_tasks_the_scripted_policy_solves_as_evaluated():
    """Replayed as atr-eval runs it (a fresh environment, its default clouds), each succeeds."""
    from atr_tamp.sim.env import SkillEnv

    episodes = suites.wide_episodes("push-under", 3)
    env = SkillEnv("push-under")
    try:
        for episode in episodes:
            env.reset(seed=episode.seed, options={"task": episode.task})
            reward, info = env.execute(env.scripted_action())
            assert reward > 0, (episode.seed, info["message"], info["reasons"])
    finally:
        env.close()


def test_suites_give_problems_cycled_and_default_seeds(repo):
    problems = suites.suite_episodes("place-onto", "problems", 7, seed=3)
    assert len({episode.task.name for episode in problems}) == 5
    assert [episode.seed for episode in problems] == list(range(3, 10))
    default = suites.suite_episodes("place-onto", "default", 3, seed=8)
    assert [(e.task, e.seed) for e in default] == [(None, 8), (None, 9), (None, 10)]
    with pytest.raises(ValueError, match="unknown suite"):
        suites.suite_episodes("place-onto", "hard", 3)


def test_a_constant_policy_acts_the_same_whatever_it_sees():
    from atr_tamp.sim.env import SkillEnv

    u = np.array([0.2, -0.1, 0.3, 0.0, 0.5, -0.4])
    policy = constant_policy("place-onto", u, PolicyConfig(), 16)
    env = SkillEnv("place-onto", points_per_object=16)
    try:
        actions = [policy.act(env.reset(seed=seed)[0], deterministic=True) for seed in (1, 2)]
    finally:
        env.close()
    bounds = policy.bounds
    expected = (np.asarray(bounds.low) + np.asarray(bounds.high)) / 2 + (
        np.asarray(bounds.high) - np.asarray(bounds.low)) / 2 * np.tanh(np.arctanh(u))
    for action in actions:
        np.testing.assert_allclose(action, expected, atol=1e-5)
    assert untrained_policy("place-onto", PolicyConfig(), 16).points_per_object == 16


def test_the_constant_search_is_cached_by_skill_frame_and_suite(cache, monkeypatch):
    tiny = ConstantSearch(tasks=3, population=3, elites=1, rounds=1)
    u, score = best_constant("place-onto", PolicyConfig(), "default", search=tiny)
    assert u.shape == (6,) and 0.0 <= score <= 1.0
    assert len(list((cache / "constants").glob("place-onto-*.json"))) == 1
    monkeypatch.setattr(baselines, "_search", lambda *args: pytest.fail("searched again"))
    again, _ = best_constant("place-onto", PolicyConfig(), "default", search=tiny)
    np.testing.assert_array_equal(u, again)
    monkeypatch.undo()
    monkeypatch.setenv("ATR_TAMP_CACHE", str(cache))
    other = PolicyConfig(action_frame="objects")
    best_constant("place-onto", other, "default", search=tiny)
    assert len(list((cache / "constants").glob("place-onto-*.json"))) == 2


def test_the_problems_constant_is_keyed_by_the_problem_files(tmp_path, monkeypatch):
    import atr_tamp.suites as suites

    source = suites.problem_folder("place-onto")
    folder = tmp_path / "problems"
    folder.mkdir()
    for path in sorted(source.glob("*.pddl"))[:2]:
        (folder / path.name).write_bytes(path.read_bytes())
    monkeypatch.setattr(suites, "problem_folder", lambda skill: folder)
    search, config = ConstantSearch(), PolicyConfig()
    before = baselines._key("place-onto", config, "problems", 120, search)
    edited = sorted(folder.glob("*.pddl"))[0]
    edited.write_text(";; size box 0.05 0.05 0.05\n" + edited.read_text())
    assert baselines._key("place-onto", config, "problems", 120, search) != before


def _other_scripted_policy(world, i, j):
    """A scripted policy from another module than the built-in skill's."""
    return np.zeros(6)


def test_caches_are_keyed_by_the_skills_code(monkeypatch):
    import dataclasses

    import atr_tamp.skill as skill_module

    search, config = ConstantSearch(), PolicyConfig()
    key = baselines._key("place-onto", config, "default", 120, search)
    fingerprint = suites._fingerprint("place-onto", suites.WIDE_SEED, 120)
    assert suites.skill_code_digest("place-onto") == suites.skill_code_digest("place-onto")
    assert suites.skill_code_digest("place-onto") != suites.skill_code_digest("pull-with")
    shipped = skill_module.get_skill("place-onto")
    edited = dataclasses.replace(shipped, scripted_policy=_other_scripted_policy)
    real_get = skill_module.get_skill
    monkeypatch.setattr(skill_module, "get_skill",
                        lambda name: edited if name == "place-onto" else real_get(name))
    # Another scripted policy: the cached constant and wide list are stale.
    assert baselines._key("place-onto", config, "default", 120, search) != key
    assert suites._fingerprint("place-onto", suites.WIDE_SEED, 120) != fingerprint


def test_atr_eval_runs_the_baselines(cache, capsys):
    from atr_tamp.eval_cli import eval_main

    config = PolicyConfig()
    key = baselines._key("place-onto", config, "default", 120, ConstantSearch())
    path = cache / "constants" / f"place-onto-{key}.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"u": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "score": 0.5}))
    assert eval_main(["--skill", "place-onto", "--policy", "constant", "--frame", "world",
                      "--heights", "reference", "--episodes", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["source"].startswith("constant") and report["episodes"] == 2
    assert eval_main(["--skill", "place-onto", "--policy", "untrained", "--episodes", "1",
                      "--suite", "problems", "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["source"] == "untrained" and report["suite"] == "problems"


def test_the_constant_search_starts_at_the_scripted_actions_median(cache):
    # In the objects' frames the scripted pulls' median, as one constant, solves most
    # pull-with tasks; the bounds' middle none (measured: 5 and 0 of these 6).
    config = PolicyConfig(action_frame="objects")
    one_round = dict(tasks=6, population=1, elites=1, rounds=1)
    u, from_scripted = best_constant("pull-with", config, "default",
                                     search=ConstantSearch(**one_round))
    _, from_middle = best_constant("pull-with", config, "default",
                                   search=ConstantSearch(**one_round, scripted_start=False))
    assert from_scripted >= 0.5 > from_middle
    assert np.abs(u).max() > 0.05  # not the middle
