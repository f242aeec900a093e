"""Sweeps of training runs on Ray: a grid of (skill, sampler, seed), one ``train()`` call each.

The driver (the process that calls :func:`run_sweep`) checks the grid as ``atr-train``
checks one run, then hands each trial to Ray as a task in a worker process of its own:
:func:`run_trial`, the same ``train(config, folder)`` call as ``atr-train --out folder``,
run in the driver's working directory (relative paths in the config and the default
domain resolve as they do for ``atr-train``) and writing ``DIR/<skill>/<sampler>/seed<S>/``
with exactly the files an ``atr-train`` run writes. The driver only schedules, retries
and reports:

* A trial whose worker or node dies, or that raises OSError or MemoryError, is run again,
  up to ``retries`` times. The new attempt resumes from the trial's own ``checkpoint.pt``
  (or starts over when the dead one wrote none), and a resumed run is bit for bit one that
  was never interrupted, so the trial's result is too. Other exceptions (a checkpoint that
  cannot be read, a bug) would recur identically: they fail the trial at once.
* With ``resume`` the trials that reached ``iterations`` are skipped and the others
  continue from their checkpoints (a sweep that was stopped, or given more iterations).
* Progress is read from the trial folders (the lock a running trial holds, the learning
  curve it writes): the driver needs no channel to its workers beyond the filesystem that
  ``DIR`` is on, which every node must share (:func:`run_trial` checks it).

Ray is imported here only, when a sweep runs; nothing else in atr_tamp imports it.

Beside the trial folders ``DIR`` holds the sweep's own files: ``sweep.json`` (the grid and
every trial's state, rewritten as they change), ``sweep_logs/<skill>.<sampler>.seed<S>.log``
(each trial's progress lines and, when it fails, its traceback), ``report.md`` and
``learning_curves.png`` (the learning curves, mean and standard deviation over seeds), and
with ``tensorboard`` the curves as TensorBoard scalars in ``tensorboard/``
(:mod:`atr_tamp.sweep_tensorboard`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import secrets
import signal
import socket
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from atr_tamp.files import atomic_write
from atr_tamp.runlock import LOCK_FILE, RunLock, holder_gone, lock_holder
from atr_tamp.sweep_report import (
    curve_tables,
    done_iterations,
    markdown_table,
    plot_groups,
    read_curve,
)
from atr_tamp.sweep_tensorboard import TensorBoardMirror, TensorBoardUnavailable, writer_class
from atr_tamp.train import (
    CHECKPOINT_FILE,
    CONFIG_FILE,
    RUN_FILES,
    SUMMARY_FILE,
    TrainConfig,
    changed_fields,
    clear_run,
    train,
)

#: The sweep's own files in its folder.
SWEEP_FILE = "sweep.json"
LOG_FOLDER = "sweep_logs"
REPORT_FILE = "report.md"
PLOT_FILE = "learning_curves.png"
#: Exceptions of a trial that need not recur: the trial is tried again.
RETRIED_ERRORS = (OSError, MemoryError)
#: Seconds between the driver's looks at the running trials' folders.
POLL_SECONDS = 2.0
#: Thread counts set in every trial's process: one, unless the sweep's environment sets them.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
#: A trial's states: not started yet, running, trained in this sweep, given up, trained
#: before, and running when the sweep was stopped.
STATES = ("waiting", "running", "finished", "failed", "done earlier", "interrupted")


class SweepError(ValueError):
    """A sweep that cannot run as asked: a bad grid, folder or cluster address, or no Ray."""


@dataclass(frozen=True)
class Trial:
    """One cell of the grid."""

    skill: str
    sampler: str
    seed: int

    @property
    def name(self) -> str:
        """Return ``skill/sampler/seedS``, the trial's name and folder below the sweep's."""
        return f"{self.skill}/{self.sampler}/seed{self.seed}"

    def folder(self, root: Path) -> Path:
        """Return the trial's run folder under the sweep folder ``root``."""
        return Path(root) / self.skill / self.sampler / f"seed{self.seed}"

    def log(self, root: Path) -> Path:
        """Return the trial's log file under the sweep folder ``root``."""
        return Path(root) / LOG_FOLDER / f"{self.skill}.{self.sampler}.seed{self.seed}.log"


