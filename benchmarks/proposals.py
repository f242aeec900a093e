"""What each task sampler proposes: feasibility, diversity and training successes.

    python benchmarks/proposals.py [--skills place-onto pull-with] [--samplers atr uniform]
        [--seeds 0] [--iterations 2000] [--config benchmarks/proposals.yaml]
        [--set KEY=VALUE ...] [--variant [SKILL:]KEY=VALUE ...] [--variant-skills K...]
        [--jobs J] [--runs runs/proposals] [--report-only]
        [--out docs/benchmarks.md] [--section NAME] [--title TEXT]

The grid of (skill, sampler, seed) is one resumed ``atr-sweep`` into ``--runs`` (like
``benchmarks/skill_learning.py``), each run configured by ``--config``: its top-level
fields for every run, its ``skills:`` mapping for each skill's own, then ``--set``. Each
``--variant [SKILL:]KEY=VALUE`` adds ATR runs with that setting changed (on SKILL, else
on the ``--variant-skills``, into ``RUNS/variants/KEY=VALUE/``), reported beside the
default; ``KEY=VALUE;KEY=VALUE`` changes several at once. From
each run's ``learning_curve.csv`` (the proposal audit, :mod:`atr_tamp.proposal_audit`:
simulator truth that measures, never fed to training) it reports over the second half of
the run (iterations ``N/2 + 1`` to ``N``):

* *feasible*: the mean of the windows' ``proposal_feasible``, and its ratio to Uniform's;
* *structures*, *type sets*, *k-NN*: the windows' mean diversity figures (over equal-size
  samples of each window's feasible proposals);
* *successes*: the training episodes that succeeded in that half (``successes_stored``'s
  rise), and its ratio to Uniform's;
* *AUC*: V's ROC-AUC against feasibility at the end (samplers with V).

and checks the targets of the issue on ATR (Uniform as the baseline, means over seeds):
feasible at least 5x Uniform's (and at least 0.5 on place-onto), diversity at least
Uniform's, and at least 4x Uniform's training successes. The section goes between the
markers ``<!-- NAME:start -->`` and ``<!-- NAME:end -->`` of ``--out``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
from _grid import skill_config as grid_config
from _markdown import section_markers, write_section

from atr_tamp.samplers.atr import ATRConfig
from atr_tamp.sweep import Trial, plan_sweep, run_sweep
from atr_tamp.sweep_report import done_iterations, markdown_table, second_half
from atr_tamp.train import TrainConfig

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SECTION = "proposals-benchmark"
#: The diversity columns of the audit, with their labels.
DIVERSITY = (("proposal_structures", "structures"), ("proposal_type_sets", "type sets"),
             ("proposal_knn", "k-NN"))


def skill_config(args: argparse.Namespace, skill: str) -> TrainConfig:
    """Return the config of ``skill``'s runs: the file's shared fields, its own, ``--set``."""
    return grid_config(args.config, skill, args.iterations, args.set)


def grids(args: argparse.Namespace) -> list[tuple[str, Path, list[Trial]]]:
    """Return the runs as (label, sweep folder, trials): the samplers, then each variant."""
    found = [("", args.runs, [Trial(skill, sampler, seed) for skill in args.skills
                               for sampler in args.samplers for seed in args.seeds])]
    for given in args.variant:
        skill, colon, variant = given.partition(":")
        if not colon or "=" in skill:
            skills, variant = args.variant_skills, given
        else:
            skills = [skill]
        found.append((variant, args.runs / "variants" / variant,
                      [Trial(skill, "atr", seed) for skill in skills for seed in args.seeds]))
    return found


def sweep(args: argparse.Namespace) -> None:
    """Run (or continue) each grid as a resumed sweep."""
    for variant, root, trials in grids(args):
        states = []
        for skill in dict.fromkeys(trial.skill for trial in trials):
            config = skill_config(args, skill).with_settings(
                variant.split(";") if variant else [])
            states += plan_sweep(config, [skill],
                                 list(dict.fromkeys(t.sampler for t in trials)),
                                 args.seeds, root, resume=True)
        run_sweep(states, root, cpus=args.jobs,
                  say=lambda line: print(line, file=sys.stderr, flush=True))


def run_figures(trial: Trial, runs: Path, iterations: int) -> dict[str, float]:
    """Return a run's figures over iterations ``iterations/2 + 1`` to ``iterations``."""
    figures = second_half(trial.folder(runs), iterations)
    return {"feasible": figures["proposal_feasible"], "successes": figures["successes"],
            "auc": figures["value_auc"],
            **{label: figures[column] for column, label in DIVERSITY}}


