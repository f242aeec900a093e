"""The shipped skill checkpoints against the scripted heuristics, 50 + 50 episodes each.

    python benchmarks/shipped_skills.py [--skills place-onto ...] [--episodes 50]
        [--checkpoint-dir skills] [--physics-hz HZ] [--out docs/benchmarks.md]

For every skill, runs ``atr-eval --skill K --json`` with the scripted policy and, where
``skills/<skill>.pt`` exists, with the learned one, on the skill's single-step problems
(``problems/single_step/K``, cycled, seed 1000) and on feasible tasks drawn by the task
generator (seed 2000); the learned policy acts with its mean action. The bar (issue 5):
each shipped checkpoint succeeds on at least 70% of both. Numbers go between the markers
below in ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path

from _markdown import write_section

from atr_tamp.sim.layout import PHYSICS_HZ
from atr_tamp.skill import REGISTRY

REPO = Path(__file__).resolve().parent.parent
START_MARKER = "<!-- shipped-skills:start -->"
END_MARKER = "<!-- shipped-skills:end -->"
BAR = 0.7
PROBLEM_SEED, SAMPLED_SEED = 1000, 2000
_EVAL = "import sys; from atr_tamp.eval_cli import eval_main; sys.exit(eval_main(sys.argv[1:]))"


def checkpoint_path(folder: Path, skill: str) -> Path:
    """Return where a skill's shipped checkpoint lives (``skills/place_onto.pt``)."""
    return folder / f"{skill.replace('-', '_')}.pt"


def success_rate(skill: str, policy: str, episodes: int, problems: bool,
                 checkpoint: Path | None, physics_hz: int = PHYSICS_HZ) -> float:
    """Run ``atr-eval`` once and return its success rate."""
    argv = ["--skill", skill, "--policy", policy, "--episodes", str(episodes),
            "--physics-hz", str(physics_hz), "--json"]
    if problems:
        argv += ["--tasks", str(REPO / "problems" / "single_step" / skill),
                 "--seed", str(PROBLEM_SEED)]
    else:
        argv += ["--seed", str(SAMPLED_SEED)]
    if checkpoint is not None:
        argv += ["--checkpoint", str(checkpoint)]
    done = subprocess.run([sys.executable, "-c", _EVAL, *argv], capture_output=True,
                          text=True, cwd=REPO, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"atr-eval {' '.join(argv)} failed:\n{done.stderr}")
    return float(json.loads(done.stdout.strip().splitlines()[-1])["success_rate"])


def report(rows: list[dict], episodes: int, physics_hz: int = PHYSICS_HZ) -> str:
    """Return the markdown section for the measured rows."""
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        START_MARKER,
        "## Shipped skill checkpoints (`benchmarks/shipped_skills.py`)",
        "",
        f"{episodes} episodes per cell: the skill's single-step problems cycled (seed "
        f"{PROBLEM_SEED}) and feasible generated tasks (seed {SAMPLED_SEED}); the learned "
        f"policy acts with its mean; physics at {physics_hz} Hz. Bar: {BAR:.0%} on both. "
        f"{when}.",
        "",
        "| skill | checkpoint | problems: scripted | problems: learned | generated: scripted "
        "| generated: learned | meets the bar |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        learned = row.get("learned")
        meets = ("—" if learned is None
                 else "yes" if min(learned) >= BAR else "no")
        cells = [f"{row['scripted'][0]:.2f}",
                 "—" if learned is None else f"{learned[0]:.2f}",
                 f"{row['scripted'][1]:.2f}",
                 "—" if learned is None else f"{learned[1]:.2f}"]
        lines.append(f"| `{row['skill']}` | {row['checkpoint'] or 'none'} | "
                     + " | ".join(cells) + f" | {meets} |")
    lines.append(END_MARKER)
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Evaluate every skill; print the table and write it into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    shipped = [name for name in REGISTRY.names() if REGISTRY.get(name).checkpoint is not None]
    parser.add_argument("--skills", nargs="+", choices=REGISTRY.names(), default=shipped)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--checkpoint-dir", type=Path, default=REPO / "skills")
    parser.add_argument("--physics-hz", type=int, default=PHYSICS_HZ, metavar="HZ",
                        help=f"physics rate of the worlds (default {PHYSICS_HZ})")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    rows = []
    for skill in args.skills:
        path = checkpoint_path(args.checkpoint_dir, skill)
        checkpoint = path if path.is_file() else None
        row = {"skill": skill,
               "checkpoint": (str(path.relative_to(REPO)) if checkpoint and path.is_relative_to(
                   REPO) else str(checkpoint) if checkpoint else None),
               "scripted": [success_rate(skill, "scripted", args.episodes, suite, None,
                                         args.physics_hz) for suite in (True, False)]}
        if checkpoint is not None:
            row["learned"] = [success_rate(skill, "learned", args.episodes, suite, checkpoint,
                                           args.physics_hz) for suite in (True, False)]
        print(json.dumps(row), flush=True)
        rows.append(row)
    section = report(rows, args.episodes, args.physics_hz)
    print(section)
    write_section(args.out, section, START_MARKER, END_MARKER)
    return 0


if __name__ == "__main__":
    sys.exit(main())
