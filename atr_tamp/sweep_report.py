"""Learning curves over seeds: the tables and the plot of a sweep's (or a benchmark's) runs.

A *group* is one (skill, sampler) and the run folders of its seeds. For each group and
metric (the deterministic success rate on feasible sampled tasks and on the skill's
single-step problems) the seeds' ``learning_curve.csv`` rows are averaged at the
iterations every seed has reached, so that a band always averages the same seeds.
The proposal audit's columns (``PROPOSAL_METRICS``: how many of a sampler's proposals
are feasible, V's ROC-AUC against feasibility, the diversity of the feasible ones) are
plotted below the success rates and summed up over each run's second half
(:func:`proposal_table`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from atr_tamp.files import atomic_write

#: The curve's columns that are reported (those some run of the report has), with their
#: labels and their tables' short names.
METRICS = (("sampled_success", "feasible sampled tasks", "Sampled"),
           ("problem_success", "single-step problems", "Problems"),
           ("wide_success", "wide-suite tasks", "Wide"))
#: The proposal audit's curve columns that are plotted, with their labels, their y axes'
#: units and ranges (None: the data's).
PROPOSAL_METRICS = (("proposal_feasible", "feasible share of the proposals", "share", (0, 1)),
                    ("value_auc", "V's ROC-AUC against feasibility", "ROC-AUC", (0, 1)),
                    ("proposal_knn", "k-NN distance of feasible proposals",
                     "mean distance (scaled task vectors)", None))
#: The audit's columns of the second-half table: short names, decimals and the range
#: their intervals are clipped to (structures and type sets count among
#: ``DIVERSITY_SAMPLE`` = 10 feasible proposals).
SECOND_HALF_COLUMNS = (("proposal_feasible", "Feasible", 2, (0.0, 1.0)),
                       ("value_auc", "V's AUC", 2, (0.0, 1.0)),
                       ("proposal_structures", "Structures", 1, (0.0, 10.0)),
                       ("proposal_type_sets", "Type sets", 1, (0.0, 10.0)),
                       ("proposal_knn", "k-NN", 2, (0.0, math.inf)))
#: The share of a run's steps whose evaluations make the *early* range of the range table.
EARLY_SHARE = 0.3

#: (skill, sampler) -> the run folders of its seeds.
Groups = Mapping[tuple[str, str], Sequence[Path]]


def read_curve(folder: Path) -> list[dict[str, float]]:
    """Return the rows of a run's learning curve, numbers parsed (empty cells as NaN)."""
    path = Path(folder) / "learning_curve.csv"
    if not path.is_file():
        return []
    with path.open() as stream:
        return [{key: float(value) if value != "" else float("nan")
                 for key, value in row.items()} for row in csv.DictReader(stream)]


def done_iterations(folder: Path) -> int:
    """Return the last evaluated iteration of a run folder (0 when it holds none)."""
    rows = read_curve(folder)
    return int(rows[-1]["iteration"]) if rows else 0


@dataclass(frozen=True)
class Band:
    """A metric's mean and standard deviation over seeds at the iterations all reached."""

    steps: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    seeds: int
    values: np.ndarray
    """Each seed's rates at ``steps`` (seeds, steps)."""


def band(folders: Sequence[Path], metric: str) -> Band:
    """Return ``metric``'s band over the runs in ``folders`` (those with a curve)."""
    curves = [curve for curve in (read_curve(folder) for folder in folders) if curve]
    if not curves:
        return Band(np.zeros(0), np.zeros(0), np.zeros(0), 0, np.zeros((0, 0)))
    common = sorted(set.intersection(*({row["iteration"] for row in curve} for curve in curves)))
    values = np.array([[next(row.get(metric, math.nan) for row in curve
                              if row["iteration"] == it)
                        for it in common] for curve in curves])
    return Band(np.array(common), values.mean(axis=0), values.std(axis=0), len(curves), values)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """Return the lines of a Markdown table."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(row) + " |" for row in rows)]


def reported_metrics(groups: Groups) -> list[tuple[str, str, str]]:
    """Return the ``METRICS`` that some run of ``groups`` evaluated."""
    def evaluated(metric: str) -> bool:
        return any(np.isfinite(band(folders, metric).mean).any() for folders in groups.values())

    return [entry for entry in METRICS if evaluated(entry[0])] or list(METRICS[:2])


def summary_header(metrics: Sequence[tuple[str, str, str]]) -> list[str]:
    """Return the summary table's header (one row per group) for the reported metrics."""
    rates = [cell for _, _, name in metrics
             for cell in (f"{name}: start", f"{name}: final (mean ± std)")]
    return ["Skill", "Sampler", *rates, "Seeds", "Steps", "Training successes (mean)",
            "Minutes per run (mean)"]


