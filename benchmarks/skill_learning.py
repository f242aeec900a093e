"""ATR against Uniform: success rate against environment steps, several seeds per sampler.

    python benchmarks/skill_learning.py [--skills place-onto pull-with] [--samplers atr uniform]
        [--seeds 0 1 2] [--iterations N] [--eval-every E] [--eval-episodes N]
        [--jobs J] [--runs runs/skill_learning] [--config FILE] [--report-only]
        [--keep DIR] [--out docs/benchmarks.md] [--plot docs/skill_learning.png]
        [--section NAME] [--title TEXT]

The grid of (skill, sampler, seed) is one ``atr-sweep`` (``atr_tamp.sweep``, on a local
Ray, ``--jobs`` trials at a time, one core each) into ``--runs``: every trial is one
``atr-train`` run in ``RUNS/<skill>/<sampler>/seed<S>/``, with the same budget and
evaluation schedule, configured by ``--config``: its top-level fields for every run, its
``skills:`` mapping for each skill's own (``benchmarks/figure3.yaml``: each skill's
shipped aid-free recipe, evaluated on the wide suite too). The sweep is always resumed:
a finished run is skipped and an unfinished one continues from its checkpoint up to
``--iterations``, so a budget too long for one sitting is run in parts by calling the
script again with the same arguments.

Then, from every run's ``learning_curve.csv``, it plots the mean and standard deviation
over seeds of the deterministic success rate on feasible sampled tasks, on the skill's
single-step problems and (for runs evaluated on them) on the wide suite's tasks against
environment steps (one per training iteration), like the paper's Figure 3, below them
the proposal audit's curves (the feasible share of the sampler's proposals, V's ROC-AUC
against feasibility, the k-NN diversity of the feasible proposals), and writes
the numbers (with the final rates and the areas under the curves, 95% intervals over
seeds, and the proposals' figures over each run's second half) between the markers
``<!-- NAME:start -->`` and ``<!-- NAME:end -->`` of ``docs/benchmarks.md`` (``NAME`` is
``--section``, ``skill-learning-benchmark`` by default), whatever they show: the tables
of ``atr-sweep``'s report (``atr_tamp.sweep_report``). Runs that have not reached
``--iterations`` are named, not reported. ``--report-only`` trains nothing and reports
what the run folders hold. ``--keep DIR`` copies each finished run's small files (its
learning curve, summary and config) into ``DIR`` in the same layout, so that a report
spread over sittings survives its run folders: ``--report-only --runs DIR`` rebuilds it.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import sys
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path

import yaml
from _grid import skill_config
from _markdown import write_section

from atr_tamp.sweep import Trial, TrialState, plan_sweep, run_sweep
from atr_tamp.sweep_report import curve_tables, done_iterations, plot_groups
from atr_tamp.train import TrainConfig

#: The section of ``--out`` written by default; ``--section`` names another.
DEFAULT_SECTION = "skill-learning-benchmark"
REPO = Path(__file__).resolve().parents[1]
#: The files of a run folder that ``--keep`` copies: enough for ``--report-only``.
KEPT_FILES = ("learning_curve.csv", "summary.json", "config.yaml")


def markers(section: str) -> tuple[str, str]:
    """Return the start and end markers of a section of ``docs/benchmarks.md``."""
    return f"<!-- {section}:start -->", f"<!-- {section}:end -->"


def skill_runs_config(args: argparse.Namespace, skill: str) -> TrainConfig:
    """Return the config of ``skill``'s trials (each cell sets the sampler and the seed).

    ``--config``'s shared fields and its ``skills:`` entry for ``skill``, with this call's
    budget and evaluation schedule.
    """
    config = skill_config(args.config, skill, args.iterations)
    config.eval_every = args.eval_every
    config.eval_episodes = config.eval_sampled_episodes = args.eval_episodes
    return config


def sweep(args: argparse.Namespace) -> list[TrialState]:
    """Run (or continue) the grid as one resumed sweep; return its trials' states."""
    states = [state for skill in args.skills
              for state in plan_sweep(skill_runs_config(args, skill), [skill], args.samplers,
                                      args.seeds, args.runs, resume=True)]
    return run_sweep(states, args.runs, cpus=args.jobs,
                     say=lambda line: print(line, file=sys.stderr, flush=True)).states


def outcome(state: TrialState, runs: Path) -> str:
    """Return one trial's line of the sitting's log."""
    trial = state.trial
    name = f"{trial.skill}/{trial.sampler}/seed {trial.seed}"
    if state.status == "done earlier":
        return f"{name}: already done"
    if state.status != "finished":
        return f"{name}: FAILED ({state.error}; see {trial.log(runs)})"
    return f"{name}: {'resumed' if state.resumed else 'trained'} in {state.seconds / 60:.1f} min"


