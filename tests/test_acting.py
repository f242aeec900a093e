"""Learned policies act in closed loop and in atr-eval through their checkpoints."""

from __future__ import annotations

import dataclasses
import json
import warnings

import numpy as np
import pytest
import torch
from conftest import REPO

from atr_tamp.acting import PolicyUnavailable, SkillPolicies
from atr_tamp.eval_cli import eval_main
from atr_tamp.executor import Executor, goal_atoms, initial_scene
from atr_tamp.pddl import load_domain, make_problem
from atr_tamp.policy import PointCloudPolicy, PolicyConfig
from atr_tamp.scene_graph import EnvironmentContext
from atr_tamp.sim.generate import generate_scene
from atr_tamp.sim.observation import skill_observation
from atr_tamp.skill import SkillRegistry, get_skill

DOMAIN = load_domain(REPO / "domains" / "tabletop.pddl")
PROBLEM = make_problem(
    DOMAIN, {"table": "table", "container": "container", "sugar": "box"},
    [("on", "container", "table"), ("on", "sugar", "table"), ("inworkspace", "container"),
     ("inworkspace", "sugar")],
    [("on", "sugar", "container")], name="sugar-in-container")


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A place-onto checkpoint whose mean differs from the bounds' middle."""
    torch.manual_seed(0)
    network = PointCloudPolicy("place-onto", 64, PolicyConfig(action_frame="objects"))
    with torch.no_grad():
        network.mean_out.bias.copy_(torch.tensor([0.1, -0.2, 0.3, 0.0, 0.1, -0.1]))
    return network.save(tmp_path_factory.mktemp("ckpt") / "place_onto.pt")


def _skill(checkpoint=None):
    return dataclasses.replace(get_skill("place-onto"), checkpoint=checkpoint)


def _scene(world, seed=0):
    world.reset(seed=seed)
    generate_scene(world, initial_scene(PROBLEM), world.rng)


def test_learned_policy_acts_with_the_mean_of_its_checkpoint(world, checkpoint):
    skill = _skill(checkpoint)
    policies = SkillPolicies("learned", [skill], seed=4)
    assert policies.source(skill) == "learned"
    _scene(world)
    action = policies(skill, world, "sugar", "container")

    network = PointCloudPolicy.load(checkpoint, "place-onto")
    observation, _, _ = skill_observation(world, "place-onto", "sugar", "container",
                                       EnvironmentContext(), 64, np.random.default_rng(4),
                                       network.layout)
    np.testing.assert_allclose(action, network.act(observation, deterministic=True))
    scripted = skill.scripted_action(world, "sugar", "container")
    assert np.abs(action - scripted).max() > 0.01


def test_auto_is_learned_only_where_a_checkpoint_exists(checkpoint):
    without = dataclasses.replace(get_skill("pull-with"), checkpoint=None)
    with_checkpoint = _skill(checkpoint)
    policies = SkillPolicies("auto", [with_checkpoint, without])
    assert policies.source(with_checkpoint) == "learned"
    assert policies.source(without) == "scripted"
    assert SkillPolicies("scripted", [with_checkpoint]).source(with_checkpoint) == "scripted"
    with pytest.raises(PolicyUnavailable, match="pull-with has no learned checkpoint"):
        SkillPolicies("learned", [with_checkpoint, without])


def test_a_checkpoint_of_another_skill_is_refused_or_skipped(checkpoint):
    wrong = dataclasses.replace(get_skill("pull-with"), checkpoint=checkpoint)
    with pytest.raises(PolicyUnavailable, match="skill is 'place-onto', expected 'pull-with'"):
        SkillPolicies("learned", [wrong])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        policies = SkillPolicies("auto", [wrong])
    assert policies.source(wrong) == "scripted"
    assert any("acts with its scripted policy" in str(w.message) for w in caught)


def test_a_checkpoint_with_a_config_this_version_lacks_is_skipped_under_auto(checkpoint,
                                                                             tmp_path):
    data = torch.load(checkpoint, weights_only=True)
    data["config"]["action_frame"] = "from-the-future"
    torch.save(data, tmp_path / "future.pt")
    future = _skill(tmp_path / "future.pt")
    with pytest.raises(PolicyUnavailable, match="from-the-future"):
        SkillPolicies("learned", [future])
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        assert SkillPolicies("auto", [future]).source(future) == "scripted"


def test_closed_loop_records_which_policy_acted(world, checkpoint):
    registry = SkillRegistry()
    registry._loaded = True  # only the skill registered here
    registry.register(_skill(checkpoint), "test")
    _scene(world)
    executor = Executor(world, DOMAIN, policy="auto", registry=registry, max_skills=1)
    execution = executor.run(goal_atoms(PROBLEM))
    assert [step.policy for step in execution.steps] == ["learned"]
    assert [step.action for step in execution.steps] == [("place-onto", "sugar", "container")]


def test_exploring_samples_the_gaussian_under_the_policies_seed(world, checkpoint):
    skill = _skill(checkpoint)
    _scene(world)
    means, samples = [], []
    for _ in range(2):
        policies = SkillPolicies("learned", [skill], seed=4)
        means.append(policies(skill, world, "sugar", "container"))
        samples.append(policies(skill, world, "sugar", "container", explore=True))
    np.testing.assert_array_equal(samples[0], samples[1])  # seeded
    assert np.abs(samples[0] - means[0]).max() > 1e-3
    scripted = SkillPolicies("scripted", [skill])
    action, view = scripted.act(skill, world, "sugar", "container", explore=True)
    assert view.perceived  # the oracle's offsets are from perception's reference points
    np.testing.assert_array_equal(action, skill.scripted_action(world, "sugar", "container",
                                                                view))


