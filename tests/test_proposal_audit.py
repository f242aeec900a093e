"""The proposal audit: what a sampler proposes, measured apart from training."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from atr_tamp.proposal_audit import ProposalAudit, roc_auc, structure_key, type_set
from atr_tamp.scene_graph import TaskVectorLayout
from atr_tamp.task import PriorConfig, TaskParams, TaskPrior
from atr_tamp.train import TrainConfig, train

pytestmark = pytest.mark.usefixtures("torch_single_thread")


def test_roc_auc_ranks_positives_above_negatives_with_ties_counting_half():
    labels = np.array([0, 0, 1, 1], dtype=bool)
    assert roc_auc(np.array([0.1, 0.2, 0.8, 0.9]), labels) == 1.0
    assert roc_auc(np.array([0.9, 0.8, 0.2, 0.1]), labels) == 0.0
    assert roc_auc(np.array([0.5, 0.5, 0.5, 0.5]), labels) == 0.5
    assert roc_auc(np.array([0.1, 0.6, 0.6, 0.9]), labels) == pytest.approx(0.875)
    assert roc_auc(np.array([0.1, 0.2]), np.array([1, 1], dtype=bool)) is None


def _audit(skill: str, per_window: int = 8) -> ProposalAudit:
    return ProposalAudit(skill, PriorConfig(), TaskVectorLayout(max_skill_contexts=1), 0,
                         per_window, 120)


def test_feasible_needs_a_scene_that_builds_an_action_that_applies_and_the_oracle():
    audit = _audit("place-onto")
    generated = TaskPrior(np.random.default_rng(1), PriorConfig(p_generator=1.0),
                          audit.layout)
    try:
        assert sum(audit.feasible(generated.sample("place-onto")) for _ in range(4)) >= 3
        task = generated.sample("place-onto")
        # The same scene asking for what already holds: i onto what it stands on.
        (support,) = [fact[2] for fact in task.scene.to_propositions()
                      if fact[0] == "on" and fact[1] == task.i]
        held = TaskParams(task.scene, (("place-onto", task.i, support),))
        assert not audit.feasible(held)
        # Upside down: the table onto i does not apply.
        assert not audit.feasible(TaskParams(task.scene, (("place-onto", "table", task.i),)))
    finally:
        audit.close()


def test_structures_are_equal_up_to_renaming():
    prior = TaskPrior(np.random.default_rng(5))
    task = prior.sample("push-under")
    layout = TaskVectorLayout(max_skill_contexts=1)
    again = TaskParams.from_vector(task.to_vector(layout), layout)
    assert structure_key(again) == structure_key(task) and type_set(again) == type_set(task)
    other = prior.sample("push-under")
    assert structure_key(other) != structure_key(task)


def test_the_reservoir_keeps_per_window_proposals_and_restores_exactly():
    audit = _audit("place-onto", per_window=5)
    prior = TaskPrior(np.random.default_rng(2))
    for _ in range(30):
        audit.add(prior.sample("place-onto"))
    assert len(audit.window.vectors) == 5 and audit.window.seen == 30
    copy = _audit("place-onto", per_window=5)
    copy.load_state_dict(audit.state_dict())
    task = prior.sample("place-onto")
    audit.add(task)
    copy.add(task)
    np.testing.assert_array_equal(np.stack(audit.window.vectors), np.stack(copy.window.vectors))


def _tiny(audit: int) -> TrainConfig:
    return TrainConfig(skill="place-onto", iterations=6, eval_every=3, eval_episodes=1,
                       eval_sampled_episodes=1, learning_starts=1, audit_proposals=audit,
                       typed_targets=True, applicable_targets=True, seed=3)


def test_the_audit_fills_the_curve_and_leaves_training_unchanged(tmp_path):
    audited = train(_tiny(3), tmp_path / "audited", progress=lambda line: None)
    plain = train(_tiny(0), tmp_path / "plain", progress=lambda line: None)
    for with_audit, without in zip(audited.curve, plain.curve, strict=True):
        for key in ("problem_success", "sampled_success", "train_success",
                    "successes_stored"):
            assert with_audit[key] == without[key]
    assert all(row.get("proposal_feasible") is None for row in plain.curve)
    later = audited.curve[1:]
    assert all(0.0 <= row["proposal_feasible"] <= 1.0 for row in later)
    assert all(row["value_auc"] is None or 0.0 <= row["value_auc"] <= 1.0
               for row in audited.curve)
    a = torch.load(tmp_path / "audited" / "policy.pt", weights_only=True)["state_dict"]
    b = torch.load(tmp_path / "plain" / "policy.pt", weights_only=True)["state_dict"]
    assert all(torch.equal(a[name], b[name]) for name in a)
    header = (tmp_path / "audited" / "learning_curve.csv").read_text().splitlines()[0]
    assert header.endswith("proposal_feasible,value_auc,proposal_structures,"
                           "proposal_type_sets,proposal_knn")
