"""Task samplers: the interface, ATR's feasibility and diversity terms, epsilon-greedy."""

from __future__ import annotations

import time

import numpy as np
import pytest

from atr_tamp.samplers import (
    SAMPLERS,
    ATRConfig,
    ATRSampler,
    TaskSampler,
    UniformConfig,
    UniformSampler,
    make_sampler,
)
from atr_tamp.samplers.atr import DISTANCE_FLOOR
from atr_tamp.scene_graph import SceneGraph
from atr_tamp.task import TaskParams, TaskPrior, to_vectors

SKILL = "place-onto"


pytestmark = pytest.mark.usefixtures("torch_single_thread")


def _box_rule(task: TaskParams) -> float:
    return float(task.objects[task.i] == "box")


def _task(count: int) -> TaskParams:
    scene = SceneGraph()
    scene.add_object("table", "table", (0.9, 1.2, 0.05))
    for k in range(count):
        scene.add_object(f"can_{k + 1}", "can", (0.05, 0.05, 0.1), "inworkspace")
        scene.add_relation("on", f"can_{k + 1}", "table")
    return TaskParams(scene, ((SKILL, "can_1", "table"),))


class EchoSampler(UniformSampler):
    """A user's sampler: the uniform one under another name, from a package of its own."""

    Config = UniformConfig


def _with_entry_points(monkeypatch, *extra):
    from importlib import metadata

    import atr_tamp.samplers as samplers

    original = metadata.entry_points
    installed = list(original(group=samplers.ENTRY_POINT_GROUP))
    fakes = [metadata.EntryPoint(name, value, samplers.ENTRY_POINT_GROUP)
             for name, value in extra]
    monkeypatch.setattr(samplers.metadata, "entry_points",
                        lambda group: installed + fakes if group == samplers.ENTRY_POINT_GROUP
                        else original(group=group))


def test_a_user_sampler_registers_through_the_entry_point_group(monkeypatch):
    from atr_tamp.samplers import SamplerError, available_samplers
    from atr_tamp.train import TrainConfig

    _with_entry_points(monkeypatch, ("echo", "test_samplers:EchoSampler"),
                       ("broken", "no_such_package.module:Sampler"),
                       ("not-one", "test_samplers:_task"))
    assert SAMPLERS["echo"] is EchoSampler and "echo" in SAMPLERS
    sampler = make_sampler("echo", SKILL, np.random.default_rng(0))
    assert len(sampler.propose(2)) == 2
    TrainConfig(skill=SKILL, sampler="echo").validate()
    found, failures = available_samplers()
    assert "broken" not in found and "failed to load: ModuleNotFoundError" in failures["broken"]
    assert "is not a TaskSampler subclass" in failures["not-one"]
    with pytest.raises(SamplerError, match="'broken' .* failed to load"):
        make_sampler("broken", SKILL, np.random.default_rng(0))


def test_factory_and_interface():
    assert set(SAMPLERS) == {"uniform", "atr", "vds", "plr", "feasibility-only",
                             "diversity-only"}
    for name in SAMPLERS:
        sampler = make_sampler(name, SKILL, np.random.default_rng(0))
        assert isinstance(sampler, TaskSampler)
        tasks = sampler.propose(3)
        assert len(tasks) == 3 and all(isinstance(t, TaskParams) for t in tasks)
        assert all(task.skill == SKILL for task in tasks)
        sampler.update([(task, 1.0) for task in tasks])
        assert sampler.propose(0) == []
    assert isinstance(make_sampler("uniform", SKILL, np.random.default_rng(0),
                                   UniformConfig()), UniformSampler)
    with pytest.raises(KeyError, match="known samplers: atr, diversity-only, feasibility-only, "
                                       "plr, uniform, vds"):
        make_sampler("poet", SKILL, np.random.default_rng(0))
    with pytest.raises(TypeError, match="ATRConfig"):
        make_sampler("atr", SKILL, np.random.default_rng(0), UniformConfig())
    with pytest.raises(KeyError, match="known skills"):
        ATRSampler("juggle", np.random.default_rng(0))


def test_atr_is_reproducible():
    def run() -> np.ndarray:
        sampler = ATRSampler(SKILL, np.random.default_rng(5), ATRConfig(batch_size=8))
        sampler.update([(task, _box_rule(task)) for task in sampler.propose(6)])
        return to_vectors(sampler.propose(6))

    assert np.array_equal(run(), run())