@dataclass
class TrialState:
    """What the driver knows of one trial."""

    trial: Trial
    config: TrainConfig
    status: str = "waiting"
    """One of ``STATES``."""
    attempts: int = 0
    """Attempts started in this sweep."""
    latest: dict[str, Any] | None = None
    """The trial's last evaluation (a learning-curve row)."""
    error: str | None = None
    """Why the last attempt ended without a result."""
    host: str | None = None
    """Where the latest attempt ran."""
    resumed: bool = False
    """Whether the first attempt of this sweep continued from a checkpoint."""
    seconds: float = 0.0
    """Wall-clock seconds of this sweep's attempts."""
    stale_lock: dict[str, Any] | None = None
    """A lock the next attempt may take over: a dead attempt's (what its file records)."""
    submitted: float = 0.0
    """When the latest attempt was handed to Ray (``time.perf_counter``)."""

    def to_json(self) -> dict[str, Any]:
        """Return the state as plain data for ``sweep.json`` and ``--json``."""
        return {"trial": self.trial.name, "skill": self.trial.skill,
                "sampler": self.trial.sampler, "seed": self.trial.seed,
                "status": self.status, "attempts": self.attempts, "resumed": self.resumed,
                "latest": self.latest, "error": self.error, "host": self.host,
                "seconds": round(self.seconds, 1)}


@dataclass(frozen=True)
class TrialJob:
    """What a worker needs to run a trial: plain data, so that any node can take it."""

    config: dict[str, Any]
    folder: str
    cwd: str
    marker: str
    token: str
    log: str
    attempt: int
    stale_lock: dict[str, Any] | None = None


# ----------------------------------------------------------------------------- a trial


def _take_over(folder: Path, stale: dict[str, Any] | None, say: Callable[[str], None]) -> None:
    """Remove the folder's lock if it is exactly ``stale`` (left by a dead attempt)."""
    if stale and lock_holder(folder) == stale:
        say(f"taking over {folder / LOCK_FILE}, left by process {stale.get('pid')} on "
            f"{stale.get('host')}, whose attempt died")
        (folder / LOCK_FILE).unlink(missing_ok=True)


def run_trial(job: TrialJob) -> dict[str, Any]:
    """Run one trial in this process: the ``train()`` call of ``atr-train`` (see the module).

    Returns:
        The run's summary (``TrainResult.to_json``) with ``host`` and ``resumed`` (whether
        it continued from the folder's checkpoint).

    Raises:
        SweepError: If this process does not see the sweep's working directory or folder.
        ValueError, OSError, ...: Whatever ``train`` raises (written to the trial's log).
    """
    host = socket.gethostname()
    try:
        os.chdir(job.cwd)
    except OSError as error:
        raise SweepError(f"the sweep's working directory {job.cwd} is not on {host}: every "
                         f"node must see it at the same path") from error
    marker = Path(job.marker)
    try:
        token = json.loads(marker.read_text()).get("token")
    except (OSError, ValueError, AttributeError):
        token = None
    if token != job.token:
        raise SweepError(f"{marker} on {host} is not this sweep's: the sweep folder must be "
                         f"on a filesystem that every node shares, at the same path")
    folder, log = Path(job.folder), Path(job.log)
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("a") as stream:
        def progress(line: str) -> None:
            stream.write(line + "\n")
            stream.flush()

        resume = (folder / CHECKPOINT_FILE).is_file()
        progress(f"attempt {job.attempt} on {host} (process {os.getpid()}): "
                 + ("resuming from its checkpoint" if resume else "starting"))
        _take_over(folder, job.stale_lock, progress)
        try:
            # A run without a checkpoint starts over: the driver checked (or, with
            # --overwrite, cleared) the folder, so what it holds is a dead attempt's.
            result = train(TrainConfig.from_dict(job.config, job.folder), folder,
                           resume=resume, progress=progress, fresh=not resume,
                           overwrite=not resume)
        except BaseException:
            progress(traceback.format_exc().rstrip())
            raise
        progress(f"finished: {result.iterations} iterations")
    return {**result.to_json(), "host": host, "resumed": resume}


# ----------------------------------------------------------------------------- the grid


