"""Sequential tasks in closed loop: success rate and skills used per problem.

    python benchmarks/sequential.py [--episodes N] [--seed S] [--policy scripted|learned|auto]
                                    [--physics-hz HZ] [--out docs/benchmarks.md]

Runs ``atr-eval PROBLEM... --episodes N --json`` on every sequential problem in
``problems/`` in this process, prints the table and writes it between the markers below
in docs/benchmarks.md. The issue's target: with scripted policies every sequential task
reaches its goal on at least 80% of 100 seeded episodes.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from _markdown import write_section

from atr_tamp.eval_cli import eval_main
from atr_tamp.sim.layout import PHYSICS_HZ

START_MARKER = "<!-- sequential-benchmark:start -->"
END_MARKER = "<!-- sequential-benchmark:end -->"
REPO = Path(__file__).resolve().parents[1]
TARGET = 0.8


def markers(policy: str) -> tuple[str, str]:
    """Return the section markers of a policy's table (scripted keeps the original ones)."""
    if policy == "scripted":
        return START_MARKER, END_MARKER
    return (f"<!-- sequential-benchmark-{policy}:start -->",
            f"<!-- sequential-benchmark-{policy}:end -->")


def run(problems: list[Path], episodes: int, seed: int, policy: str,
        physics_hz: int = PHYSICS_HZ) -> dict:
    """Return atr-eval's JSON report for the problems (its per-episode lines are dropped)."""
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = eval_main([*map(str, problems), "--episodes", str(episodes), "--seed", str(seed),
                          "--policy", policy, "--physics-hz", str(physics_hz), "--json"])
    if code != 0:
        raise SystemExit(f"atr-eval failed with exit code {code}")
    return json.loads(buffer.getvalue().strip().splitlines()[-1])


def section(report: dict, episodes: int, seed: int, seconds: float,
            physics_hz: int = PHYSICS_HZ) -> str:
    """Return the Markdown section for a report."""
    policy = report["policy"]
    command = f"python benchmarks/sequential.py --episodes {episodes} --seed {seed}"
    if policy != "scripted":
        command += f" --policy {policy}"
    if physics_hz != PHYSICS_HZ:
        command += f" --physics-hz {physics_hz}"
    start, end = markers(policy)
    title = "## Sequential tasks in closed loop" + (
        "" if policy == "scripted" else f" (`--policy {policy}`)")
    lines = [
        start,
        title,
        "",
        f"Produced by `{command}` on {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC in "
        f"{seconds:.0f} s. Machine: {platform.platform()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}. Policy: {report['policy']}; physics at {physics_hz} Hz. "
        "Each episode generates the "
        "problem's initial state with a new seed and runs perceive, plan, act, replan until "
        "the goal holds, no plan exists, or 10 skills are spent.",
        "",
        f"Target: every sequential task reaches its goal in at least {TARGET:.0%} of episodes "
        "(the issue asks for 100 episodes per task).",
        "",
        "| Problem | Episodes | Success rate | Mean skills | Scene not built | >= 80% |",
        "|---|---|---|---|---|---|",
    ]
    for row in report["tasks"]:
        mark = "pass" if row["success_rate"] >= TARGET else "**FAIL**"
        lines.append(f"| `{Path(row['file']).name}` | {row['episodes']} | "
                     f"{row['success_rate']:.0%} | {row['mean_skills']:.2f} | "
                     f"{row['unbuilt_episodes']} | {mark} |")
    lines += ["", "*Scene not built*: episodes whose initial state rejection sampling could not "
              "realise for that seed (counted as failures).", "", end, ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy", choices=["scripted", "learned", "auto"], default="scripted",
                        help="scripted (the issue's target), or the shipped checkpoints "
                             "(auto: learned where one ships); each policy has its own table")
    parser.add_argument("--physics-hz", type=int, default=PHYSICS_HZ, metavar="HZ",
                        help=f"physics rate of the worlds (default {PHYSICS_HZ})")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    args = parser.parse_args(argv)
    problems = sorted((REPO / "problems").glob("*.pddl"))
    started = time.perf_counter()
    report = run(problems, args.episodes, args.seed, args.policy, args.physics_hz)
    text = section(report, args.episodes, args.seed, time.perf_counter() - started,
                   args.physics_hz)
    print(text)
    write_section(args.out, text, *markers(args.policy))
    print(f"wrote the sequential benchmark section of {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
