"""The shipped skill checkpoints against the baselines, per suite, with 95% intervals.

    python benchmarks/shipped_skills.py [--skills place-onto ...] [--episodes 50]
        [--suites default problems wide] [--checkpoint-dir skills] [--physics-hz HZ]
        [--out docs/benchmarks.md]

For every skill and suite (``atr_tamp.suites``: ``default``, generated feasible tasks,
seed 2000; ``problems``, its single-step problems cycled, seed 1000; ``wide``, sizes
over each type's whole range, the fixed list the scripted policy solves) it runs
``atr-eval --skill K --suite S --json`` with four policies: the learned one (the shipped
checkpoint, acting with its mean), the best constant action in the checkpoint's action
frame and heights (searched once and cached: ``atr_tamp.baselines``), the scripted
heuristic (an oracle) and the untrained network. The targets (issue 26): learned at
least 0.8 on ``default`` and ``problems``, and at least the constant plus 0.25 on
``wide``. The table goes between the markers below in ``docs/benchmarks.md``, with the
aids each checkpoint was trained with.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path

from _atr_eval import REPO, atr_eval_json
from _markdown import section_markers, write_section

from atr_tamp.sim.layout import PHYSICS_HZ
from atr_tamp.skill import REGISTRY

START_MARKER, END_MARKER = section_markers("shipped-skills")
#: Targets: the learned rate on the default suite and the problems, and its lead over
#: the constant on the wide suite.
LEARNED_TARGET, WIDE_LEAD = 0.8, 0.25
SEEDS = {"default": 2000, "problems": 1000, "wide": 0}
POLICIES = ("learned", "constant", "scripted", "untrained")


def checkpoint_path(folder: Path, skill: str) -> Path:
    """Return where a skill's shipped checkpoint lives (``skills/place_onto.pt``)."""
    return folder / f"{skill.replace('-', '_')}.pt"


def evaluate(skill: str, policy: str, suite: str, episodes: int, checkpoint: Path | None,
             physics_hz: int = PHYSICS_HZ) -> dict:
    """Run ``atr-eval`` once and return its JSON report."""
    argv = ["--skill", skill, "--policy", policy, "--suite", suite, "--episodes",
            str(episodes), "--seed", str(SEEDS[suite]), "--physics-hz", str(physics_hz)]
    if checkpoint is not None:
        argv += ["--checkpoint", str(checkpoint)]
    return atr_eval_json(argv)


def _cell(report: dict | None) -> str:
    if report is None:
        return "—"
    low, high = report["interval"]
    return f"{report['success_rate']:.2f} [{low:.2f}, {high:.2f}]"


def _verdict(reports: dict[str, dict]) -> str:
    """Return which targets the learned policy meets on this suite."""
    learned, constant = reports.get("learned"), reports.get("constant")
    if learned is None:
        return "—"
    suite = learned["suite"]
    if suite == "wide":
        if constant is None:
            return "—"
        lead = learned["success_rate"] - constant["success_rate"]
        return f"{'yes' if lead >= WIDE_LEAD else 'no'} (lead {lead:+.2f})"
    return "yes" if learned["success_rate"] >= LEARNED_TARGET else "no"


def report(rows: list[dict], episodes: int, physics_hz: int = PHYSICS_HZ) -> str:
    """Return the markdown section for the measured rows."""
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        START_MARKER,
        "## Shipped skill checkpoints (`benchmarks/shipped_skills.py`)",
        "",
        f"{episodes} episodes per cell, success rate [95% Wilson interval]; suites: "
        f"`default` (generated feasible tasks, seed {SEEDS['default']}), `problems` (the "
        f"single-step problems cycled, seed {SEEDS['problems']}), `wide` (sizes over each "
        f"type's whole range, the fixed list the scripted policy solves). The learned "
        f"policy and the untrained one act with their means; the constant is the best "
        f"single action in the checkpoint's frame (cross-entropy search on other seeds). "
        f"Targets: learned at least {LEARNED_TARGET} on `default` and `problems`, at least "
        f"the constant + {WIDE_LEAD} on `wide`. Physics at {physics_hz} Hz. {when}.",
        "",
        "| skill | suite | learned | constant | scripted | untrained | target met |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        for suite, reports in row["suites"].items():
            cells = [_cell(reports.get(policy)) for policy in POLICIES]
            lines.append(f"| `{row['skill']}` | {suite} | " + " | ".join(cells)
                         + f" | {_verdict(reports)} |")
    lines += ["", "Aids of each checkpoint (the simulator's truth its training used):", ""]
    for row in rows:
        aids = row.get("aids")
        text = ("not recorded" if aids is None else "none (the paper's regime)" if not aids
                else ", ".join(f"`{aid['name']}={aid['value']}`" for aid in aids))
        lines.append(f"- `{row['skill']}` ({row['checkpoint'] or 'no checkpoint'}): {text}")
    lines.append(END_MARKER)
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Evaluate every skill; print the table and write it into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    shipped = [name for name in REGISTRY.names() if REGISTRY.get(name).checkpoint is not None]
    parser.add_argument("--skills", nargs="+", choices=REGISTRY.names(), default=shipped)
    parser.add_argument("--suites", nargs="+", choices=list(SEEDS),
                        default=["default", "problems", "wide"])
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
        row = {"skill": skill, "suites": {}, "aids": None,
               "checkpoint": (str(path.relative_to(REPO)) if checkpoint and path.is_relative_to(
                   REPO) else str(checkpoint) if checkpoint else None)}
        for suite in args.suites:
            reports = {}
            for policy in POLICIES:
                if policy == "learned" and checkpoint is None:
                    continue
                # The scripted heuristic has no checkpoint; the others act in its frame.
                reports[policy] = evaluate(skill, policy, suite, args.episodes,
                                           None if policy == "scripted" else checkpoint,
                                           args.physics_hz)
            row["suites"][suite] = reports
            if "learned" in reports:
                row["aids"] = reports["learned"]["aids"]
            print(json.dumps({"skill": skill, "suite": suite,
                              **{k: v["success_rate"] for k, v in reports.items()}}),
                  flush=True)
        rows.append(row)
    section = report(rows, args.episodes, args.physics_hz)
    print(section)
    write_section(args.out, section, START_MARKER, END_MARKER)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