def summary_rows(groups: Groups, metrics: Sequence[tuple[str, str, str]] = METRICS[:2]
                 ) -> list[list[str]]:
    """Return one row per group (``summary_header``): start and final rates, budget."""
    rows = []
    for (skill, sampler), folders in groups.items():
        cells = [f"`{skill}`", sampler]
        bands = [band(folders, metric) for metric, _, _ in metrics]
        for shown in bands:
            start = f"{shown.mean[0]:.2f}" if shown.seeds else "–"
            final = f"{shown.mean[-1]:.2f} ± {shown.std[-1]:.2f}" if shown.seeds else "–"
            cells += [start, final]
        stored = [json.loads(path.read_text()) for path in
                  (Path(folder) / "summary.json" for folder in folders) if path.is_file()]
        successes = [int(summary["train_successes"]) for summary in stored]
        minutes = [curve[-1]["seconds"] / 60 for curve in map(read_curve, folders) if curve]
        cells += [str(bands[0].seeds), str(int(bands[0].steps[-1])) if bands[0].seeds else "0",
                  f"{np.mean(successes):.0f}" if successes else "–",
                  f"{np.mean(minutes):.1f}" if minutes else "–"]
        rows.append(cells)
    return rows


def range_table(groups: Groups, metrics: Sequence[tuple[str, str, str]] = METRICS[:2]
                ) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the range table: mean rates early and late in the runs.

    Each cell averages over seeds and over the evaluations in its range of steps (the
    first ``EARLY_SHARE`` of the steps, the untrained policy left out, then the rest; how
    many evaluations in brackets), which resolves more than a single evaluation does.
    """
    header, rows = ["Skill", "Sampler"], []
    for (skill, sampler), folders in groups.items():
        cells = [f"`{skill}`", sampler]
        for metric, _, name in metrics:
            shown = band(folders, metric)
            if not shown.seeds:
                cells += ["–", "–"]
                continue
            steps = shown.steps
            early = (steps > 0) & (steps <= EARLY_SHARE * steps[-1])
            late = steps > EARLY_SHARE * steps[-1]
            for chosen in (early, late):
                cells.append(f"{shown.mean[chosen].mean():.2f} ({int(chosen.sum())})"
                             if chosen.any() else "–")
            if len(header) < 2 + 2 * len(metrics):
                bound = int(steps[early][-1]) if early.any() else 0
                header += [f"{name}: steps 1-{bound}",
                           f"{name}: steps {bound + 1}-{int(steps[-1])}"]
        rows.append(cells)
    return header, rows


#: Student's t quantile (0.975) by degrees of freedom, for intervals over 2..11 seeds.
_T_975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228)


def mean_interval(values: Sequence[float]) -> tuple[float, float, float]:
    """Return the mean of per-seed ``values`` and its 95% interval (Student's t).

    One value has no interval (both ends NaN); beyond eleven, the normal quantile.
    """
    values = np.asarray(values, dtype=float)
    mean = float(values.mean())
    if len(values) < 2:
        return mean, math.nan, math.nan
    quantile = _T_975[len(values) - 2] if len(values) - 2 < len(_T_975) else 1.96
    half = quantile * float(values.std(ddof=1)) / math.sqrt(len(values))
    return mean, mean - half, mean + half


def area_under_curve(steps: np.ndarray, rates: np.ndarray) -> float:
    """Return the area under a rate curve over its steps, as a share of the whole (0..1)."""
    if len(steps) < 2:
        return float(rates[0]) if len(rates) else math.nan
    area = float(np.sum((rates[1:] + rates[:-1]) / 2 * np.diff(steps)))
    return area / float(steps[-1] - steps[0])


def interval_table(groups: Groups, metrics: Sequence[tuple[str, str, str]] = METRICS[:2]
                   ) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the final and area-under-curve rates, 95% intervals.

    Per seed: the rate at the last evaluation all of a group's runs reached, and the area
    under its curve up to there (the mean rate over the steps); each cell is the mean over
    seeds with its 95% interval over seeds (Student's t; none for one seed).
    """
    header = ["Skill", "Sampler", "Seeds"]
    for _, _, name in metrics:
        header += [f"{name}: final [95%]", f"{name}: AUC [95%]"]
    rows = []
    for (skill, sampler), folders in groups.items():
        cells = [f"`{skill}`", sampler]
        seeds = 0
        for metric, _, _ in metrics:
            shown = band(folders, metric)
            seeds = max(seeds, shown.seeds)
            if not shown.seeds:
                cells += ["–", "–"]
                continue
            finals = mean_interval(shown.values[:, -1])
            areas = mean_interval([area_under_curve(shown.steps, rates)
                                   for rates in shown.values])
            cells += [_with_interval(*finals), _with_interval(*areas)]
        rows.append([*cells[:2], str(seeds), *cells[2:]])
    return header, rows


#: The sampler the paper's goal measures the others against.
REFERENCE_SAMPLER = "uniform"


def compare_intervals(first: tuple[float, float, float], second: tuple[float, float, float]
                      ) -> str:
    """Return ``above``, ``below`` or ``level``: disjoint 95% intervals, or overlapping ones.

    Each argument is ``mean_interval``'s (mean, low, high); without an interval (one
    seed) the answer is ``–``.
    """
    if any(math.isnan(value) for value in (*first[1:], *second[1:])):
        return "–"
    if first[1] > second[2]:
        return "above"
    if first[2] < second[1]:
        return "below"
    return "level"


def goal_table(groups: Groups, metrics: Sequence[tuple[str, str, str]] = METRICS[:2]
               ) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the paper's goal, per skill and sampler but Uniform.

    Per metric: the first evaluation at which the sampler's mean over seeds reaches
    Uniform's final mean (``not by N``: it does not within its N steps), and its final
    rate against Uniform's (``compare_intervals`` of the two over seeds). Empty without
    Uniform runs.
    """
    header = ["Skill", "Sampler"]
    for _, _, name in metrics:
        header += [f"{name}: steps to Uniform's final", f"{name}: final vs Uniform"]
    rows = []
    for (skill, sampler), folders in groups.items():
        reference = groups.get((skill, REFERENCE_SAMPLER))
        if sampler == REFERENCE_SAMPLER or not reference:
            continue
        cells = [f"`{skill}`", sampler]
        for metric, _, _ in metrics:
            shown, baseline = band(folders, metric), band(reference, metric)
            if not (shown.seeds and baseline.seeds) or math.isnan(baseline.mean[-1]):
                cells += ["–", "–"]
                continue
            reached = np.flatnonzero(shown.mean >= baseline.mean[-1] - 1e-9)
            cells.append(str(int(shown.steps[reached[0]])) if len(reached)
                         else f"not by {int(shown.steps[-1])}")
            cells.append(compare_intervals(mean_interval(shown.values[:, -1]),
                                           mean_interval(baseline.values[:, -1])))
        rows.append(cells)
    return header, rows


def _with_interval(mean: float, low: float, high: float, digits: int = 2,
                   bounds: tuple[float, float] = (0.0, 1.0)) -> str:
    """Return ``mean [low, high]`` with the interval clipped to ``bounds`` (no interval: NaN)."""
    if math.isnan(low):
        return f"{mean:.{digits}f}"
    least, most = max(low, bounds[0]), min(high, bounds[1])
    return f"{mean:.{digits}f} [{least:.{digits}f}, {most:.{digits}f}]"


def _nanmean(values: Sequence[float]) -> float:
    kept = [value for value in values if not math.isnan(value)]
    return float(np.mean(kept)) if kept else math.nan


def second_half(folder: Path, iterations: int | None = None) -> dict[str, float]:
    """Return a run's proposal figures over steps ``iterations / 2 + 1`` to ``iterations``.

    ``iterations`` defaults to the run's last evaluated step. Each audit column
    (``AUDIT_COLUMNS``) is the mean of the second half's windows (blank windows left
    out), but ``value_auc``, which is V's at the last evaluation; ``successes`` is the
    training successes stored over the second half. NaN where the run has none.
    """
    from atr_tamp.proposal_audit import AUDIT_COLUMNS

    rows = read_curve(folder)
    last = iterations if iterations is not None else (rows[-1]["iteration"] if rows else 0)
    late = [row for row in rows if last / 2 < row["iteration"] <= last]
    before = [row for row in rows if row["iteration"] <= last / 2]
    figures = {column: _nanmean([row.get(column, math.nan) for row in late])
               for column in AUDIT_COLUMNS}
    figures["value_auc"] = late[-1].get("value_auc", math.nan) if late else math.nan
    figures["successes"] = (late[-1]["successes_stored"] - before[-1]["successes_stored"]
                            if late and before else math.nan)
    return figures


def proposal_table(groups: Groups) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the second half's proposal figures, 95% intervals.

    Per seed, :func:`second_half` up to the last evaluation all of a group's runs
    reached; each cell is the mean over the seeds that have the figure, with its 95%
    interval over them (Student's t; none for one seed), "–" where none has it (V's AUC
    for a sampler without V, diversity where too few proposals were feasible).
    """
    header = ["Skill", "Sampler", "Seeds", "Steps",
              *(f"{name} [95%]" for _, name, _, _ in SECOND_HALF_COLUMNS)]
    rows = []
    for (skill, sampler), folders in groups.items():
        reached = {folder: done_iterations(folder) for folder in folders}
        started = [folder for folder, steps in reached.items() if steps]
        if not started:
            continue
        steps = min(reached[folder] for folder in started)
        runs = [second_half(folder, steps) for folder in started]
        cells = [f"`{skill}`", sampler, str(len(runs)), f"{steps // 2 + 1}-{steps}"]
        for column, _, digits, bounds in SECOND_HALF_COLUMNS:
            values = [run[column] for run in runs if not math.isnan(run[column])]
            cells.append(_with_interval(*mean_interval(values), digits, bounds) if values
                         else "–")
        rows.append(cells)
    return header, rows