def _distinct(flag: str, values: Sequence[Any]) -> None:
    repeated = sorted({str(value) for value in values if list(values).count(value) > 1})
    if not values:
        raise SweepError(f"{flag}: give at least one")
    if repeated:
        raise SweepError(f"{flag}: {', '.join(repeated)} given more than once")


def _check_folder(state: TrialState, root: Path, resume: bool, overwrite: bool) -> None:
    """Check a trial's folder before the sweep starts; mark a finished one ``done earlier``."""
    folder = state.trial.folder(root)
    if folder.exists() and not folder.is_dir():
        raise SweepError(f"{folder} is a file, not a trial's folder; move it or give "
                         f"another --out")
    holder = lock_holder(folder)
    if holder is not None and not holder_gone(holder):
        if not resume or holder.get("host") in (socket.gethostname(), None):
            raise SweepError(f"{folder} is in use by another run (process "
                             f"{holder.get('pid')} on {holder.get('host')}); wait for it, "
                             f"or give another --out")
        state.stale_lock = holder  # another host's, left by the interrupted sweep
    held = [name for name in RUN_FILES if (folder / name).is_file()]
    if not held or overwrite:
        return
    if not resume:
        raise SweepError(f"{folder} holds an earlier run ({', '.join(held)}); continue the "
                         f"sweep with --resume, start over with --overwrite, or give "
                         f"another --out")
    if (folder / CONFIG_FILE).is_file():
        saved = TrainConfig.from_yaml(folder / CONFIG_FILE, saved=True)
        changed = changed_fields(saved, state.config)
        if changed:
            raise SweepError(f"{folder} was trained with other {', '.join(changed)}; resume "
                             f"with the same config, or give another --out")
    summary = folder / SUMMARY_FILE
    if summary.is_file():
        try:
            iterations = int(json.loads(summary.read_text())["iterations"])
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise SweepError(f"{summary}: not a run's summary ({error}); delete it to "
                             f"resume the run from its checkpoint") from error
        if iterations >= state.config.iterations:
            state.status = "done earlier"


def plan_sweep(base: TrainConfig, skills: Sequence[str], samplers: Sequence[str],
               seeds: Sequence[int], out: str | Path, resume: bool = False,
               overwrite: bool = False) -> list[TrialState]:
    """Return the grid's trials, checked, each with its config (``base`` with its cell).

    Raises:
        SweepError: If a value is repeated, ``out`` or a trial folder is a file, a folder
            is in use, holds another run (without ``resume`` or ``overwrite``) or, with
            ``resume``, a run of another config.
        ValueError: If a skill, sampler or the config is invalid (the message names it).
    """
    if resume and overwrite:
        raise SweepError("--resume continues the sweep in --out, --overwrite starts it "
                         "over: give one")
    for flag, values in (("--skills", skills), ("--samplers", samplers), ("--seeds", seeds)):
        _distinct(flag, values)
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise SweepError(f"--out {root} is a file, not a folder")
    states = []
    for skill in skills:
        for sampler in samplers:
            for seed in seeds:
                config = dataclasses.replace(base, skill=skill, sampler=sampler, seed=seed)
                config.validate()
                state = TrialState(Trial(skill, sampler, seed), config.resolved())
                _check_folder(state, root, resume, overwrite)
                states.append(state)
    return states


# ----------------------------------------------------------------------------- the driver


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as error:
        raise SweepError("atr-sweep runs its trials on Ray, which is not installed: "
                         "pip install 'atr-tamp[ray]'") from error
    return ray


