"""The training run's progress: a tqdm bar with the live success rate, or plain lines.

A run started from a terminal or a script without a ``progress`` callback shows a bar on
stderr (iterations, rate, time left, and the recent success rate with the counts beside
it); messages such as evaluations print above it. A caller that passes a callback (a
benchmark, a test) gets newline-terminated lines instead: a status line every
``every`` iterations and the same messages.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

#: Seconds between redraws of the bar on a terminal, and in a log file (not a terminal).
TERMINAL_REFRESH_SECONDS = 0.5
LOG_REFRESH_SECONDS = 30.0


@dataclass(frozen=True)
class Status:
    """What the bar shows of a run beside its iteration count."""

    success_rate: float
    """Mean reward of the recent training episodes (the last ``window``)."""
    window: int
    """How many recent episodes ``success_rate`` averages."""
    successes: int
    """Training episodes that succeeded, from the run's start."""
    infeasible: int
    """Proposed tasks whose scene could not be built."""
    nll: float
    """The last policy update's negative log-likelihood; NaN before the first."""

    def fields(self) -> dict[str, str]:
        """Return the status as the bar's ``name=value`` fields."""
        return {"success": f"{self.success_rate:.2f} (last {self.window})",
                "successes": str(self.successes), "infeasible": str(self.infeasible),
                "nll": "-" if math.isnan(self.nll) else f"{self.nll:.2f}"}


class TrainingProgress:
    """Progress of one run from iteration ``initial`` to ``total``.

    Args:
        label: What runs, e.g. ``place-onto/atr``.
        total: The run's last iteration.
        initial: The iteration it starts from (a resumed run's checkpoint).
        every: Refresh the shown status every this many iterations; 0 shows nothing
            but the messages.
        lines: Where lines go instead of a bar; None draws the bar on stderr.
    """

    def __init__(self, label: str, total: int, initial: int, every: int,
                 lines: Callable[[str], None] | None = None) -> None:
        self.label = label
        self.total = total
        self.every = every
        self._lines = lines
        self._initial = initial
        self._began = time.perf_counter()
        self._bar = None
        if lines is None and every:
            from tqdm import tqdm

            refresh = (TERMINAL_REFRESH_SECONDS if sys.stderr.isatty()
                       else LOG_REFRESH_SECONDS)
            self._bar = tqdm(total=total, initial=initial, desc=label, unit="it",
                             file=sys.stderr, mininterval=refresh, dynamic_ncols=True,
                             leave=True)

    def due(self, iteration: int) -> bool:
        """Return whether ``iteration`` is one whose status is shown."""
        return bool(self.every) and iteration % self.every == 0

    def advance(self, iteration: int, status: Status | None = None) -> None:
        """Record that ``iteration`` is done and show ``status`` if given (see ``due``)."""
        if self._bar is not None:
            self._bar.update(iteration - self._bar.n)
            if status is not None:
                self._bar.set_postfix(status.fields(), refresh=False)
        elif self._lines is not None and status is not None:
            rate = (iteration - self._initial) / max(time.perf_counter() - self._began, 1e-9)
            shown = " | ".join(f"{name} {value}" for name, value in status.fields().items())
            self._lines(f"[{self.label}] {iteration}/{self.total} {shown} | {rate:.2f} it/s")

    def say(self, message: str) -> None:
        """Print ``message`` (above the bar when there is one)."""
        if self._lines is not None:
            self._lines(message)
        elif self._bar is not None:
            self._bar.write(message, file=sys.stderr)
        else:
            print(message, file=sys.stderr, flush=True)

    def close(self) -> None:
        """Finish the bar (it stays on screen with its last status)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


__all__ = ["Status", "TrainingProgress"]