def reported_proposal_metrics(groups: Groups) -> list[tuple[str, str, str, tuple | None]]:
    """Return the ``PROPOSAL_METRICS`` that some run of ``groups`` measured."""
    return [entry for entry in PROPOSAL_METRICS
            if any(np.isfinite(band(folders, entry[0]).values).any()
                   for folders in groups.values())]


def _plot_band(axis: Any, shown: Band, sampler: str, colour: str,
               limits: tuple[float, float] | None) -> None:
    """Draw one group's mean line and its band of one standard deviation on ``axis``."""
    name = sampler.upper() if sampler == "atr" else sampler
    plural = "" if shown.seeds == 1 else "s"
    low, high = (-np.inf, np.inf) if limits is None else limits
    axis.plot(shown.steps, shown.mean, marker="o", markersize=3, color=colour,
              label=f"{name} ({shown.seeds} seed{plural})")
    axis.fill_between(shown.steps, np.clip(shown.mean - shown.std, low, high),
                      np.clip(shown.mean + shown.std, low, high), color=colour, alpha=0.2)


def plot_groups(groups: Groups, path: Path) -> Path:
    """Plot every group's bands against environment steps (a column per skill), atomically.

    The success rates' rows come first, then the proposal audit's (those measured).
    """
    from matplotlib.figure import Figure

    skills = list(dict.fromkeys(skill for skill, _ in groups))
    rates = [(metric, label, "success rate", (0, 1)) for metric, label, _ in
             reported_metrics(groups)]
    metrics = [*rates, *reported_proposal_metrics(groups)]
    figure = Figure(figsize=(4.2 * max(1, len(skills)), 3.2 * len(metrics)))
    axes = figure.subplots(len(metrics), max(1, len(skills)), squeeze=False, sharey="row")
    # One colour per sampler in every panel.
    samplers = list(dict.fromkeys(sampler for _, sampler in groups))
    colours = {sampler: f"C{index % 10}" for index, sampler in enumerate(samplers)}
    for column, skill in enumerate(skills):
        for row, (metric, label, unit, limits) in enumerate(metrics):
            axis = axes[row][column]
            for (group_skill, sampler), folders in groups.items():
                shown = band(folders, metric) if group_skill == skill else None
                if shown is None or not np.isfinite(shown.mean).any():
                    continue
                _plot_band(axis, shown, sampler, colours[sampler], limits)
            axis.set_title(f"{skill}: {label}", fontsize=10)
            if limits is not None:
                axis.set_ylim(*limits)
            axis.grid(alpha=0.3)
            if row == len(metrics) - 1:
                axis.set_xlabel("environment steps")
            if column == 0:
                axis.set_ylabel(unit)
            if axis.get_lines():
                axis.legend(fontsize=8, loc="lower right")
            else:
                axis.text(0.5, 0.5, "not measured", ha="center", va="center",
                          transform=axis.transAxes, color="grey")
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=120, format="png")
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda stream: stream.write(buffer.getvalue()))