def adopt_stored_schedule(trials: Sequence[Trial], args: argparse.Namespace) -> None:
    """Set ``args``' evaluation schedule to the one the runs were trained with.

    ``--report-only`` reports runs made earlier; their own ``config.yaml`` says how often
    and on how many episodes they were evaluated, whatever this call's flags say.

    Raises:
        SystemExit: (exit 2) if the runs were evaluated on different schedules.
    """
    schedules = set()
    for trial in trials:
        path = trial.folder(args.runs) / "config.yaml"
        if path.is_file():
            stored = yaml.safe_load(path.read_text())
            schedules.add((int(stored["eval_every"]), int(stored["eval_episodes"])))
    if len(schedules) > 1:
        print(f"error: the runs under {args.runs} were evaluated on different schedules "
              f"(every, episodes): {sorted(schedules)}", file=sys.stderr)
        raise SystemExit(2)
    if schedules:
        args.eval_every, args.eval_episodes = schedules.pop()


def keep(trial: Trial, args: argparse.Namespace) -> None:
    """Copy a finished run's ``KEPT_FILES`` into its folder under ``args.keep``."""
    source, target = trial.folder(args.runs), trial.folder(args.keep)
    if done_iterations(source) < args.iterations or source.resolve() == target.resolve():
        return
    target.mkdir(parents=True, exist_ok=True)
    for name in KEPT_FILES:
        if (source / name).is_file():
            partial = target / f".{name}.partial"
            shutil.copyfile(source / name, partial)
            partial.replace(target / name)


def groups(trials: Sequence[Trial], root: Path) -> dict[tuple[str, str], list[Path]]:
    """Return the run folders of each (skill, sampler), in the grid's order."""
    grouped: dict[tuple[str, str], list[Path]] = {}
    for trial in trials:
        grouped.setdefault((trial.skill, trial.sampler), []).append(trial.folder(root))
    return grouped


def section(finished: Sequence[Trial], args: argparse.Namespace, log: list[str]) -> str:
    """Return the Markdown section of the benchmark."""
    flags = " ".join([f"--skills {' '.join(args.skills)}", f"--samplers {' '.join(args.samplers)}",
                      f"--seeds {' '.join(map(str, args.seeds))}",
                      f"--iterations {args.iterations}", f"--eval-every {args.eval_every}",
                      f"--eval-episodes {args.eval_episodes}"]
                     + ([f"--config {args.config}"] if args.config else []))
    plot_path = os.path.relpath(args.plot, args.out.parent)
    wide = max((skill_runs_config(args, skill).eval_wide_episodes for skill in args.skills),
               default=0)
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
        "Every run is one `atr-train` run with the same budget and its skill's config; rates "
        "are the deterministic policy's (the Gaussian's mean) on feasible tasks from "
        "`sample_task` (*sampled*) and on the skill's five single-step problems, cycled "
        f"(*problems*), {args.eval_episodes} episodes each per evaluation"
        + (f", and on the wide suite's first {wide} tasks (*wide*)" if wide else "")
        + ". *Start* is the untrained policy (iteration 0). Mean and standard deviation are "
        "over seeds.",
        "",
        f"![ATR against Uniform]({plot_path})",
        "",
        *curve_tables(groups(finished, args.runs)),
        "",
        "This sitting: " + "; ".join(log) + ".",
        "",
        markers(args.section)[1],
    ]
    return "\n".join(lines) + "\n"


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
                        help="YAML file of TrainConfig fields given to every run, and under "
                             "skills: SKILL: those of each skill's runs")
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
    trials = [Trial(skill, sampler, seed) for skill in args.skills
              for sampler in args.samplers for seed in args.seeds]
    failed = False
    if args.report_only:
        adopt_stored_schedule(trials, args)
        log = ["report only, nothing trained"]
    else:
        try:
            states = sweep(args)
        except ValueError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        log = [outcome(state, args.runs) for state in states]
        failed = any(state.status == "failed" for state in states)
        print("\n".join(log), flush=True)
    if args.keep is not None:
        for trial in trials:
            keep(trial, args)
    # Only finished runs are reported: a run still going would pull every band back to
    # the iterations it has reached.
    reached = {trial: done_iterations(trial.folder(args.runs)) for trial in trials}
    finished = [trial for trial in trials if reached[trial] >= args.iterations]
    unfinished = [f"{trial.skill}/{trial.sampler}/seed {trial.seed} "
                  f"({reached[trial]} of {args.iterations} steps)"
                  for trial in trials if trial not in finished]
    if unfinished:
        log.append("not reported, unfinished: " + ", ".join(unfinished))
    plot_groups(groups(finished, args.runs), args.plot)
    text = section(finished, args, log)
    print(text)
    write_section(args.out, text, *markers(args.section))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
