"""One run per folder: an exclusive lock on a training run's output folder.

:class:`RunLock` creates ``<folder>/.atr-run.lock`` with ``O_CREAT | O_EXCL``, which is
atomic on local filesystems and on the network filesystems run folders are shared on
(NFS v3 and later), and writes the holder's host, process id and start time into it. A
second run into the folder finds the file and is refused, naming the holder. A lock
whose holder was on this host and whose process is gone is stale: it is reported and
taken over. A lock of another host cannot be checked from here; the message says how to
remove it once the user knows that run is over. The lock is removed on exit.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from pathlib import Path
from types import TracebackType

#: The lock file's name inside a run folder.
LOCK_FILE = ".atr-run.lock"


class RunLocked(ValueError):
    """Another run holds the folder's lock."""


def _alive(pid: int) -> bool:
    """Return whether a process of this host with ``pid`` exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, under another user
        return True
    except OSError:
        return False
    return True


def lock_holder(folder: str | Path) -> dict | None:
    """Return what ``folder``'s lock records of its holder (host, pid, started), or None.

    None when the folder is not locked; ``{}`` when the lock file cannot be read.
    """
    path = Path(folder) / LOCK_FILE
    if not path.is_file():
        return None
    try:
        holder = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return holder if isinstance(holder, dict) else {}


def holder_gone(holder: dict) -> bool:
    """Return whether a lock's holder is known to be gone: a process of this host that died."""
    pid = holder.get("pid")
    return (holder.get("host") == socket.gethostname() and isinstance(pid, int)
            and not _alive(pid))


class RunLock:
    """An exclusive lock on ``folder`` for the life of a ``with`` block (see the module).

    Raises:
        RunLocked: On entry, if another live run holds it, naming that run.
    """

    def __init__(self, folder: str | Path) -> None:
        self.path = Path(folder) / LOCK_FILE
        self.held = False

    def _holder(self) -> dict:
        return lock_holder(self.path.parent) or {}

    def _create(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            descriptor = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(descriptor, "w") as stream:
            json.dump({"host": socket.gethostname(), "pid": os.getpid(),
                       "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}, stream)
            stream.flush()
            os.fsync(stream.fileno())
        return True

    def __enter__(self) -> RunLock:
        for _ in range(2):
            if self._create():
                self.held = True
                return self
            holder = self._holder()
            host, pid = holder.get("host"), holder.get("pid")
            here = socket.gethostname()
            if holder_gone(holder):
                print(f"warning: {self.path} was left by process {pid} on {host}, which is "
                      f"gone; taking the folder over", file=sys.stderr)
                self.path.unlink(missing_ok=True)
                continue
            if host in (here, None):
                raise RunLocked(f"{self.path.parent} is in use by another run (process "
                                f"{pid} on this host, since {holder.get('started', '?')}); "
                                f"wait for it, or train into another --out")
            raise RunLocked(f"{self.path.parent} is in use by a run of process {pid} on host "
                            f"{host} (since {holder.get('started', '?')}), which cannot be "
                            f"checked from {here}; if that run is over, delete {self.path}")
        raise RunLocked(f"{self.path}: could not take the lock")

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if self.held and self._holder().get("pid") == os.getpid():
            self.path.unlink(missing_ok=True)
        self.held = False


__all__ = ["LOCK_FILE", "RunLock", "RunLocked", "holder_gone", "lock_holder"]
