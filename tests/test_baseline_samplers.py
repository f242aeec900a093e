"""The baselines ATR is compared with: VDS, PLR and the two ablations of ATR's score."""

from __future__ import annotations

import numpy as np
import pytest

from atr_tamp.samplers import (
    ATRConfig,
    DiversityOnlySampler,
    FeasibilityOnlySampler,
    PLRConfig,
    PLRSampler,
    VDSConfig,
    VDSSampler,
    make_sampler,
)
from atr_tamp.task import PriorConfig, TaskParams, TaskPrior, to_vectors

SKILL = "place-onto"

pytestmark = pytest.mark.usefixtures("torch_single_thread")


def _box_rule(task: TaskParams) -> float:
    return float(task.objects[task.i] == "box")


#: The paper's uniform draw of the targets: these tests' tasks pick any object as i.
UNTYPED = PriorConfig(typed_targets=False)


def _labelled(count: int, seed: int = 1) -> list[tuple[TaskParams, float]]:
    prior = TaskPrior(np.random.default_rng(seed), UNTYPED)
    return [(task, _box_rule(task)) for task in prior.sample_batch(SKILL, count)]


# -- the ablations ---------------------------------------------------------------------

def test_the_ablations_score_by_one_term_each():
    experience = _labelled(40)
    vectors = to_vectors([task for task, _ in _labelled(16, seed=2)])
    feasibility = make_sampler("feasibility-only", SKILL, np.random.default_rng(0))
    diversity = make_sampler("diversity-only", SKILL, np.random.default_rng(0))
    assert isinstance(feasibility, FeasibilityOnlySampler)
    assert isinstance(diversity, DiversityOnlySampler)
    assert (feasibility.config.beta, feasibility.config.value_weight) == (0.0, 1.0)
    assert (diversity.config.beta, diversity.config.value_weight) == (0.1, 0.0)
    for sampler in (feasibility, diversity):
        sampler.update(experience)
    only_value = feasibility.scores(vectors)
    assert np.allclose(only_value.score, only_value.value)
    only_distance = diversity.scores(vectors)
    assert np.allclose(only_distance.score, 0.1 * only_distance.diversity)
    assert only_distance.diversity.max() > 0
    with pytest.raises(TypeError, match="FeasibilityOnlyConfig"):
        make_sampler("feasibility-only", SKILL, np.random.default_rng(0), ATRConfig())


# -- VDS -------------------------------------------------------------------------------

def test_vds_draws_each_task_in_proportion_to_the_disagreement(monkeypatch):
    sampler = VDSSampler(SKILL, np.random.default_rng(0), VDSConfig(batch_size=32))
    # Disagreement only on tasks whose i is a box: every pick is one.
    monkeypatch.setattr(sampler, "disagreement", lambda vectors: np.array(
        [_box_rule(TaskParams.from_vector(v)) for v in vectors]))
    assert all(_box_rule(task) for task in sampler.propose(60))
    # No disagreement anywhere: the draw is uniform over the batch, like the prior.
    monkeypatch.setattr(sampler, "disagreement", lambda vectors: np.zeros(len(vectors)))
    uniform = np.mean([_box_rule(task) for task in sampler.propose(300)])
    prior = np.mean([_box_rule(task) for task, _ in _labelled(1000)])
    print(f"share of box tasks: prior {prior:.3f}, VDS without disagreement {uniform:.3f}")
    assert abs(uniform - prior) < 0.1


def test_vds_members_agree_where_they_learned_and_disagree_elsewhere():
    config = VDSConfig(learning_rate=3e-3, gradient_steps=20, prior=UNTYPED)
    sampler = VDSSampler(SKILL, np.random.default_rng(0), config)
    experience = _labelled(320)
    for start in range(0, len(experience), 64):  # 100 steps per member
        sampler.update(experience[start:start + 64])
    assert sampler.num_stored == 320 and sampler.last_loss is not None
    seen = to_vectors([task for task, _ in experience[:200]])
    # Tasks of another skill: the members never saw a hook or its skill context.
    other = to_vectors(TaskPrior(np.random.default_rng(3), UNTYPED).sample_batch("pull-with",
                                                                                 200))
    on_data, off_data = sampler.disagreement(seen).mean(), sampler.disagreement(other).mean()
    print(f"mean disagreement: on the training tasks {on_data:.4f}, elsewhere {off_data:.4f}")
    assert off_data > 2 * on_data
    values = sampler.values(seen)
    assert values.shape == (3, 200)


def test_vds_state_round_trips_and_checks_the_ensemble():
    sampler = VDSSampler(SKILL, np.random.default_rng(0))
    sampler.update(_labelled(50))
    vectors = to_vectors([task for task, _ in _labelled(10, seed=4)])
    restored = VDSSampler(SKILL, np.random.default_rng(7))
    restored.load_state_dict(sampler.state_dict())
    assert restored.num_stored == 50
    assert np.allclose(restored.values(vectors), sampler.values(vectors))
    with pytest.raises(ValueError, match="3 value networks"):
        VDSSampler(SKILL, np.random.default_rng(0),
                   VDSConfig(ensemble_size=2)).load_state_dict(sampler.state_dict())
    with pytest.raises(ValueError, match="at least two"):
        VDSConfig(ensemble_size=1)


# -- PLR -------------------------------------------------------------------------------

