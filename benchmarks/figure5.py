"""The paper's Figure 5: the sequential tasks in closed loop with each sampler's skill library.

    python benchmarks/figure5.py [--runs runs/figure3] [--samplers atr uniform ...]
        [--iterations 10000] [--select-episodes 50] [--select-seed 4000]
        [--episodes 100] [--seed 0] [--jobs J] [--out docs/benchmarks.md]
        [--plot docs/figure5.png]

Reads the finished runs of Figure 3's grid (``benchmarks/skill_learning.py``:
``RUNS/<skill>/<sampler>/seed<S>/``, finished when its ``summary.json`` reached
``--iterations``). For every sampler and skill it picks the seed whose final policy does
best on held-out tasks: ``atr-eval --skill K --policy learned --checkpoint RUN/policy.pt
--suite default`` on ``--select-episodes`` generated feasible tasks from seed
``--select-seed`` (seeds no training run evaluated on; the shipped-skills benchmark uses
2000), ties to the lower seed. A sampler's library is those checkpoints; a skill the
sampler has no finished run of acts with its shipped checkpoint (``--policy auto``), and
the table says so. Each library then runs the closed loop on every sequential problem in
``problems/`` (``atr-eval PROBLEM... --policy auto --checkpoint SKILL=FILE ...``,
``--episodes`` seeds from ``--seed``), beside two references measured in the same run:
the shipped checkpoints and the scripted oracle. The success rates, with 95% Wilson
intervals, go between the markers below in ``docs/benchmarks.md`` and as a bar plot into
``--plot``, with each library's seeds, held-out rates and aids.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from _atr_eval import REPO, atr_eval_json
from _markdown import section_markers, write_section

from atr_tamp.eval_cli import wilson_interval
from atr_tamp.samplers import SAMPLERS

START_MARKER, END_MARKER = section_markers("figure5")
#: The reference libraries measured beside the samplers': policy choice of atr-eval.
REFERENCES = {"shipped": "auto", "scripted": "scripted"}


@dataclass
class Choice:
    """The seed of one (skill, sampler) chosen for the library, and what it was chosen on."""

    seed: int
    checkpoint: Path
    held_out: float
    rates: dict[int, float] = field(default_factory=dict)
    """Every finished seed's held-out success rate."""


def finished_runs(runs: Path, iterations: int) -> dict[tuple[str, str], dict[int, Path]]:
    """Return ``{(skill, sampler): {seed: policy.pt}}`` of the runs that reached ``iterations``."""
    found: dict[tuple[str, str], dict[int, Path]] = {}
    for summary in sorted(runs.glob("*/*/seed*/summary.json")):
        folder = summary.parent
        try:
            done = json.loads(summary.read_text()).get("iterations", 0)
            seed = int(folder.name.removeprefix("seed"))
        except (OSError, ValueError):
            continue
        if done >= iterations and (folder / "policy.pt").is_file():
            key = (folder.parent.parent.name, folder.parent.name)
            found.setdefault(key, {})[seed] = folder / "policy.pt"
    return found


def held_out_rate(skill: str, checkpoint: Path, episodes: int, seed: int) -> float:
    """Return a checkpoint's success rate on held-out default-suite tasks."""
    report = atr_eval_json(["--skill", skill, "--policy", "learned", "--checkpoint", checkpoint,
                            "--suite", "default", "--episodes", episodes, "--seed", seed])
    return float(report["success_rate"])


def select_libraries(runs: dict[tuple[str, str], dict[int, Path]], samplers: Sequence[str],
                     rate: Callable[[str, Path], float], jobs: int = 1
                     ) -> dict[str, dict[str, Choice]]:
    """Return each sampler's library: per skill, its best seed by ``rate(skill, checkpoint)``."""
    wanted = [(skill, sampler, seed, path) for (skill, sampler), seeds in sorted(runs.items())
              if sampler in samplers for seed, path in sorted(seeds.items())]
    with ThreadPoolExecutor(max(1, jobs)) as pool:
        rates = list(pool.map(lambda item: rate(item[0], item[3]), wanted))
    measured: dict[tuple[str, str], dict[int, tuple[float, Path]]] = {}
    for (skill, sampler, seed, path), value in zip(wanted, rates, strict=True):
        measured.setdefault((sampler, skill), {})[seed] = (value, path)
    libraries: dict[str, dict[str, Choice]] = {sampler: {} for sampler in samplers}
    for (sampler, skill), seeds in measured.items():
        best = max(sorted(seeds), key=lambda seed: seeds[seed][0])  # ties: the lowest seed
        libraries[sampler][skill] = Choice(best, seeds[best][1], seeds[best][0],
                                           {seed: rate for seed, (rate, _) in seeds.items()})
    return libraries


def closed_loop(problems: Sequence[Path], policy: str, library: dict[str, Choice],
                episodes: int, seed: int) -> dict:
    """Return atr-eval's closed-loop report of one library on the problems."""
    argv: list = [*problems, "--policy", policy, "--episodes", episodes, "--seed", seed]
    for skill, choice in sorted(library.items()):
        argv += ["--checkpoint", f"{skill}={choice.checkpoint}"]
    return atr_eval_json(argv)


def _interval(row: dict) -> tuple[float, float]:
    """Return the 95% Wilson interval of one problem's closed-loop success rate."""
    return wilson_interval(round(row["success_rate"] * row["episodes"]), row["episodes"])


