"""ATR against Uniform: success rate against environment steps, several seeds per sampler.

    python benchmarks/skill_learning.py [--skills place-onto pull-with] [--samplers atr uniform]
        [--seeds 0 1 2] [--iterations N] [--eval-every E] [--eval-episodes N]
        [--jobs J] [--runs runs/skill_learning] [--config FILE] [--report-only]
        [--keep DIR] [--out docs/benchmarks.md] [--plot docs/skill_learning.png]
        [--section NAME] [--title TEXT]

Every (skill, sampler, seed) is one ``atr-train`` run in its own folder under ``--runs``,
with the same budget, evaluation schedule and config file, run ``--jobs`` at a time as
separate processes (one core each). A run whose folder holds a checkpoint is continued
with ``--resume`` up to ``--iterations``, so a budget too long for one sitting is run in
parts by calling the script again with the same arguments; a finished run is skipped.

Then, from every run's ``learning_curve.csv``, it plots the mean and standard deviation
over seeds of the deterministic success rate on feasible sampled tasks and on the
skill's single-step problems against environment steps (one per training iteration),
like the paper's Figure 3, and writes the final numbers between the markers
``<!-- NAME:start -->`` and ``<!-- NAME:end -->`` of ``docs/benchmarks.md`` (``NAME`` is
``--section``, ``skill-learning-benchmark`` by default), whatever they show. Runs that
have not reached ``--iterations`` are named, not reported. ``--report-only`` trains
nothing and reports what the run folders hold. ``--keep DIR`` copies each finished
run's small files (its learning curve, summary and config) into ``DIR`` in the same
layout, so that a report spread over sittings survives its run folders:
``--report-only --runs DIR`` rebuilds it.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import yaml
from _markdown import write_section

#: The section of ``--out`` written by default; ``--section`` names another.
DEFAULT_SECTION = "skill-learning-benchmark"


def markers(section: str) -> tuple[str, str]:
    """Return the start and end markers of a section of ``docs/benchmarks.md``."""
    return f"<!-- {section}:start -->", f"<!-- {section}:end -->"
REPO = Path(__file__).resolve().parents[1]
#: The files of a run folder that ``--keep`` copies: enough for ``--report-only``.
KEPT_FILES = ("learning_curve.csv", "summary.json", "config.yaml")
METRICS = (("sampled_success", "feasible sampled tasks"),
           ("problem_success", "single-step problems"))
#: The share of a run's steps whose evaluations make the *early* range of the range table.
EARLY_SHARE = 0.3


@dataclass(frozen=True)
class Run:
    """One training run of the benchmark."""

    skill: str
    sampler: str
    seed: int

    def folder(self, root: Path) -> Path:
        """Return the run's output folder under ``root``."""
        return root / self.skill / self.sampler / f"seed_{self.seed}"


def done_iterations(folder: Path) -> int:
    """Return the last evaluated iteration of a run folder (0 when it holds none)."""
    rows = read_curve(folder)
    return int(rows[-1]["iteration"]) if rows else 0


def read_curve(folder: Path) -> list[dict[str, float]]:
    """Return the rows of a run's learning curve, numbers parsed (empty cells as NaN)."""
    path = folder / "learning_curve.csv"
    if not path.is_file():
        return []
    with path.open() as stream:
        return [{key: float(value) if value != "" else float("nan")
                 for key, value in row.items()} for row in csv.DictReader(stream)]


def train_command(run: Run, args: argparse.Namespace, resume: bool) -> list[str]:
    """Return the ``atr-train`` command line of a run."""
    command = [sys.executable, "-m", "atr_tamp.train_cli", "--skill", run.skill,
               "--sampler", run.sampler, "--seed", str(run.seed),
               "--iterations", str(args.iterations), "--eval-every", str(args.eval_every),
               "--eval-episodes", str(args.eval_episodes),
               "--eval-sampled-episodes", str(args.eval_episodes),
               "--out", str(run.folder(args.runs)), "--quiet", "--json"]
    if args.config is not None:
        command += ["--config", str(args.config)]
    if resume:
        command.append("--resume")
    return command


