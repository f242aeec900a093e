"""The sweep's report: bands over seeds, final and area-under-curve rates with intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from atr_tamp.sweep_report import (
    area_under_curve,
    compare_intervals,
    curve_tables,
    goal_table,
    interval_table,
    mean_interval,
    plot_groups,
    proposal_table,
    reported_metrics,
    reported_proposal_metrics,
    second_half,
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


def test_the_goal_table_gives_when_a_sampler_reaches_uniforms_final_and_how_it_ends(tmp_path):
    groups = {("place-onto", "atr"): _runs(tmp_path, "atr", [(0.2, 0.8, 0.9), (0.2, 0.6, 0.9),
                                                               (0.2, 0.7, 0.8)]),
              ("place-onto", "uniform"): _runs(tmp_path, "uniform", [(0.2, 0.4, 0.6),
                                                                       (0.2, 0.3, 0.5),
                                                                       (0.2, 0.5, 0.7)]),
              ("place-onto", "vds"): _runs(tmp_path, "vds", [(0.2, 0.3, 0.5), (0.2, 0.3, 0.4)]),
              ("pull-with", "atr"): _runs(tmp_path, "atr-pw", [(0.2, 0.3, 0.4)])}
    header, rows = goal_table(groups, reported_metrics(groups))
    assert header[2:4] == ["Sampled: steps to Uniform's final", "Sampled: final vs Uniform"]
    # Uniform's final problem rate is 0.6: ATR's mean reaches it at step 500 (0.7) and
    # ends at 0.87 [0.72, 1.01] against 0.60 [0.35, 0.85], overlapping: level. VDS never
    # gets there; pull-with has no Uniform run to measure against.
    atr, vds = rows
    assert atr[:2] == ["`place-onto`", "atr"] and atr[4] == "500"
    assert atr[5] == compare_intervals(mean_interval([0.9, 0.9, 0.8]),
                                       mean_interval([0.6, 0.5, 0.7])) == "level"
    assert vds[4] == "not by 1000"
    assert len(rows) == 2


def test_compare_intervals_calls_disjoint_intervals_above_or_below():
    assert compare_intervals((0.9, 0.85, 0.95), (0.5, 0.4, 0.6)) == "above"
    assert compare_intervals((0.5, 0.4, 0.6), (0.9, 0.85, 0.95)) == "below"
    assert compare_intervals((0.7, 0.5, 0.9), (0.6, 0.4, 0.8)) == "level"
    assert compare_intervals((0.7, math.nan, math.nan), (0.6, 0.4, 0.8)) == "–"


def test_runs_with_a_wide_evaluation_add_its_columns(tmp_path):
    groups = {("pull-with", "atr"): _runs(tmp_path, "atr", [(0.4, 0.8, 0.8)], wide=True)}
    assert [name for _, _, name in reported_metrics(groups)] == ["Sampled", "Problems", "Wide"]
    text = "\n".join(curve_tables(groups))
    assert "Wide: final [95%]" in text and "| `pull-with` | atr | 1 | 0.40 |" in text


def _audited_runs(tmp_path, name, feasible, knn, auc=None):
    """Write one run folder per seed with audit columns at steps 0, 500, 1000.

    ``feasible`` and ``knn`` are each seed's values at steps 500 and 1000 (None: blank).
    """
    folders = []
    for seed, (shares, distances) in enumerate(zip(feasible, knn, strict=True)):
        folder = tmp_path / name / f"seed{seed}"
        folder.mkdir(parents=True)
        rows = [{"iteration": 0, "problem_success": 0.5, "sampled_success": 0.5,
                 "successes_stored": 0}]
        for step, share, distance in zip((500, 1000), shares, distances, strict=True):
            rows.append({"iteration": step, "problem_success": 0.5, "sampled_success": 0.5,
                         "successes_stored": step // 10 * (seed + 1),
                         "proposal_feasible": share, "proposal_knn": distance,
                         "proposal_structures": 8 if distance is not None else None,
                         "proposal_type_sets": 7 if distance is not None else None,
                         "value_auc": auc})
        write_curve_csv(folder / "learning_curve.csv", rows)
        folders.append(folder)
    return folders


def test_second_half_averages_the_late_windows_and_counts_their_successes(tmp_path):
    folder, = _audited_runs(tmp_path, "atr", [(0.2, 0.6)], [(5.0, None)], auc=0.8)
    figures = second_half(folder)
    assert figures["proposal_feasible"] == pytest.approx(0.6)  # step 1000 only
    assert math.isnan(figures["proposal_knn"])  # its one late window is blank
    assert figures["value_auc"] == pytest.approx(0.8)
    assert figures["successes"] == 50  # stored 100 at step 1000, 50 at step 500
    early = second_half(folder, 500)  # steps 251-500
    assert early["proposal_feasible"] == pytest.approx(0.2)
    assert early["proposal_knn"] == pytest.approx(5.0)


def test_the_proposal_table_gives_intervals_over_seeds_and_dashes_for_what_is_missing(tmp_path):
    groups = {("place-onto", "atr"): _audited_runs(
                  tmp_path, "atr", [(0.5, 0.8), (0.5, 0.6), (0.5, 0.7)],
                  [(6.0, 5.0), (6.0, 6.0), (6.0, 7.0)], auc=0.75),
              ("place-onto", "uniform"): _audited_runs(tmp_path, "uniform", [(0.1, 0.2)],
                                                       [(None, None)])}
    header, (atr, uniform) = proposal_table(groups)
    assert header[4:] == ["Feasible [95%]", "V's AUC [95%]", "Structures [95%]",
                          "Type sets [95%]", "k-NN [95%]"]
    feasible = mean_interval([0.8, 0.6, 0.7])
    assert atr[2:4] == ["3", "501-1000"]
    assert atr[4] == f"{feasible[0]:.2f} [{feasible[1]:.2f}, {feasible[2]:.2f}]"
    assert atr[5] == "0.75 [0.75, 0.75]" and atr[6] == "8.0 [8.0, 8.0]"
    assert atr[8].startswith("6.00 [")
    assert uniform[4] == "0.20"  # one seed: no interval
    assert uniform[5:] == ["–", "–", "–", "–"]  # no V, no feasible windows to measure
    assert "What the samplers proposed" in "\n".join(curve_tables(groups))


def test_the_plot_adds_the_audits_rows_only_where_a_run_measured_them(tmp_path):
    from PIL import Image

    plain = {("place-onto", "atr"): _runs(tmp_path, "plain", [(0.2, 0.6, 0.8)])}
    audited = {("place-onto", "atr"): _audited_runs(tmp_path, "audited", [(0.5, 0.8)],
                                                    [(6.0, 5.0)], auc=0.7)}
    assert reported_proposal_metrics(plain) == []
    assert [entry[0] for entry in reported_proposal_metrics(audited)] == [
        "proposal_feasible", "value_auc", "proposal_knn"]
    short = Image.open(plot_groups(plain, tmp_path / "plain.png")).size[1]
    tall = Image.open(plot_groups(audited, tmp_path / "audited.png")).size[1]
    assert tall == pytest.approx(short * 5 / 2, rel=0.05)  # 2 rate rows, then 3 more
