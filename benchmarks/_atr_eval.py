"""Running ``atr-eval`` in a child process for its JSON report, shared by the benchmarks."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
_EVAL = "import sys; from atr_tamp.eval_cli import eval_main; sys.exit(eval_main(sys.argv[1:]))"


def atr_eval_json(argv: Sequence[str]) -> dict:
    """Run ``atr-eval ARGV --json`` in a fresh process and return its JSON line.

    A process of its own per call, so that evaluations share no simulator or random state.

    Raises:
        RuntimeError: if atr-eval fails (its stderr is in the message).
    """
    argv = [*map(str, argv), "--json"]
    done = subprocess.run([sys.executable, "-c", _EVAL, *argv], capture_output=True,
                          text=True, cwd=REPO, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"atr-eval {' '.join(argv)} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])