def _check_reachable(address: str) -> None:
    """Fail at once when nothing answers at a cluster's address (Ray retries for minutes).

    ``auto`` is resolved as Ray resolves it (``RAY_ADDRESS``, else the cluster ``ray start``
    last started on this machine); where that part of Ray is not found, Ray's own checks
    are left to it.
    """
    target = address.removeprefix("ray://")
    if address == "auto":
        try:
            from ray._private.services import canonicalize_bootstrap_address_or_die
        except ImportError:
            return
        try:
            target = canonicalize_bootstrap_address_or_die(address)
        except ConnectionError as error:
            raise SweepError(f"--address auto: {error}") from error
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise SweepError(f"--address {address}: give auto, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=10).close()
    except (OSError, ValueError) as error:
        raise SweepError(f"--address {address}: no Ray cluster answers at {target} "
                         f"({error}); start one (ray start --head) or give its address"
                         ) from error


def _start_ray(ray: Any, address: str | None, cpus: int | None) -> None:
    """Start a local Ray (``address`` None) or join the cluster at ``address``."""
    quiet = {"log_to_driver": False, "logging_level": logging.ERROR}
    if address is not None:
        _check_reachable(address)
    try:
        if address is None:
            ray.init(address="local", num_cpus=cpus, include_dashboard=False, **quiet)
        else:
            ray.init(address=address, **quiet)
    except (ConnectionError, RuntimeError, TimeoutError, ValueError) as error:
        where = f"join the Ray cluster at --address {address}" if address else "start Ray"
        raise SweepError(f"could not {where}: {str(error).strip().splitlines()[0]}") from error


def _largest_node(ray: Any) -> float:
    """Return the most CPUs one live node of the cluster has."""
    return max((node["Resources"].get("CPU", 0.0) for node in ray.nodes() if node["Alive"]),
               default=0.0)


def _first_line(text: str) -> str:
    lines = str(text).strip().splitlines()
    return lines[0] if lines else ""


def _start_mirror(root: Path, states: list[TrialState]) -> TensorBoardMirror:
    """Start the TensorBoard mirror with every trial's curve so far."""
    mirror = TensorBoardMirror(root)
    for state in states:
        _mirror(mirror, state, root)
    return mirror


class _Driver:
    """The sweep's loop: submit the trials, watch their folders, retry, record."""

    def __init__(self, ray: Any, states: list[TrialState], root: Path, retries: int,
                 cpus_per_trial: float, say: Callable[[str], None],
                 mirror: TensorBoardMirror | None = None) -> None:
        self.ray, self.states, self.root = ray, states, root
        self.retries, self.say, self.mirror = retries, say, mirror
        self.token = secrets.token_hex(8)
        self.running: dict[Any, TrialState] = {}
        variables = {name: os.environ.get(name, "1") for name in THREAD_VARIABLES}
        self.task = ray.remote(num_cpus=cpus_per_trial, max_calls=1, max_retries=0,
                               runtime_env={"env_vars": variables})(run_trial)

    def record(self) -> None:
        """Write ``sweep.json``: the token the trials check, and every trial's state."""
        data = {"token": self.token, "trials": [state.to_json() for state in self.states]}
        text = json.dumps(data, indent=2) + "\n"
        atomic_write(self.root / SWEEP_FILE, lambda stream: stream.write(text.encode()))

    def announce(self, state: TrialState, event: str) -> None:
        """Say what happened to a trial, with the sweep's counts, and record it."""
        count = {name: sum(s.status == name for s in self.states) for name in STATES}
        done = count["finished"] + count["done earlier"]
        self.say(f"[{done}/{len(self.states)} finished, {count['running']} running, "
                 f"{count['failed']} failed] {state.trial.name}: {event}")
        self.record()

    def submit(self, state: TrialState) -> None:
        """Hand a trial's next attempt to Ray."""
        state.attempts += 1
        folder = state.trial.folder(self.root)
        job = TrialJob(state.config.to_dict(), str(folder), os.getcwd(),
                       str((self.root / SWEEP_FILE).resolve()), self.token,
                       str(state.trial.log(self.root)), state.attempts,
                       stale_lock=state.stale_lock)
        state.submitted = time.perf_counter()
        self.running[self.task.remote(job)] = state

    def settle(self, ref: Any) -> None:
        """Take a trial's ended attempt: finished, retried or failed."""
        state = self.running.pop(ref)
        state.seconds += time.perf_counter() - state.submitted
        exceptions = self.ray.exceptions
        try:
            summary = self.ray.get(ref)
        except exceptions.RayTaskError as error:
            cause = error.cause if isinstance(error.cause, BaseException) else error
            again = isinstance(cause, RETRIED_ERRORS)
            message = f"{type(cause).__name__}: {_first_line(str(cause))}"
        except exceptions.RayError as error:  # the worker, its node or its object was lost
            again, message = True, f"{type(error).__name__}: {_first_line(str(error))}"
        else:
            state.status, state.error, state.host = "finished", None, summary["host"]
            state.latest = _latest(state.trial.folder(self.root)) or state.latest
            _mirror(self.mirror, state, self.root)
            self.announce(state, f"finished{_shown(state.latest)}")
            return
        state.error = message
        if again and state.attempts <= self.retries:
            state.status = "waiting"
            state.stale_lock = lock_holder(state.trial.folder(self.root))
            self.announce(state, f"attempt {state.attempts} lost ({message}); trying again "
                                 f"from its checkpoint")
            self.submit(state)
        else:
            state.status = "failed"
            tries = f"{state.attempts} attempt{'s' if state.attempts > 1 else ''}"
            self.announce(state, f"FAILED after {tries}: {message} (log: "
                                 f"{state.trial.log(self.root)})")

    def watch(self) -> None:
        """Look at the running trials' folders: started, and new evaluations."""
        for state in self.running.values():
            folder = state.trial.folder(self.root)
            holder = lock_holder(folder)
            if state.status == "waiting" and holder and holder != state.stale_lock:
                state.status, state.host = "running", holder.get("host")
                self.announce(state, f"running on {state.host} (attempt {state.attempts})")
            latest = _latest(folder)
            seen = state.latest["iteration"] if state.latest else None
            if latest and latest["iteration"] != seen and state.status == "running":
                state.latest = latest
                _mirror(self.mirror, state, self.root)
                self.announce(state, f"evaluated{_shown(latest)}")

    def run(self) -> None:
        """Run every waiting trial to its end."""
        self.record()
        for state in self.states:
            if state.status == "waiting":
                folder = state.trial.folder(self.root)
                state.latest = _latest(folder)
                state.resumed = (folder / CHECKPOINT_FILE).is_file()
                self.submit(state)
        try:
            with _NotedInterrupts() as interrupts:
                while self.running:
                    ready, _ = self.ray.wait(list(self.running), num_returns=1,
                                             timeout=POLL_SECONDS)
                    for ref in ready:
                        self.settle(ref)
                    self.watch()
                    interrupts.check()
                interrupts.check()
        finally:
            for state in self.running.values():
                state.status = "interrupted"
            self.record()


class _NotedInterrupts:
    """Ctrl-C raised as KeyboardInterrupt and also noted, so that no library call loses it.

    A KeyboardInterrupt raised while Ray's wait is in C code may not reach the driver's
    loop (a sweep interrupted in CI once ran on to its end); the loop checks the note
    after each poll. Only the main thread can handle signals: elsewhere this does nothing.
    """

    def __init__(self) -> None:
        self.seen = False
        self._previous: Any = None

    def __enter__(self) -> _NotedInterrupts:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._note)
        return self

    def _note(self, signum: int, frame: Any) -> None:
        self.seen = True
        raise KeyboardInterrupt

    def check(self) -> None:
        """Raise KeyboardInterrupt if Ctrl-C came since the loop began."""
        if self.seen:
            raise KeyboardInterrupt

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _mirror(mirror: TensorBoardMirror | None, state: TrialState, root: Path) -> None:
    """Write a trial's new learning-curve rows to TensorBoard, when the sweep does."""
    if mirror is not None:
        mirror.sync(state.trial.name, read_curve(state.trial.folder(root)))