def _mean(values) -> float:
    kept = [value for value in values if not math.isnan(value)]
    return float(np.mean(kept)) if kept else math.nan


def _shown(value: float, digits: int = 2) -> str:
    return "–" if math.isnan(value) else f"{value:.{digits}f}"


def _ratio(value: float, base: float) -> str:
    if math.isnan(value) or math.isnan(base):
        return "–"
    return f"{value / base:.1f}x" if base > 0 else ("∞" if value > 0 else "–")


def means(finished: Sequence[tuple[str, Path, Trial]],
          args: argparse.Namespace) -> dict[tuple[str, str], dict]:
    """Return each (skill, sampler or variant)'s figures, means over its seeds."""
    grouped: dict[tuple[str, str], list[dict[str, float]]] = {}
    for variant, root, trial in finished:
        name = f"{trial.sampler} ({variant})" if variant else trial.sampler
        grouped.setdefault((trial.skill, name), []).append(
            run_figures(trial, root, args.iterations))
    return {key: {name: _mean(run[name] for run in runs) for name in runs[0]}
            | {"seeds": len(runs)} for key, runs in grouped.items()}


def table(figures: dict[tuple[str, str], dict], skill: str) -> list[str]:
    """Return the Markdown table of one skill's samplers."""
    base = figures.get((skill, "uniform"), {})
    rows = []
    for (name, sampler), row in figures.items():
        if name != skill:
            continue
        rows.append([sampler, str(row["seeds"]), _shown(row["feasible"], 3),
                     _ratio(row["feasible"], base.get("feasible", math.nan)),
                     *(_shown(row[label], 2 if label == "k-NN" else 1)
                       for _, label in DIVERSITY),
                     _shown(row["successes"], 0),
                     _ratio(row["successes"], base.get("successes", math.nan)),
                     _shown(row["auc"])])
    return markdown_table(["sampler", "seeds", "feasible", "× Uniform", "structures",
                           "type sets", "k-NN", "successes", "× Uniform", "AUC"], rows)


def targets(figures: dict[tuple[str, str], dict], skill: str) -> str:
    """Return whether ATR meets the issue's targets against Uniform on ``skill``."""
    atr, uniform = figures.get((skill, "atr")), figures.get((skill, "uniform"))
    if atr is None or uniform is None:
        return "targets: need both atr and uniform"
    checks = [("feasible ≥ 5x Uniform", atr["feasible"] >= 5 * uniform["feasible"]),
              *((f"{label} ≥ Uniform", atr[label] >= uniform[label]) for _, label in DIVERSITY),
              ("successes ≥ 4x Uniform", atr["successes"] >= 4 * uniform["successes"])]
    if skill == "place-onto":
        checks.insert(0, ("feasible ≥ 0.5", atr["feasible"] >= 0.5))
    return "Targets: " + "; ".join(f"{name} {'yes' if ok else 'NO'}" for name, ok in checks)