def test_plr_replays_only_once_enough_tasks_are_buffered():
    sampler = PLRSampler(SKILL, np.random.default_rng(0), PLRConfig(min_replayable=10))
    for _ in range(9):
        tasks = sampler.propose(1)
        assert sampler.last_replayed == (False,)
        sampler.update([(tasks[0], _box_rule(tasks[0]))])
    assert sampler.buffered == 9
    sampler.update(_labelled(1))
    draws = 2000
    sampler.propose(draws)
    share = np.mean(sampler.last_replayed)
    sigma = np.sqrt(0.25 / draws)
    print(f"replayed share: {share:.4f} (expected 0.5 +- {sigma:.4f})")
    assert abs(share - 0.5) < 4 * sigma


def test_plr_replays_the_tasks_with_the_largest_learning_potential():
    sampler = PLRSampler(SKILL, np.random.default_rng(0), PLRConfig(replay_probability=1.0))
    experience = _labelled(60)
    sampler.update(experience)
    buffered, scores, _ = sampler.buffer()
    # Before V learned anything it predicts about one half everywhere: a success scores
    # about 0.5 (a positive value loss), a failure 0.
    successes = np.array([reward for _, reward in experience], dtype=bool)
    assert scores[successes].min() > 0.3 and scores[~successes].max() == 0.0
    replays = sampler.propose(200)
    assert all(sampler.last_replayed)
    replayed = to_vectors(replays)
    # A replay is a buffered task itself, and mostly a success: the rank term (weight
    # 0.9, temperature 0.1) is all on the top few, the staleness term (0.1) on any.
    keys = {vector.tobytes(): k for k, vector in enumerate(buffered)}
    indices = [keys[vector.tobytes()] for vector in replayed]
    share = np.mean(successes[indices])
    print(f"replays of successes: {share:.2f} (successes are {successes.mean():.2f} of the "
          f"buffer)")
    assert share > 0.8 > successes.mean()
    # Running a replayed task again updates its entry instead of adding one.
    sampler.update([(replays[0], 0.0)])
    assert sampler.buffered == 60
    assert sampler.buffer()[1][indices[0]] == 0.0
    assert sampler.buffer()[2][indices[0]] == sampler.episodes == 61


def test_plr_replay_distribution_mixes_rank_and_staleness():
    config = PLRConfig(temperature=1.0, staleness_coef=0.5, min_replayable=1)
    sampler = PLRSampler(SKILL, np.random.default_rng(0), config)
    tasks = [task for task, _ in _labelled(3)]
    for task in tasks:  # episodes 1, 2, 3
        sampler.update([(task, 1.0)])
    sampler._scores[:3] = [0.1, 0.3, 0.2]  # ranks 3, 1, 2
    rank = np.array([1 / 3, 1.0, 1 / 2])
    stale = np.array([2.0, 1.0, 0.0])
    expected = 0.5 * rank / rank.sum() + 0.5 * stale / stale.sum()
    assert np.allclose(sampler.replay_distribution(), expected)


def test_a_full_plr_buffer_keeps_the_higher_scores():
    config = PLRConfig(capacity=4, score="value_loss", gradient_steps=0)  # V stays put
    sampler = PLRSampler(SKILL, np.random.default_rng(0), config)
    experience = _labelled(6)
    sampler.update(experience[:4])
    assert sampler.buffered == 4
    sampler._scores[:4] = [0.4, 0.01, 0.3, 0.2]
    newcomer, other = experience[4][0], experience[5][0]
    value = float(sampler.encoder.predict(newcomer.to_vector()[None])[0])
    reward = float(value < 0.5)  # a value loss of at least one half
    sampler.update([(newcomer, reward)])
    vectors, scores, _ = sampler.buffer()
    assert sampler.buffered == 4
    assert np.array_equal(vectors[1], newcomer.to_vector())  # in place of the lowest
    assert scores[1] == pytest.approx(abs(reward - value), abs=1e-6)
    sampler._scores[:4] = 2.0  # above any value loss: the next task is not buffered
    sampler.update([(other, 1.0)])
    assert not any(np.array_equal(vector, other.to_vector()) for vector in sampler.buffer()[0])
    assert sampler.history.count == 6  # V still learns from every task


def test_plr_state_round_trips():
    sampler = PLRSampler(SKILL, np.random.default_rng(0), PLRConfig(min_replayable=4))
    sampler.update(_labelled(30))
    restored = PLRSampler(SKILL, np.random.default_rng(9), PLRConfig(min_replayable=4))
    restored.load_state_dict(sampler.state_dict())
    for mine, theirs in zip(sampler.buffer(), restored.buffer(), strict=True):
        assert np.array_equal(mine, theirs)
    assert restored.episodes == 30 and restored.history.count == 30
    # The training loop restores the generator's state, which the prior shares.
    restored.rng.bit_generator.state = sampler.rng.bit_generator.state
    assert np.array_equal(to_vectors(sampler.propose(8)), to_vectors(restored.propose(8)))
    with pytest.raises(ValueError, match="capacity"):
        PLRSampler(SKILL, np.random.default_rng(0),
                   PLRConfig(capacity=10)).load_state_dict(sampler.state_dict())
    with pytest.raises(ValueError, match="unknown PLR score"):
        PLRConfig(score="regret")