def _rate_cell(row: dict) -> str:
    low, high = _interval(row)
    return f"{row['success_rate']:.2f} [{low:.2f}, {high:.2f}]"


def _library_cell(skill: str, library: dict[str, Choice]) -> str:
    choice = library.get(skill)
    if choice is None:
        return "shipped"
    every = ", ".join(f"{rate:.2f}" for _, rate in sorted(choice.rates.items()))
    return f"seed {choice.seed}: {choice.held_out:.2f} (seeds {every})"


def report(args: argparse.Namespace, libraries: dict[str, dict[str, Choice]],
           results: dict[str, dict], seconds: float) -> str:
    """Return the Markdown section: the libraries, then the closed-loop success rates."""
    problems = [row["problem"] for row in next(iter(results.values()))["tasks"]]
    skills = sorted({skill for library in libraries.values() for skill in library}
                    | {skill for result in results.values() for skill in result["learned"]})
    lines = [START_MARKER, "## Figure 5: sequential tasks with each sampler's skill library", "",
             f"Produced by `python benchmarks/figure5.py {' '.join(args.argv)}` on "
             f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC in {seconds:.0f} s "
             f"({platform.platform()}, {os.cpu_count()} CPUs). Each sampler's library holds, "
             f"per skill, the final policy of its Figure 3 run (`{args.runs}`, "
             f"{args.iterations} steps) that did best on {args.select_episodes} held-out "
             f"default-suite tasks (seed {args.select_seed}); *shipped* where the sampler has "
             f"no finished run of the skill. Every library then runs the closed loop on "
             f"{args.episodes} seeds of each problem (from {args.seed}); success rates with "
             f"95% Wilson intervals. *shipped* and *scripted* are the shipped checkpoints and "
             f"the scripted oracle, measured in the same run.", "",
             "Held-out success of the chosen seed (and of every finished seed, by seed):", "",
             "| library | " + " | ".join(f"`{skill}`" for skill in skills) + " |",
             "|---|" + "---|" * len(skills)]
    for name in libraries:
        lines.append(f"| {name} | " + " | ".join(
            _library_cell(skill, libraries[name]) for skill in skills) + " |")
    lines += ["", "| library | " + " | ".join(f"`{problem}`" for problem in problems)
              + " | aids |", "|---|" + "---|" * (len(problems) + 1)]
    for name, result in results.items():
        aids = sorted({f"{skill}: " + ", ".join(aid["name"] for aid in entry["aids"])
                       for skill, entry in result["learned"].items() if entry["aids"]})
        aids_cell = ("the oracle: reads the simulator's truth" if result["policy"] == "scripted"
                     else "; ".join(aids) or "none")
        lines.append(f"| {name} | " + " | ".join(_rate_cell(row) for row in result["tasks"])
                     + f" | {aids_cell} |")
    lines += ["", f"![Figure 5]({args.plot.name})" if args.plot else "", END_MARKER, ""]
    return "\n".join(lines)


def plot(results: dict[str, dict], path: Path) -> Path:
    """Write the success rates as grouped bars with their 95% intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    problems = [row["problem"] for row in next(iter(results.values()))["tasks"]]
    width = 0.8 / len(results)
    figure, axes = plt.subplots(figsize=(2.2 + 2.4 * len(problems), 3.6))
    for k, (name, result) in enumerate(results.items()):
        rates = np.array([row["success_rate"] for row in result["tasks"]])
        bounds = np.array([_interval(row) for row in result["tasks"]])
        errors = np.abs(bounds.T - rates)
        axes.bar(np.arange(len(problems)) + (k - (len(results) - 1) / 2) * width, rates, width,
                 yerr=errors, capsize=2, label=name)
    axes.set_xticks(np.arange(len(problems)), problems)
    axes.set_ylim(0, 1.05)
    axes.set_ylabel("success rate (95% interval)")
    axes.legend(fontsize=7, ncol=2)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs/figure3"))
    parser.add_argument("--samplers", nargs="+", choices=list(SAMPLERS), default=list(SAMPLERS))
    parser.add_argument("--iterations", type=int, default=10000)
    parser.add_argument("--select-episodes", type=int, default=50)
    parser.add_argument("--select-seed", type=int, default=4000)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=max(1, os.cpu_count() or 1))
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    parser.add_argument("--plot", type=Path, default=REPO / "docs" / "figure5.png")
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    started = time.perf_counter()
    runs = finished_runs(args.runs, args.iterations)
    libraries = select_libraries(
        runs, args.samplers, lambda skill, path: held_out_rate(
            skill, path, args.select_episodes, args.select_seed), args.jobs)
    libraries = {name: library for name, library in libraries.items() if library}
    if not libraries:
        print(f"figure5: no finished runs of {args.iterations} steps in {args.runs}",
              file=sys.stderr)
        return 2
    problems = sorted((REPO / "problems").glob("*.pddl"))
    jobs = [(name, "auto", library) for name, library in libraries.items()]
    jobs += [(name, policy, {}) for name, policy in REFERENCES.items()]
    with ThreadPoolExecutor(max(1, args.jobs)) as pool:
        reports = list(pool.map(lambda job: closed_loop(problems, job[1], job[2], args.episodes,
                                                        args.seed), jobs))
    results = {name: result for (name, _, _), result in zip(jobs, reports, strict=True)}
    text = report(args, libraries, results, time.perf_counter() - started)
    print(text)
    if args.plot:
        plot(results, args.plot)
    write_section(args.out, text, START_MARKER, END_MARKER)
    print(f"wrote the figure5 section of {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