def _latest(folder: Path) -> dict[str, Any] | None:
    """Return a run folder's last learning-curve row (its last evaluation)."""
    rows = read_curve(folder)
    return rows[-1] if rows else None


def _shown(row: dict[str, Any] | None) -> str:
    if not row:
        return ""
    rates = ", ".join(f"{label} {row[key]:.2f}" for key, label in
                      (("problem_success", "problems"), ("sampled_success", "sampled"),
                       ("wide_success", "wide"))
                      if row.get(key) == row.get(key) and row.get(key) is not None)
    return f" (at iteration {int(row['iteration'])}: {rates or 'no rates'})"


@dataclass
class SweepResult:
    """A sweep's end: every trial's state and the report's files."""

    states: list[TrialState]
    out: Path
    report: Path
    plot: Path | None

    @property
    def failed(self) -> list[TrialState]:
        """Return the trials that failed after their retries."""
        return [state for state in self.states if state.status == "failed"]

    def to_json(self) -> dict[str, Any]:
        """Return the result as plain data (``atr-sweep --json``)."""
        return {"out": str(self.out), "trials": [state.to_json() for state in self.states],
                "failed": [state.trial.name for state in self.failed],
                "report": str(self.report), "plot": str(self.plot) if self.plot else None}


def run_sweep(states: list[TrialState], out: str | Path, *, address: str | None = None,
              cpus: int | None = None, cpus_per_trial: float | None = None, retries: int = 2,
              overwrite: bool = False, tensorboard: bool = False,
              say: Callable[[str], None] = print) -> SweepResult:
    """Run the trials of :func:`plan_sweep` on Ray and write the report (see the module).

    Args:
        states: The planned trials; those ``done earlier`` are reported, not run.
        out: The sweep folder (the trials' folders are below it).
        address: A Ray cluster to join (``auto``, ``HOST:PORT``, ``ray://HOST:PORT``);
            None starts a local Ray on this machine.
        cpus: The CPUs a local Ray offers (None: all of this machine's).
        cpus_per_trial: CPUs each trial reserves; None gives one per process a run uses
            (``1 + collect_workers``).
        retries: Attempts after the first for a trial whose worker dies.
        overwrite: Start every trial over, deleting an earlier run's files in its folder.
        tensorboard: Mirror every trial's learning curve into ``out/tensorboard``
            (:mod:`atr_tamp.sweep_tensorboard`).
        say: Where the progress lines go.

    Raises:
        SweepError: If Ray is missing, cannot start or join ``address``, no node can
            hold a trial, or ``tensorboard`` is asked for without its package;
            ``RunLocked`` if another sweep holds ``out``.
    """
    if tensorboard:
        try:
            writer_class()
        except TensorBoardUnavailable as error:
            raise SweepError(str(error)) from error
    ray = _import_ray()
    root = Path(out)
    per_trial = cpus_per_trial or float(1 + max(state.config.collect_workers
                                                 for state in states))
    if address is None and cpus is not None and per_trial > cpus:
        raise SweepError(f"--cpus-per-trial {per_trial:g} is more than the {cpus} CPUs of "
                         f"--cpus: no trial could start")
    with RunLock(root):
        if overwrite:
            for state in states:
                clear_run(state.trial.folder(root))
        mirror = _start_mirror(root, states) if tensorboard else None
        try:
            if any(state.status == "waiting" for state in states):
                _start_ray(ray, address, cpus)
                try:
                    if _largest_node(ray) < per_trial:
                        raise SweepError(f"--cpus-per-trial {per_trial:g}: no node of the "
                                         f"Ray cluster has that many CPUs")
                    _Driver(ray, states, root, retries, per_trial, say, mirror).run()
                finally:
                    ray.shutdown()
        finally:
            if mirror is not None:
                mirror.close()
        report, plot = write_report(states, root)
    return SweepResult(states, root, report, plot)