def test_atr_prefers_tasks_that_value_rates_feasible():
    config = ATRConfig(batch_size=32, learning_rate=3e-3, gradient_steps=20)
    sampler = ATRSampler(SKILL, np.random.default_rng(0), config)
    prior = TaskPrior(np.random.default_rng(1))
    for _ in range(10):  # 640 labelled tasks, 200 gradient steps
        sampler.update([(task, _box_rule(task)) for task in prior.sample_batch(SKILL, 64)])
    assert sampler.last_loss is not None and sampler.last_loss < 0.01
    prior_rate = np.mean([_box_rule(task) for task in prior.sample_batch(SKILL, 1000)])
    tasks = sampler.propose(150)
    scored = [t for t, flag in zip(tasks, sampler.last_from_prior, strict=True) if not flag]
    atr_rate = np.mean([_box_rule(task) for task in scored])
    print(f"share of tasks with a box as i: prior {prior_rate:.3f}, ATR {atr_rate:.3f} "
          f"({len(scored)} scored picks from batches of {config.batch_size})")
    assert atr_rate > prior_rate + 0.08
    # With the paper's score at its temperature (f = V + 0.1 d as the logits) the same V
    # barely moves the choice; at the default one (0.05) ATR proposes what V rates
    # feasible nearly every time.
    sampler.config.temperature, sampler.config.beta = 1.0, 0.1
    sampler.config.diversity_gate = "none"
    picks = sampler.propose(150)
    paper_rate = np.mean([_box_rule(task) for task, flag
                          in zip(picks, sampler.last_from_prior, strict=True) if not flag])
    print(f"at temperature 1.0: {paper_rate:.3f}")
    assert ATRConfig().temperature == 0.05
    assert atr_rate > 0.9 and paper_rate < prior_rate + 0.5 * (atr_rate - prior_rate)
    # The value term itself separates the two kinds of task.
    candidates = prior.sample_batch(SKILL, 200)
    values = sampler.scores(to_vectors(candidates)).value
    boxes = np.array([_box_rule(task) for task in candidates], dtype=bool)
    assert values[boxes].mean() > 0.9 > 0.1 > values[~boxes].mean()


def test_diversity_is_larger_far_from_the_stored_tasks():
    config = ATRConfig(gradient_steps=0)  # keep phi fixed
    sampler = ATRSampler(SKILL, np.random.default_rng(0), config)
    near, far = _task(1), _task(5)
    vectors = to_vectors([near, far])
    assert np.array_equal(sampler.scores(vectors).diversity, [0.0, 0.0])  # nothing stored
    sampler.update([(_task(1), 1.0)] * 2)  # fewer than K: the farthest stored task
    few = sampler.scores(vectors).diversity
    assert few[0] == pytest.approx(0.0, abs=1e-4) and few[1] > 1e-3
    sampler.update([(_task(1), 1.0)] * 20 + [(_task(2), 1.0)] * 3)
    scores = sampler.scores(vectors)
    assert scores.diversity[0] == pytest.approx(0.0, abs=1e-4)
    assert scores.diversity[1] > scores.diversity[0] + 1e-3
    # The default score, gated by V: f = V + beta V d.
    assert np.allclose(scores.score, scores.value * (1 + config.beta * scores.diversity),
                       atol=1e-6)


def test_log_distance_diversity_is_the_log_of_the_same_neighbour_distance():
    def scored(diversity: str):
        sampler = ATRSampler(SKILL, np.random.default_rng(0),
                             ATRConfig(gradient_steps=0, diversity=diversity))
        sampler.update([(_task(1), 1.0)] * 20 + [(_task(2), 1.0)] * 3)
        return sampler.scores(to_vectors([_task(1), _task(5), _task(3)]))

    plain, logged = scored("distance"), scored("log_distance")
    # A copy of a stored task sits at the floor; the others at the log of their distance.
    assert logged.diversity[0] == pytest.approx(np.log(DISTANCE_FLOOR), abs=1e-5)
    np.testing.assert_allclose(logged.diversity[1:], np.log(plain.diversity[1:]), rtol=1e-5)
    assert np.allclose(logged.score, logged.value * (1 + logged.diversity), atol=1e-6)
    with pytest.raises(ValueError, match="diversity must be one of distance, log_distance"):
        ATRConfig(diversity="entropy")


def test_a_value_gated_diversity_counts_only_as_far_as_v_expects_success():
    def scored(gate: str):
        sampler = ATRSampler(SKILL, np.random.default_rng(0),
                             ATRConfig(gradient_steps=0, diversity_gate=gate, beta=0.5))
        sampler.update([(_task(1), 1.0)] * 20 + [(_task(2), 1.0)] * 3)
        return sampler.scores(to_vectors([_task(1), _task(5), _task(3)]))

    plain, gated = scored("none"), scored("value")
    np.testing.assert_allclose(gated.diversity, plain.diversity)  # d itself is the same
    np.testing.assert_allclose(gated.score, gated.value * (1 + 0.5 * gated.diversity),
                               atol=1e-6)
    assert np.all(gated.score[1:] < plain.score[1:] - 1e-4)  # V < 1: novelty discounted
    with pytest.raises(ValueError, match="diversity_gate must be one of none, value"):
        ATRConfig(diversity_gate="success")


