"""The diversity figures, and benchmarks/proposal_diversity.py's blocks and runs."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import benchmark_script

from atr_tamp.proposal_audit import diversity_figures, structure_key, type_set
from atr_tamp.scene_graph import TaskVectorLayout
from atr_tamp.task import TaskPrior
from atr_tamp.train import TrainConfig, train

pytestmark = pytest.mark.usefixtures("torch_single_thread")

LAYOUT = TaskVectorLayout(max_skill_contexts=1)


@pytest.fixture(scope="module")
def script():
    with benchmark_script("proposal_diversity") as module:
        yield module


def _draws(n: int, seed: int = 4) -> list:
    return TaskPrior(np.random.default_rng(seed)).sample_batch("place-onto", n)


def test_diversity_counts_structures_type_sets_and_the_nearest_other_task():
    a, b = _draws(2)
    spread = np.ones(LAYOUT.length)
    figures = diversity_figures([a, a, b], LAYOUT, spread)
    apart = float(np.linalg.norm((a.to_vector(LAYOUT) - b.to_vector(LAYOUT)) / (1 + 1e-6)))
    assert figures.knn == pytest.approx(apart / 3)  # a's copy is at 0, b is `apart` away
    assert figures.structures == len({structure_key(a), structure_key(b)})
    assert figures.type_sets == len({type_set(a), type_set(b)})
    wider = diversity_figures([a, a, b], LAYOUT, spread / 2)
    assert wider.knn == pytest.approx(2 * figures.knn, rel=1e-5)
    with pytest.raises(ValueError, match="at least two"):
        diversity_figures([a], LAYOUT, spread)


def test_blocks_are_disjoint_and_give_an_interval_around_their_mean(script):
    tasks = _draws(53)
    spread = np.stack([task.to_vector(LAYOUT) for task in tasks]).std(axis=0)
    result = script.measure("draws", 53, tasks, LAYOUT, spread, 10,
                            np.random.default_rng(0))
    assert (result.feasible, result.blocks) == (53, 5)
    for estimate in (result.structures, result.type_sets, result.knn):
        assert estimate.low <= estimate.mean <= estimate.high
    assert 1 <= result.type_sets.mean <= result.structures.mean <= 10
    few = script.measure("few", 30, tasks[:30], LAYOUT, spread, 10, np.random.default_rng(0))
    assert few.blocks == 3 and few.figures() == (None, None, None)
    assert script.verdict(few, result) == "too few feasible proposals (30)"


def test_a_figure_is_above_or_below_only_where_the_intervals_are_disjoint(script):
    def interval(low, high):
        return script.Estimate((low + high) / 2, low, high)

    reference = interval(5.0, 6.0)
    assert script.compare(interval(6.1, 6.5), reference) == "above"
    assert script.compare(interval(4.0, 4.9), reference) == "below"
    assert script.compare(interval(5.9, 7.0), reference) == "level"
    run = script.Diversity("r", 9, 9, 5, interval(9.0, 9.5), interval(5.5, 6.5),
                           interval(4.0, 4.5))
    same = script.Diversity("u", 9, 9, 5, reference, reference, reference)
    assert script.verdict(run, same) == "above / level / below"


def _tiny(sampler: str) -> TrainConfig:
    return TrainConfig(skill="place-onto", sampler=sampler, iterations=6, eval_every=6,
                       eval_episodes=1, eval_sampled_episodes=1, learning_starts=1,
                       audit_proposals=0, typed_targets=True, seed=3)


def test_a_run_gives_its_second_half_s_proposals_and_uniform_is_refused(script, tmp_path,
                                                                       capsys):
    train(_tiny("atr"), tmp_path / "atr", progress=lambda line: None)
    run = script.load_run(tmp_path / "atr")
    assert run.iteration == 6 and len(run.tasks) == 3
    assert run.label == "atr, seed 3"
    assert all(task.skill == "place-onto" for task in run.tasks)
    train(_tiny("uniform"), tmp_path / "uniform", progress=lambda line: None)
    with pytest.raises(ValueError, match="keeps no record of its proposals"):
        script.load_run(tmp_path / "uniform")
    assert script.main([str(tmp_path / "uniform"), "--out", str(tmp_path / "b.md")]) == 2
    assert "uniform" in capsys.readouterr().err
    assert not (tmp_path / "b.md").exists()