def section(finished: Sequence[tuple[str, Path, Trial]], args: argparse.Namespace) -> str:
    """Return the Markdown section of the benchmark."""
    flags = " ".join([f"--skills {' '.join(args.skills)}", f"--samplers {' '.join(args.samplers)}",
                      f"--seeds {' '.join(map(str, args.seeds))}",
                      f"--iterations {args.iterations}",
                      f"--config {os.path.relpath(args.config, REPO)}",
                      *(f"--set {item}" for item in args.set),
                      *(f"--variant {item}" for item in args.variant),
                      *([f"--variant-skills {' '.join(args.variant_skills)}"]
                        if args.variant else []),
                      *([f"--section {args.section} --title '{args.title}'"]
                        if args.section != DEFAULT_SECTION else [])])
    figures = means(finished, args)
    shared = skill_config(args, args.skills[0])
    prior = ("its targets among the pairs the action applies to" if shared.applicable_targets
             else "typed targets")
    atr = ATRConfig()
    start, end = section_markers(args.section)
    lines = [start, f"## {args.title}", "",
             f"Produced by `python benchmarks/proposals.py {flags}` on "
             f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC ({platform.platform()}, "
             f"{os.cpu_count()} CPUs). No aids: every task from the prior ({prior}), "
             "only the policy acts. Figures over iterations "
             f"{args.iterations // 2 + 1}-{args.iterations}, means over seeds; *feasible* is "
             "the share of proposals that build, apply, are not already done and that the "
             "scripted policy solves (the audit: measured, never fed to training). "
             "*structures*, *type sets* and *k-NN* are over 10 feasible proposals a window "
             "(two windows a run), so with one seed a difference of one or two structures "
             "is noise; *successes* are training episodes, *AUC* V's against feasibility "
             "on a fixed set of prior draws. Rows with a setting in brackets are ATR with "
             "that one setting changed from its default (temperature "
             f"{atr.temperature:g}, beta {atr.beta:g}, diversity gate {atr.diversity_gate}, "
             f"{shared.sampler_batch} candidates a proposal); "
             "the targets line checks the default ATR row.", ""]
    for skill in args.skills:
        lines += [f"**{skill}**", "", *table(figures, skill), "", targets(figures, skill), ""]
    lines.append(end)
    return "\n".join(lines) + "\n"


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skills", nargs="+", default=["place-onto", "pull-with"])
    parser.add_argument("--samplers", nargs="+", default=["atr", "uniform"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--iterations", type=int, default=2000)
    parser.add_argument("--config", type=Path, default=REPO / "benchmarks" / "proposals.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a TrainConfig field for every run, after --config")
    parser.add_argument("--variant", action="append", default=[], metavar="[SKILL:]KEY=VALUE",
                        help="also run ATR with this one setting changed, on SKILL or on "
                             "--variant-skills (repeatable)")
    parser.add_argument("--variant-skills", nargs="+", default=["place-onto"], metavar="K",
                        help="the skills the variants run on (default place-onto)")
    parser.add_argument("--jobs", type=int, default=max(1, os.cpu_count() or 1))
    parser.add_argument("--runs", type=Path, default=REPO / "runs" / "proposals")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    parser.add_argument("--section", default=DEFAULT_SECTION)
    parser.add_argument("--title", default="Task samplers: what they propose (no aids)")
    args = parser.parse_args(argv)
    if args.iterations < 2 or args.jobs < 1:
        parser.error("--iterations must be at least 2 and --jobs at least 1")
    if not args.config.is_file():
        parser.error(f"--config {args.config}: no such file")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if not args.report_only:
        sweep(args)
    runs = [(variant, root, trial) for variant, root, trials in grids(args)
            for trial in trials]
    finished = [run for run in runs
                if done_iterations(run[2].folder(run[1])) >= args.iterations]
    missing = [f"{trial.name} {variant}".strip() for variant, root, trial in runs
               if (variant, root, trial) not in finished]
    if missing:
        print("not reported (unfinished): " + ", ".join(missing), file=sys.stderr)
    text = section(finished, args)
    print(text)
    write_section(args.out, text, *section_markers(args.section))
    return 0


if __name__ == "__main__":
    sys.exit(main())
