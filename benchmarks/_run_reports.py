"""The command line and the output of the benchmarks that read training runs' checkpoints.

``benchmarks/atr_terms.py``, ``proposal_diversity.py`` and ``selection_rules.py`` each take
run folders, a seed, the Markdown file and its section, and end by printing their section
and writing it there.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path

from _atr_eval import REPO
from _markdown import section_markers, write_section


def run_parser(description: str, section: str) -> argparse.ArgumentParser:
    """Return a parser with ``RUN...``, ``--seed``, ``--out`` and ``--section``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    parser.add_argument("--section", default=section)
    return parser


def command_line(script: str, argv: Sequence[str] | None) -> str:
    """Return the command that ran ``benchmarks/SCRIPT`` with ``argv`` (None: this process's)."""
    return f"python benchmarks/{script} " + " ".join(
        map(str, sys.argv[1:] if argv is None else argv))


def produced_by(command: str) -> str:
    """Return the opening of a section's description: the command, the time, the source."""
    return (f"Produced by `{command}` on {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC "
            "from the runs' checkpoints (nothing retrained")


def publish(text: str, out: Path, section: str) -> None:
    """Print a section and write it between its markers in ``out``."""
    print(text)
    write_section(out, text, *section_markers(section))