# ----------------------------------------------------------------------------- comparing

#: What may differ between two runs of one config and seed: wall-clock time and the folder.
CLOCK_KEYS = frozenset({"seconds", "timings", "out_dir"})


def _same(a: Any, b: Any) -> bool:
    """Return whether two checkpoint values are equal, bit for bit (NaN equal to NaN)."""
    import numpy as np
    import torch

    if isinstance(a, torch.Tensor) or isinstance(b, torch.Tensor):
        return (isinstance(a, torch.Tensor) and isinstance(b, torch.Tensor)
                and a.dtype == b.dtype and a.shape == b.shape
                and bool(torch.equal(a, b) or torch.equal(a.isnan(), b.isnan())
                         and torch.equal(a.nan_to_num(), b.nan_to_num())))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (np.asarray(a).dtype == np.asarray(b).dtype
                and np.array_equal(a, b, equal_nan=np.asarray(a).dtype.kind in "fc"))
    if isinstance(a, dict) and isinstance(b, dict):
        keys = set(a) - CLOCK_KEYS
        return keys == set(b) - CLOCK_KEYS and all(_same(a[key], b[key]) for key in keys)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True
    return type(a) is type(b) and a == b


def run_differences(first: str | Path, second: str | Path) -> list[str]:
    """Return how two run folders differ, beyond wall-clock time and their paths.

    Compared: the files each holds (the lock aside), ``config.yaml``, ``learning_curve.csv``
    and ``.png`` (byte for byte; the curve's ``seconds`` column aside), ``checkpoint.pt``
    and ``policy.pt`` (every tensor and value, bit for bit) and ``summary.json`` (all but
    ``timings`` and ``out_dir``). An empty list: the same run.
    """
    from atr_tamp.checkpoints import load_checkpoint
    from atr_tamp.sweep_report import read_curve
    from atr_tamp.train import CURVE_CSV, CURVE_PNG, POLICY_FILE

    first, second = Path(first), Path(second)
    names = [sorted(p.name for p in folder.iterdir() if p.name != LOCK_FILE)
             for folder in (first, second)]
    if names[0] != names[1]:
        return [f"files: {', '.join(names[0])} against {', '.join(names[1])}"]
    loaders: dict[str, Callable[[Path], Any]] = {
        CONFIG_FILE: lambda path: path.read_bytes(), CURVE_PNG: lambda path: path.read_bytes(),
        CURVE_CSV: read_curve, SUMMARY_FILE: lambda path: json.loads(path.read_text()),
        CHECKPOINT_FILE: load_checkpoint, POLICY_FILE: load_checkpoint}
    differences = []
    for name, load in loaders.items():
        if name not in names[0]:
            continue
        here, there = (first / name, second / name) if name != CURVE_CSV else (first, second)
        if not _same(load(here), load(there)):
            differences.append(name)
    return differences


