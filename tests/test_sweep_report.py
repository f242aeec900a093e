"""The sweep's report: bands over seeds, final and area-under-curve rates with intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from atr_tamp.sweep_report import (
    area_under_curve,
    curve_tables,
    interval_table,
    mean_interval,
    reported_metrics,
)
from atr_tamp.train import write_curve_csv


def _runs(tmp_path, name, curves, wide=False):
    """Write one run folder per curve of (problem, sampled) rates at steps 0, 500, 1000."""
    folders = []
    for seed, rates in enumerate(curves):
        folder = tmp_path / name / f"seed{seed}"
        folder.mkdir(parents=True)
        rows = [{"iteration": step, "problem_success": rate, "sampled_success": rate / 2,
                 "wide_success": rate / 4 if wide else None}
                for step, rate in zip((0, 500, 1000), rates, strict=True)]
        write_curve_csv(folder / "learning_curve.csv", rows)
        folders.append(folder)
    return folders


def test_area_under_curve_is_the_mean_rate_over_the_steps():
    steps = np.array([0.0, 500.0, 1000.0])
    assert area_under_curve(steps, np.array([0.0, 1.0, 1.0])) == pytest.approx(0.75)
    assert area_under_curve(np.array([0.0, 100.0, 1000.0]),
                            np.array([0.0, 1.0, 1.0])) == pytest.approx(0.95)


def test_mean_interval_is_students_t_over_seeds():
    mean, low, high = mean_interval([0.4, 0.6, 0.8])
    half = 4.303 * 0.2 / math.sqrt(3)
    assert (mean, low, high) == pytest.approx((0.6, 0.6 - half, 0.6 + half))
    assert math.isnan(mean_interval([0.5])[1])


def test_the_interval_table_gives_each_groups_final_and_auc(tmp_path):
    groups = {("place-onto", "atr"): _runs(tmp_path, "atr", [(0.2, 0.6, 0.8), (0.2, 0.4, 0.6),
                                                               (0.2, 0.5, 1.0)]),
              ("place-onto", "uniform"): _runs(tmp_path, "uniform", [(0.2, 0.3, 0.4)])}
    metrics = reported_metrics(groups)
    assert [name for _, _, name in metrics] == ["Sampled", "Problems"]  # no wide column
    header, rows = interval_table(groups, metrics)
    assert header[3:5] == ["Sampled: final [95%]", "Sampled: AUC [95%]"]
    atr, uniform = rows
    finals = mean_interval([0.8, 0.6, 1.0])
    assert atr[2] == "3"
    assert atr[5] == f"{finals[0]:.2f} [{finals[1]:.2f}, {min(finals[2], 1.0):.2f}]"
    areas = [area_under_curve(np.array([0, 500, 1000]), np.array(r))
             for r in ((0.2, 0.6, 0.8), (0.2, 0.4, 0.6), (0.2, 0.5, 1.0))]
    assert atr[6].startswith(f"{np.mean(areas):.2f} [")
    assert uniform[5] == "0.40" and uniform[2] == "1"  # one seed: no interval


def test_runs_with_a_wide_evaluation_add_its_columns(tmp_path):
    groups = {("pull-with", "atr"): _runs(tmp_path, "atr", [(0.4, 0.8, 0.8)], wide=True)}
    assert [name for _, _, name in reported_metrics(groups)] == ["Sampled", "Problems", "Wide"]
    text = "\n".join(curve_tables(groups))
    assert "Wide: final [95%]" in text and "| `pull-with` | atr | 1 | 0.40 |" in text
