"""A sweep's learning curves as TensorBoard scalars (``atr-sweep --tensorboard``).

Each trial's ``learning_curve.csv`` is mirrored into ``DIR/tensorboard/<skill>/<sampler>/
seed<S>/``: one scalar per curve column (``problem_success``, ``sampled_success``,
``proposal_feasible``, ...), at the row's iteration as the step; empty cells are left
out. The mirror is a view, never an input: it is rebuilt from the curves whenever a sweep
starts (a resumed sweep's events are the whole run's, once each) and then follows new
evaluations as the driver sees them. ``tensorboard --logdir DIR/tensorboard`` shows it.
TensorBoard's event writer comes from ``torch.utils.tensorboard``, which needs the
``tensorboard`` package (``pip install 'atr-tamp[tensorboard]'``).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

#: The folder below the sweep's own that holds the event files.
TENSORBOARD_DIR = "tensorboard"


class TensorBoardUnavailable(RuntimeError):
    """``--tensorboard`` was asked for without the ``tensorboard`` package."""


def writer_class() -> Any:
    """Return TensorBoard's ``SummaryWriter``.

    Raises:
        TensorBoardUnavailable: If the ``tensorboard`` package is not installed.
    """
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as error:
        raise TensorBoardUnavailable(
            "--tensorboard needs the tensorboard package: pip install "
            "'atr-tamp[tensorboard]'") from error
    return SummaryWriter


class TensorBoardMirror:
    """Writes the learning curves of a sweep's trials as TensorBoard event files."""

    def __init__(self, root: str | Path) -> None:
        """Start an empty mirror under ``root/tensorboard`` (an earlier one is deleted).

        Raises:
            TensorBoardUnavailable: If the ``tensorboard`` package is not installed.
        """
        self._writer_class = writer_class()
        self.folder = Path(root) / TENSORBOARD_DIR
        shutil.rmtree(self.folder, ignore_errors=True)
        self._writers: dict[str, Any] = {}
        self._written: dict[str, float] = {}

    def sync(self, trial: str, rows: list[dict[str, float]]) -> int:
        """Write the curve rows of ``trial`` (e.g. ``place-onto/atr/seed0``) not yet written.

        Returns:
            How many rows were written.
        """
        last = self._written.get(trial, -math.inf)
        new = [row for row in rows if row["iteration"] > last]
        if not new:
            return 0
        writer = self._writers.get(trial)
        if writer is None:
            writer = self._writer_class(log_dir=str(self.folder / trial))
            self._writers[trial] = writer
        for row in new:
            step = int(row["iteration"])
            for key, value in row.items():
                if key != "iteration" and not math.isnan(value):
                    writer.add_scalar(key, value, step)
        writer.flush()
        self._written[trial] = new[-1]["iteration"]
        return len(new)

    def close(self) -> None:
        """Flush and close every trial's event file."""
        for writer in self._writers.values():
            writer.close()
        self._writers.clear()