def train(run: Run, args: argparse.Namespace) -> tuple[Run, float, str]:
    """Run (or continue) one training run; return it, its seconds and its outcome."""
    folder = run.folder(args.runs)
    if done_iterations(folder) >= args.iterations:
        return run, 0.0, "already done"
    resume = (folder / "checkpoint.pt").is_file()
    log = folder.parent / f"seed_{run.seed}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with log.open("a") as stream:
        code = subprocess.call(train_command(run, args, resume), stdout=stream,
                               stderr=subprocess.STDOUT, cwd=REPO)
    seconds = time.perf_counter() - start
    outcome = "resumed" if resume else "trained"
    if code != 0:
        outcome = f"FAILED (exit {code}; see {log})"
    return run, seconds, outcome


def adopt_stored_schedule(runs: Sequence[Run], args: argparse.Namespace) -> None:
    """Set ``args``' evaluation schedule to the one the runs were trained with.

    ``--report-only`` reports runs made earlier; their own ``config.yaml`` says how often
    and on how many episodes they were evaluated, whatever this call's flags say.

    Raises:
        SystemExit: (exit 2) if the runs were evaluated on different schedules.
    """
    schedules = set()
    for run in runs:
        path = run.folder(args.runs) / "config.yaml"
        if path.is_file():
            stored = yaml.safe_load(path.read_text())
            schedules.add((int(stored["eval_every"]), int(stored["eval_episodes"])))
    if len(schedules) > 1:
        print(f"error: the runs under {args.runs} were evaluated on different schedules "
              f"(every, episodes): {sorted(schedules)}", file=sys.stderr)
        raise SystemExit(2)
    if schedules:
        args.eval_every, args.eval_episodes = schedules.pop()


def keep(run: Run, args: argparse.Namespace) -> None:
    """Copy a finished run's ``KEPT_FILES`` into its folder under ``args.keep``."""
    source, target = run.folder(args.runs), run.folder(args.keep)
    if done_iterations(source) < args.iterations or source.resolve() == target.resolve():
        return
    target.mkdir(parents=True, exist_ok=True)
    for name in KEPT_FILES:
        if (source / name).is_file():
            partial = target / f".{name}.partial"
            shutil.copyfile(source / name, partial)
            partial.replace(target / name)