def test_epsilon_greedy_share():
    draws = 3000
    sampler = ATRSampler(SKILL, np.random.default_rng(0), ATRConfig(batch_size=2))
    sampler.propose(draws)
    share = np.mean(sampler.last_from_prior)
    sigma = np.sqrt(0.1 * 0.9 / draws)
    print(f"share straight from the prior: {share:.4f} (expected 0.1 +- {sigma:.4f})")
    assert abs(share - 0.1) < 4 * sigma
    for epsilon, expected in ((0.0, 0.0), (1.0, 1.0)):
        sampler = ATRSampler(SKILL, np.random.default_rng(0),
                             ATRConfig(batch_size=2, epsilon=epsilon))
        sampler.propose(50)
        assert np.mean(sampler.last_from_prior) == expected


def test_scoring_a_batch_is_fast_and_state_round_trips():
    sampler = ATRSampler(SKILL, np.random.default_rng(0))
    prior = TaskPrior(np.random.default_rng(1))
    sampler.update([(task, _box_rule(task)) for task in prior.sample_batch(SKILL, 300)])
    vectors = to_vectors(prior.sample_batch(SKILL, 64))
    sampler.scores(vectors)
    times = []
    for _ in range(20):
        start = time.perf_counter()
        sampler.scores(vectors)
        times.append(time.perf_counter() - start)
    start = time.perf_counter()
    sampler.propose(1)
    propose = time.perf_counter() - start
    print(f"scoring 64 candidates against 256 stored tasks: median "
          f"{1e3 * np.median(times):.2f} ms; propose(1) with prior sampling "
          f"{1e3 * propose:.1f} ms")

    restored = ATRSampler(SKILL, np.random.default_rng(9))
    restored.load_state_dict(sampler.state_dict())
    assert restored.num_stored == 300
    assert np.allclose(restored.scores(vectors).value, sampler.scores(vectors).value)
    with pytest.raises(ValueError, match="push-under"):
        ATRSampler("push-under", np.random.default_rng(0)).load_state_dict(sampler.state_dict())


def test_diversity_in_the_task_vector_space_is_the_scaled_neighbour_distance():
    config = ATRConfig(gradient_steps=0, diversity_space="task_vector", k_nearest=2)
    sampler = ATRSampler(SKILL, np.random.default_rng(0), config)
    assert sampler.spread is not None and np.all(sampler.spread > 0)
    stored = [_task(1), _task(2), _task(4)]
    sampler.update([(task, 1.0) for task in stored])
    queries = [_task(1), _task(5)]
    scores = sampler.scores(to_vectors(queries))
    scaled = to_vectors(stored) / sampler.spread
    for query, d in zip(to_vectors(queries) / sampler.spread, scores.diversity, strict=True):
        second_nearest = np.sort(np.linalg.norm(scaled - query, axis=1))[1]
        assert d == pytest.approx(second_nearest, rel=1e-4)
    # The spread travels with the state, so a sampler built from another seed scores alike.
    restored = ATRSampler(SKILL, np.random.default_rng(9), config)
    assert not np.allclose(restored.spread, sampler.spread)
    restored.load_state_dict(sampler.state_dict())
    np.testing.assert_allclose(restored.scores(to_vectors(queries)).diversity,
                               scores.diversity, rtol=1e-5)
    assert ATRSampler(SKILL, np.random.default_rng(0)).spread is None  # the default: phi's
    with pytest.raises(ValueError, match="diversity_space must be one of embedding"):
        ATRConfig(diversity_space="pixels")


def test_novel_confident_selection_takes_the_most_novel_candidate_v_is_confident_of():
    from atr_tamp.samplers import Scores

    config = ATRConfig(batch_size=4, selection="novel_confident", confidence=0.5)
    sampler = ATRSampler(SKILL, np.random.default_rng(0), config)
    values = np.array([0.9, 0.6, 0.2, 0.7, 0.1, 0.3, 0.2, 0.4])
    diversity = np.array([0.1, 2.0, 9.0, 2.0, 5.0, 1.0, 0.0, 3.0])
    scores = Scores(values * (1 + diversity), values, diversity)
    picks = sampler._pick_distributions(scores, 2)
    # First batch: of the confident (V >= 0.5) candidates 0, 1 and 3, the two most novel
    # tie; the 9.0 of an unlikely candidate does not count.
    np.testing.assert_allclose(picks[0], [0, 0.5, 0, 0.5])
    # Second batch: none is confident, so the softmax of f as under the default.
    softmax = ATRSampler(SKILL, np.random.default_rng(0), ATRConfig(batch_size=4))
    np.testing.assert_allclose(picks[1], softmax._pick_distributions(scores, 2)[1])
    with pytest.raises(ValueError, match="selection must be one of softmax, novel_confident"):
        ATRConfig(selection="greedy")