def test_a_learned_skill_retried_on_the_same_targets_explores(world, checkpoint, monkeypatch):
    registry = SkillRegistry()
    registry._loaded = True  # only the skill registered here
    # A skill that does nothing and never succeeds: the loop retries it until the budget
    # is spent.
    failing = dataclasses.replace(_skill(checkpoint), primitive=lambda *args: None,
                                  succeeded=lambda *args: False)
    registry.register(failing, "test")
    _scene(world)
    executor = Executor(world, DOMAIN, policy="auto", registry=registry, max_skills=3)
    asked = []
    act = executor.policies.__class__.act

    def recording(self, *args, explore=False, **kwargs):
        asked.append(explore)
        return act(self, *args, explore=explore, **kwargs)

    monkeypatch.setattr(executor.policies.__class__, "act", recording)
    execution = executor.run(goal_atoms(PROBLEM))
    assert [step.success for step in execution.steps] == [False, False, False]
    assert asked == [False, True, True]


def test_atr_eval_runs_a_given_checkpoint(checkpoint, capsys):
    code = eval_main(["--skill", "place-onto", "--policy", "learned", "--checkpoint",
                      str(checkpoint), "--episodes", "2", "--seed", "5", "--json"])
    assert code == 0
    out = capsys.readouterr().out
    assert "with the learned policy" in out
    assert json.loads(out.strip().splitlines()[-1])["policy"] == "learned"


def test_atr_eval_refuses_a_checkpoint_it_cannot_use(checkpoint, tmp_path, capsys):
    assert eval_main(["--skill", "pull-with", "--policy", "learned", "--checkpoint",
                      str(checkpoint)]) == 2
    assert "does not fit skill 'pull-with'" in capsys.readouterr().err
    assert eval_main(["--skill", "place-onto", "--policy", "learned", "--checkpoint",
                      str(tmp_path / "missing.pt")]) == 2
    with pytest.raises(SystemExit) as exit_info:
        eval_main(["--skill", "place-onto", "--checkpoint", str(checkpoint)])
    assert exit_info.value.code == 2


def test_a_library_replaces_only_the_named_skills_checkpoints(checkpoint, tmp_path):
    from atr_tamp.skill import REGISTRY, SkillError

    shipped = {name: REGISTRY.get(name).checkpoint for name in REGISTRY.names()}
    library = REGISTRY.with_checkpoints({"place-onto": checkpoint})
    assert library.get("place-onto").checkpoint == checkpoint
    assert {name: library.get(name).checkpoint for name in library.names()
            if name != "place-onto"} == {k: v for k, v in shipped.items() if k != "place-onto"}
    assert {name: REGISTRY.get(name).checkpoint for name in REGISTRY.names()} == shipped
    with pytest.raises(SkillError, match="unknown skill 'no-such-skill'"):
        REGISTRY.with_checkpoints({"no-such-skill": checkpoint})
    with pytest.raises(ValueError, match="missing.pt"):
        REGISTRY.with_checkpoints({"place-onto": tmp_path / "missing.pt"})


def test_the_closed_loop_acts_with_a_library_s_checkpoint(world, checkpoint):
    from atr_tamp.skill import REGISTRY

    executor = Executor(world, DOMAIN, policy="auto",
                        registry=REGISTRY.with_checkpoints({"place-onto": checkpoint}))
    bias = executor.policies.learned["place-onto"].mean_out.bias
    torch.testing.assert_close(bias, PointCloudPolicy.load(checkpoint, "place-onto").mean_out.bias)
    shipped = PointCloudPolicy.load(REGISTRY.get("place-onto").checkpoint, "place-onto")
    assert not torch.equal(bias, shipped.mean_out.bias)


def test_atr_eval_closed_loop_names_the_library_it_acted_with(checkpoint, capsys):
    code = eval_main(["salt_in_container", "--policy", "auto", "--episodes", "1",
                      "--checkpoint", f"place-onto={checkpoint}", "--json"])
    assert code == 0
    out = capsys.readouterr().out
    report = json.loads(out.strip().splitlines()[-1])
    assert report["learned"]["place-onto"]["checkpoint"] == str(checkpoint)
    assert f"place-onto checkpoint {checkpoint}: trained with" in out
    assert report["tasks"][0]["episodes"] == 1


@pytest.mark.parametrize("extra, message", [
    (["--checkpoint", "place-onto"], "give SKILL=FILE"),
    (["--checkpoint", "no-such-skill=x.pt"], "unknown skill 'no-such-skill'"),
    (["--checkpoint", "place-onto=missing.pt"], "no checkpoint file missing.pt"),
    (["--checkpoint", "place-onto=a.pt", "--checkpoint", "place-onto=b.pt"], "twice"),
    (["--policy", "scripted", "--checkpoint", "place-onto=a.pt"], "--policy learned or auto"),
])
def test_atr_eval_closed_loop_refuses_a_bad_checkpoint_argument(extra, message, capsys):
    argv = ["salt_in_container", "--policy", "auto", "--episodes", "1", *extra]
    try:
        code = eval_main(argv)
    except SystemExit as exit_info:  # argparse's usage errors
        code = exit_info.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_atr_plan_takes_a_skill_s_checkpoint(checkpoint, capsys):
    from atr_tamp.cli import plan_main

    assert plan_main(["salt_in_container", "--policy", "learned",
                      "--checkpoint", f"pull-with={checkpoint}"]) == 2
    assert "expected 'pull-with'" in capsys.readouterr().err
    assert plan_main(["salt_in_container", "--checkpoint", "place-onto=missing.pt"]) == 2
    assert "no checkpoint file missing.pt" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        plan_main(["salt_in_container", "--symbolic", "--checkpoint", f"place-onto={checkpoint}"])
    assert exit_info.value.code == 2