def aggregate(runs: Sequence[Run], root: Path, skill: str, sampler: str, metric: str
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Return the iterations, mean and std over seeds of ``metric``, and the seed count.

    Only iterations every seed has reached are kept, so the band always averages
    the same seeds.
    """
    curves = [read_curve(run.folder(root)) for run in runs
              if run.skill == skill and run.sampler == sampler]
    curves = [curve for curve in curves if curve]
    if not curves:
        return np.zeros(0), np.zeros(0), np.zeros(0), 0
    common = sorted(set.intersection(*({row["iteration"] for row in curve} for curve in curves)))
    values = np.array([[next(row[metric] for row in curve if row["iteration"] == it)
                        for it in common] for curve in curves])
    return np.array(common), values.mean(axis=0), values.std(axis=0), len(curves)


def plot(runs: Sequence[Run], args: argparse.Namespace) -> Path:
    """Draw mean and std per sampler against environment steps, one column per skill."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    skills = list(dict.fromkeys(run.skill for run in runs))
    samplers = list(dict.fromkeys(run.sampler for run in runs))
    figure, axes = plt.subplots(len(METRICS), len(skills), squeeze=False,
                                figsize=(4.2 * len(skills), 3.2 * len(METRICS)), sharey=True)
    for column, skill in enumerate(skills):
        for row, (metric, label) in enumerate(METRICS):
            axis = axes[row][column]
            for sampler in samplers:
                steps, mean, std, seeds = aggregate(runs, args.runs, skill, sampler, metric)
                if not seeds:
                    continue
                line, = axis.plot(steps, mean, marker="o", markersize=3,
                                  label=f"{sampler.upper() if sampler == 'atr' else sampler} "
                                        f"({seeds} seed{'' if seeds == 1 else 's'})")
                axis.fill_between(steps, np.clip(mean - std, 0, 1), np.clip(mean + std, 0, 1),
                                  color=line.get_color(), alpha=0.2)
            axis.set_title(f"{skill}: {label}", fontsize=10)
            axis.set_ylim(0, 1)
            axis.grid(alpha=0.3)
            if row == len(METRICS) - 1:
                axis.set_xlabel("environment steps")
            if column == 0:
                axis.set_ylabel("success rate")
            axis.legend(fontsize=8, loc="lower right")
    figure.tight_layout()
    args.plot.parent.mkdir(parents=True, exist_ok=True)
    temporary = args.plot.with_name(f".{args.plot.name}.tmp")
    figure.savefig(temporary, dpi=120, format="png")
    os.replace(temporary, args.plot)
    plt.close(figure)
    return args.plot


def summary_rows(runs: Sequence[Run], root: Path) -> list[list[str]]:
    """Return one Markdown table row per (skill, sampler): final rates and budget."""
    rows = []
    for skill in dict.fromkeys(run.skill for run in runs):
        for sampler in dict.fromkeys(run.sampler for run in runs):
            cells = [f"`{skill}`", sampler]
            group = [run for run in runs if run.skill == skill and run.sampler == sampler]
            bands = [aggregate(runs, root, skill, sampler, metric) for metric, _ in METRICS]
            for _, mean, std, band_seeds in bands:
                start = f"{mean[0]:.2f}" if band_seeds else "–"
                final = f"{mean[-1]:.2f} ± {std[-1]:.2f}" if band_seeds else "–"
                cells += [start, final]
            steps, _, _, seeds = bands[0]
            stored = [json.loads(path.read_text()) for path in
                      (run.folder(root) / "summary.json" for run in group) if path.is_file()]
            successes = [int(s["train_successes"]) for s in stored]
            curves = [read_curve(run.folder(root)) for run in group]
            minutes = [curve[-1]["seconds"] / 60 for curve in curves if curve]
            cells += [str(seeds), str(int(steps[-1])) if seeds else "0",
                      f"{np.mean(successes):.0f}" if successes else "–",
                      f"{np.mean(minutes):.1f}" if minutes else "–"]
            rows.append(cells)
    return rows


def range_rows(runs: Sequence[Run], root: Path) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the range table: mean rates early and late in the runs.

    Each cell averages over seeds and over the evaluations in its range of steps (the
    first ``EARLY_SHARE`` of the steps, the untrained policy left out, then the rest),
    which resolves more than a single evaluation's 20-50 episodes do.
    """
    header, rows = ["Skill", "Sampler"], []
    for skill in dict.fromkeys(run.skill for run in runs):
        for sampler in dict.fromkeys(run.sampler for run in runs):
            cells = [f"`{skill}`", sampler]
            for metric, _ in METRICS:
                steps, mean, _, seeds = aggregate(runs, root, skill, sampler, metric)
                if not seeds:
                    cells += ["–", "–"]
                    continue
                early = (steps > 0) & (steps <= EARLY_SHARE * steps[-1])
                late = steps > EARLY_SHARE * steps[-1]
                for chosen in (early, late):
                    cells.append(f"{mean[chosen].mean():.2f} ({int(chosen.sum())})"
                                 if chosen.any() else "–")
                if len(header) < 2 + 2 * len(METRICS):
                    bound = int(steps[early][-1]) if early.any() else 0
                    name = "Sampled" if metric == "sampled_success" else "Problems"
                    header += [f"{name}: steps 1-{bound}",
                               f"{name}: steps {bound + 1}-{int(steps[-1])}"]
            rows.append(cells)
    return header, rows


def section(runs: Sequence[Run], args: argparse.Namespace, log: list[str]) -> str:
    """Return the Markdown section of the benchmark."""
    flags = " ".join([f"--skills {' '.join(args.skills)}", f"--samplers {' '.join(args.samplers)}",
                      f"--seeds {' '.join(map(str, args.seeds))}",
                      f"--iterations {args.iterations}", f"--eval-every {args.eval_every}",
                      f"--eval-episodes {args.eval_episodes}"]
                     + ([f"--config {args.config}"] if args.config else []))
    plot_path = os.path.relpath(args.plot, args.out.parent)
    header = ["Skill", "Sampler", "Sampled: start", "Sampled: final (mean ± std)",
              "Problems: start", "Problems: final (mean ± std)", "Seeds", "Steps",
              "Training successes (mean)", "Minutes per run (mean)"]
    lines = [
        markers(args.section)[0],
        f"## {args.title}",
        "",
        (f"Runs made with `python benchmarks/skill_learning.py {flags}`; reported from the "
         "files they left (`--report-only`)" if args.report_only else
         f"Produced by `python benchmarks/skill_learning.py {flags}`") + " on "
        f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC. Machine: {platform.platform()}, "
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}; {args.jobs} runs at a "
        "time, one core each.",
        "",
        "Every run is one `atr-train` run with the same budget and config; rates are the "
        "deterministic policy's (the Gaussian's mean) on feasible tasks from `sample_task` "
        "(*sampled*) and on the skill's five single-step problems, cycled (*problems*), "
        f"{args.eval_episodes} episodes each per evaluation. *Start* is the untrained "
        "policy (iteration 0). Mean and standard deviation are over seeds.",
        "",
        f"![ATR against Uniform]({plot_path})",
        "",
        *markdown_table(header, summary_rows(runs, args.runs)),
        "",
        "Mean over seeds and over the evaluations in a range of steps (how many in "
        "brackets):",
        "",
        *markdown_table(*range_rows(runs, args.runs)),
        "",
        "This sitting: " + "; ".join(log) + ".",
        "",
        markers(args.section)[1],
    ]
    return "\n".join(lines) + "\n"


def markdown_table(header: list[str], rows: list[list[str]]) -> list[str]:
    """Return the lines of a Markdown table."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(row) + " |" for row in rows)]


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skills", nargs="+", default=["place-onto", "pull-with"])
    parser.add_argument("--samplers", nargs="+", default=["atr", "uniform"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--iterations", type=int, default=10000)
    parser.add_argument("--eval-every", type=int, default=1000)
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=max(1, os.cpu_count() or 1))
    parser.add_argument("--runs", type=Path, default=REPO / "runs" / "skill_learning")
    parser.add_argument("--config", type=Path, default=None,
                        help="YAML file of TrainConfig fields given to every run")
    parser.add_argument("--keep", type=Path, default=None,
                        help="copy each finished run's curve, summary and config here")
    parser.add_argument("--report-only", action="store_true",
                        help="train nothing; plot and report what the run folders hold")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    parser.add_argument("--plot", type=Path, default=REPO / "docs" / "skill_learning.png")
    parser.add_argument("--section", default=DEFAULT_SECTION,
                        help="the marker name of the section of --out to write "
                             f"(default {DEFAULT_SECTION})")
    parser.add_argument("--title", default="Skill learning: ATR against Uniform",
                        help="the section's heading")
    args = parser.parse_args(argv)
    for name in ("iterations", "eval_every", "eval_episodes", "jobs"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be at least 1")
    if args.config is not None and not args.config.is_file():
        parser.error(f"--config {args.config}: no such file")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    runs = [Run(skill, sampler, seed) for skill in args.skills for sampler in args.samplers
            for seed in args.seeds]
    log: list[str] = []
    failed = False
    if not args.report_only:
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            for run, seconds, outcome in pool.map(lambda r: train(r, args), runs):
                line = f"{run.skill}/{run.sampler}/seed {run.seed}: {outcome}"
                if seconds:
                    line += f" in {seconds / 60:.1f} min"
                print(line, flush=True)
                log.append(line)
                failed |= outcome.startswith("FAILED")
    else:
        adopt_stored_schedule(runs, args)
        log.append("report only, nothing trained")
    if args.keep is not None:
        for run in runs:
            keep(run, args)
    # Only finished runs are reported: a run still going would pull every band back to
    # the iterations it has reached.
    reached = {run: done_iterations(run.folder(args.runs)) for run in runs}
    finished = [run for run in runs if reached[run] >= args.iterations]
    unfinished = [f"{run.skill}/{run.sampler}/seed {run.seed} "
                  f"({reached[run]} of {args.iterations} steps)"
                  for run in runs if run not in finished]
    if unfinished:
        log.append("not reported, unfinished: " + ", ".join(unfinished))
    plot(finished, args)
    text = section(finished, args, log)
    print(text)
    write_section(args.out, text, *markers(args.section))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
