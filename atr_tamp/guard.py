"""The top-level guard of every command: no traceback reaches the user.

Each console script runs its ``main`` through :func:`run_guarded`:

* a ``main`` returns its own exit code (0 success, 1 failed / no plan / a resource bound
  reached, 2 bad input);
* Ctrl-C exits 130 with one line (files are written atomically, so each is whole);
* any other exception is an internal error: exit 3, one line
  ``PROG: internal error: <message>`` and the file the full traceback was written to
  (in the cache folder's ``crashes/``); with ``--debug`` the traceback is printed instead.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path

EXIT_INTERNAL, EXIT_INTERRUPTED = 3, 130


def _crash_file(prog: str, text: str) -> Path | None:
    """Write ``text`` to a new file in the crash folder; return it (None if it cannot)."""
    from atr_tamp.suites import cache_dir

    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S%f")
    path = cache_dir() / "crashes" / f"{prog}-{stamp}.txt"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError:
        return None
    return path


def run_guarded(prog: str, main: Callable[[Sequence[str] | None], int],
                argv: Sequence[str] | None = None) -> int:
    """Run ``main(argv)`` under the guard (see the module docstring); return the exit code.

    ``--debug`` anywhere in the arguments is taken out before ``main`` sees them.
    """
    arguments = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in arguments
    arguments = [argument for argument in arguments if argument != "--debug"]
    try:
        return main(arguments)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SystemExit:
        raise
    except Exception as error:  # noqa: BLE001 - the guard's whole job
        import traceback  # only here: a command that works does not pay for it

        text = traceback.format_exc()
        if debug:
            print(text, file=sys.stderr, end="")
            print(f"{prog}: internal error: {error}", file=sys.stderr)
            return EXIT_INTERNAL
        path = _crash_file(prog, text)
        where = f"the traceback is in {path}" if path is not None else "no traceback written"
        message = str(error).strip().splitlines()[0] if str(error).strip() else ""
        print(f"{prog}: internal error: {type(error).__name__}"
              f"{': ' + message if message else ''} ({where}; --debug prints it)",
              file=sys.stderr)
        return EXIT_INTERNAL


def plan() -> int:
    """The ``atr-plan`` console script."""
    from atr_tamp.cli import plan_main

    return run_guarded("atr-plan", plan_main)


def evaluate() -> int:
    """The ``atr-eval`` console script."""
    from atr_tamp.eval_cli import eval_main

    return run_guarded("atr-eval", eval_main)


def train() -> int:
    """The ``atr-train`` console script."""
    from atr_tamp.train_cli import train_main

    return run_guarded("atr-train", train_main)


def sweep() -> int:
    """The ``atr-sweep`` console script."""
    from atr_tamp.sweep_cli import sweep_main

    return run_guarded("atr-sweep", sweep_main)


__all__ = ["EXIT_INTERNAL", "EXIT_INTERRUPTED", "evaluate", "plan", "run_guarded", "sweep",
           "train"]