def curve_tables(groups: Groups) -> list[str]:
    """Return the Markdown lines of the summary table and the range table."""
    metrics = reported_metrics(groups)
    return [*markdown_table(summary_header(metrics), summary_rows(groups, metrics)), "",
            "Mean over seeds and over the evaluations in a range of steps (how many in "
            "brackets):", "", *markdown_table(*range_table(groups, metrics)), "",
            "Final rate and area under the curve (the mean rate over the steps), mean over "
            "seeds with its 95% interval over seeds (Student's t):", "",
            *markdown_table(*interval_table(groups, metrics)),
            *_goal_lines(groups, metrics), *_proposal_lines(groups)]


def _goal_lines(groups: Groups, metrics: Sequence[tuple[str, str, str]]) -> list[str]:
    header, rows = goal_table(groups, metrics)
    if not rows:
        return []
    return ["", "The paper's goal, against Uniform: the first evaluation at which a sampler's "
            "mean over seeds reaches Uniform's final mean, and its final rate against "
            "Uniform's (*above* or *below* where the 95% intervals over seeds are disjoint, "
            "*level* where they overlap, – with one seed):", "",
            *markdown_table(header, rows)]


def _proposal_lines(groups: Groups) -> list[str]:
    header, rows = proposal_table(groups)
    if not any(cell != "–" for row in rows for cell in row[4:]):
        return []
    return ["", "What the samplers proposed over the second half of the steps (the proposal "
            "audit's windows: *Feasible*, the share of the proposals the scripted oracle "
            "solves; *V's AUC*, at the last evaluation; *Structures*, *Type sets* (of 10) and "
            "*k-NN* over each window's feasible proposals), mean over seeds with its 95% "
            "interval over seeds (Student's t):", "", *markdown_table(header, rows)]


__all__ = ["EARLY_SHARE", "METRICS", "PROPOSAL_METRICS", "REFERENCE_SAMPLER",
           "SECOND_HALF_COLUMNS", "Band", "area_under_curve", "band", "compare_intervals",
           "curve_tables", "done_iterations", "goal_table", "interval_table",
           "markdown_table", "mean_interval", "plot_groups", "proposal_table", "range_table",
           "read_curve", "reported_metrics", "reported_proposal_metrics", "second_half",
           "summary_header", "summary_rows"]