# ----------------------------------------------------------------------------- the report

TRIAL_HEADER = ["Trial", "Status", "Attempts", "Iterations", "Problems", "Sampled",
                "Minutes", "Note"]


def trial_rows(states: Sequence[TrialState], root: Path) -> list[list[str]]:
    """Return the report's row of each trial: its state and its run's final rates."""
    rows = []
    for state in states:
        folder = state.trial.folder(root)
        summary = folder / SUMMARY_FILE
        done = json.loads(summary.read_text()) if summary.is_file() else {}
        latest = _latest(folder) or {}
        rates = ["–" if done.get(key) is None else f"{done[key]:.2f}"
                 for key in ("problem_success", "sampled_success")]
        minutes = f"{latest['seconds'] / 60:.1f}" if latest.get("seconds") else "–"
        note = state.error or ("resumed from its checkpoint" if state.resumed else "")
        if state.status == "failed":
            note = f"{note} (log: {state.trial.log(root)})"
        rows.append([state.trial.name, state.status, str(state.attempts),
                     str(done.get("iterations", done_iterations(folder))), *rates, minutes,
                     note])
    return rows


def write_report(states: Sequence[TrialState], root: Path) -> tuple[Path, Path | None]:
    """Write ``report.md`` (trials, then curves over seeds) and ``learning_curves.png``.

    Returns:
        The report's path, and the plot's (None when no trial finished).
    """
    groups: dict[tuple[str, str], list[Path]] = {}
    for state in states:
        if state.status in ("finished", "done earlier"):
            groups.setdefault((state.trial.skill, state.trial.sampler), []).append(
                state.trial.folder(root))
    plot = plot_groups(groups, root / PLOT_FILE) if groups else None
    lines = ["# Sweep report", "", *markdown_table(TRIAL_HEADER, trial_rows(states, root)), ""]
    if groups:
        lines += ["## Learning curves (mean ± std over seeds, finished trials)", "",
                  f"![learning curves]({PLOT_FILE})", "", *curve_tables(groups), ""]
    text = "\n".join(lines).rstrip("\n") + "\n"
    path = atomic_write(root / REPORT_FILE, lambda stream: stream.write(text.encode()))
    return path, plot


__all__ = ["LOG_FOLDER", "PLOT_FILE", "REPORT_FILE", "SWEEP_FILE", "SweepError",
           "SweepResult", "Trial", "TrialJob", "TrialState", "plan_sweep", "run_sweep",
           "run_differences", "run_trial", "trial_rows", "write_report"]
