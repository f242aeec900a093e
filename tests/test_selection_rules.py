"""benchmarks/selection_rules.py: what each rule's pick distribution is."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import benchmark_script

from atr_tamp.samplers import Scores


@pytest.fixture(scope="module")
def rules():
    with benchmark_script("selection_rules") as module:
        yield module.RULES


def _scores(values, diversity):
    values, diversity = np.array(values), np.array(diversity)
    return Scores(values * (1 + diversity), values, diversity)


def test_rules_pick_by_v_its_proportion_or_novelty_among_the_confident(rules):
    scores = _scores([0.9, 0.6, 0.1, 0.02], [0.1, 2.0, 5.0, 0.0])
    np.testing.assert_allclose(rules["in proportion to V"](scores, 0.05),
                               scores.value / scores.value.sum())
    np.testing.assert_allclose(rules["uniform where V >= 0.5"](scores, 0.05), [0.5, 0.5, 0, 0])
    np.testing.assert_allclose(rules["most novel where V >= 0.5"](scores, 0.05), [0, 1, 0, 0])
    alone = rules["V alone"](scores, 0.05)
    assert alone.argmax() == 0 and alone.sum() == pytest.approx(1.0)
    assert rules["the run's score"](scores, 0.05).argmax() == 1  # 0.6 * 3 beats 0.9 * 1.1


def test_without_a_confident_candidate_the_confident_rules_fall_back_to_v(rules):
    scores = _scores([0.3, 0.1], [1.0, 4.0])
    for name in ("uniform where V >= 0.5", "most novel where V >= 0.5"):
        np.testing.assert_allclose(rules[name](scores, 0.05), rules["V alone"](scores, 0.05))
