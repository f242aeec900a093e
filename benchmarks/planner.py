"""Benchmark the built-in planner against Fast Downward and pyperplan, in one run.

Run it from anywhere (paths are resolved against the repository)::

    python benchmarks/planner.py [--quick] [--repeat N] [--out docs/benchmarks.md]

It measures, in the same run, so that ratios compare figures taken on the same (shared,
noisy) machine at the same time:

1. every tabletop problem (``problems/*.pddl``, ``problems/single_step/*/*.pddl``) and every
   IPC instance listed in ``pddl-benchmarks/optimal_lengths.json``, with

   * the built-in planner in-process: ``atr_tamp.pddl.load`` (domain parse included) and
     ``atr_tamp.planner.plan`` (grounding + A* with LM-cut), its cost and expanded states;
   * Fast Downward ``astar(lmcut())`` through ``atr_tamp.fast_downward.solve_files``: the
     whole process's wall time and its own search time (the tabletop domain's axioms make
     the backend fall back to ``astar(blind())``);
   * pyperplan ``-H lmcut -s astar`` as a subprocess: its wall time and the search time
     from its log, where it can parse the domain;

2. scaling on seeded, generated tabletop problems with 3 to 15 objects: the built-in
   planner's planning time (grounding and search apart) against Fast Downward's
   whole-process time.

Each figure is the median of ``--repeat`` runs, interleaved across the planners; a run that
takes over 5 s is not repeated. The results are printed, and the Markdown section between
``<!-- planner-benchmark:start -->`` and ``<!-- planner-benchmark:end -->`` of ``--out`` is
written or replaced, with the targets and a pass/fail mark per row.

Exit status: 1 when a plan cost disagrees (with the known optimum, or between the built-in
planner and Fast Downward), when the built-in planner does not solve a task, or when a
baseline fails or calls a solvable task unsolvable; else 0. A baseline's time-out leaves a
cost unchecked (marked ``?``), and missed speed targets are reported, not turned into a
failing exit status.
"""

from __future__ import annotations

import argparse
import gc
import json
import multiprocessing
import multiprocessing.connection
import os
import platform
import random
import re
import shlex
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, fields, replace
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Protocol, TypeVar

from _markdown import write_section

from atr_tamp import fast_downward, pddl, planner
from atr_tamp.grounding import StripsTask, ground
from atr_tamp.scene_graph import SceneGraph, to_pddl_problem
from atr_tamp.vocabulary import FIXED_TYPES, RELATIONS

REPO = Path(__file__).resolve().parents[1]
TABLETOP_DOMAIN = REPO / "domains" / "tabletop.pddl"
PROBLEMS = REPO / "problems"

START_MARKER = "<!-- planner-benchmark:start -->"
END_MARKER = "<!-- planner-benchmark:end -->"

#: A run that takes longer than this (seconds) is taken once instead of ``--repeat`` times.
SLOW_SECONDS = 5.0
#: Target: every tabletop problem planned in-process (ground + search) under this (seconds).
TABLETOP_PLAN_TARGET = 0.010
#: Target: pyperplan's whole process takes at least this many times our load + plan.
PYPERPLAN_FACTOR_TARGET = 10.0
#: Target: our load + plan takes at most this many times Fast Downward's whole process.
FAST_DOWNWARD_FACTOR_TARGET = 3.0

SCALING_SIZES = (3, 6, 9, 12, 15)
QUICK_SCALING_SIZES = (3, 6)
PROBLEMS_PER_SIZE = 5
#: Relative frequency of each movable type in generated scenes.
MOVABLE_WEIGHTS = {"container": 1, "hook": 1, "box": 3, "can": 3}
#: Predicates a generated goal may use.
GOAL_PREDICATES = (*RELATIONS, "inworkspace")

PASS, FAIL, UNKNOWN = "pass", "**FAIL**", "?"
#: The suite of the instances with the optimal tracks' features (costs, ADL, syntax).
FEATURES = "ipc-features"
#: Target: ``atr-plan --symbolic`` on a tabletop problem takes at most this many times
#: Fast Downward's whole process (both whole processes, timed alternately).
TABLETOP_PROCESS_TARGET = 1.0
#: Target: the compiled LM-cut evaluates a state at least this many times faster than the
#: Python implementation (the planner's LM-cut before the compiled core).
LMCUT_SPEEDUP_TARGET = 5.0
#: Rounds per tabletop problem at least (each takes well under a second, and the tabletop
#: target compares two whole processes within a tenth of a second of each other).
TABLETOP_REPEATS = 9
#: States per instance on which LM-cut is timed (a seeded random walk).
LMCUT_STATES = 200

Atom = tuple[str, ...]


# -- one run of each planner --------------------------------------------------------------------


def _timing(default: float | None = 0.0) -> Any:
    """Declare a dataclass field that holds a time in seconds, aggregated by its median."""
    return field(default=default, metadata={"timing": True})


@dataclass
class OursRun:
    """One in-process run of the built-in planner (times in seconds)."""

    status: str
    cost: float | None = None
    expanded: int = 0
    load: float = _timing()
    """``atr_tamp.pddl.load``, domain parse included; 0 for a problem built in memory."""
    ground: float = _timing()
    search: float = _timing()
    plan: float = _timing()
    """``atr_tamp.planner.plan``: grounding and search."""
    repeats: int = 1
    steps: tuple[tuple[str, ...], ...] = ()
    """The plan found."""

    @property
    def total(self) -> float:
        """Return load + plan time."""
        return self.load + self.plan

    @property
    def elapsed(self) -> float:
        """Return the wall time this run took."""
        return self.total


@dataclass
class FastDownwardRun:
    """One Fast Downward process (times in seconds)."""

    status: str
    cost: float | None = None
    config: str = ""
    whole: float = _timing()
    """Wall time of the whole process: driver, translator and search."""
    search: float = _timing()
    """Fast Downward's own search time, from its log."""
    note: str = ""
    repeats: int = 1

    @property
    def elapsed(self) -> float:
        """Return the wall time this run took."""
        return self.whole


@dataclass
class PyperplanRun:
    """One pyperplan process (times in seconds).

    ``status`` is ``"solved"``, ``"unsolvable"``, ``"timeout"`` (then ``whole`` is the time
    limit, a lower bound) or ``"n/a"`` (pyperplan failed, e.g. on an unsupported domain;
    ``note`` says why).
    """

    status: str
    cost: float | None = None
    whole: float = _timing()
    search: float | None = _timing(None)
    """pyperplan's search time from its log, None when it logged none."""
    note: str = ""
    repeats: int = 1

    @property
    def elapsed(self) -> float:
        """Return the wall time this run took."""
        return self.whole


@dataclass
class OursProcessRun:
    """One ``atr-plan --symbolic --json`` process (times in seconds)."""

    status: str
    cost: float | None = None
    whole: float = _timing()
    """Wall time of the whole process: Python's start, imports, reading, planning."""
    note: str = ""
    repeats: int = 1

    @property
    def elapsed(self) -> float:
        """Return the wall time this run took."""
        return self.whole


class _Run(Protocol):
    status: str
    cost: float | None

    @property
    def elapsed(self) -> float: ...


R = TypeVar("R", OursRun, FastDownwardRun, PyperplanRun, OursProcessRun)


def run_ours_file(domain_path: Path, problem_path: Path, time_limit: float | None) -> OursRun:
    """Load a domain and problem file and plan them in-process."""
    gc.collect()
    start = time.perf_counter()
    domain, problem = pddl.load(domain_path, problem_path)
    loaded = time.perf_counter() - start
    return run_ours(domain, problem, time_limit, load_seconds=loaded)


def run_ours(
    domain: pddl.Domain,
    problem: pddl.Problem,
    time_limit: float | None,
    load_seconds: float = 0.0,
) -> OursRun:
    """Plan an already loaded problem with ``planner.plan`` (optimal A* with LM-cut)."""
    gc.collect()  # so that a collection of earlier garbage does not land inside the timing
    result = planner.plan(domain, problem, time_limit=time_limit)
    return OursRun(
        status=result.status,
        cost=result.cost,
        expanded=result.expanded,
        load=load_seconds,
        ground=result.timings.get("ground", 0.0),
        search=result.timings.get("search", 0.0),
        plan=result.seconds,
        steps=tuple(result.plan or ()),
    )


#: What the ``atr-plan`` console script runs (``pyproject.toml``), as a command line.
ATR_PLAN = [sys.executable, "-c", "import sys; from atr_tamp.guard import plan; sys.exit(plan())"]


def run_ours_process(domain_path: Path | None, problem_path: Path,
                     time_limit: float | None) -> OursProcessRun:
    """Run ``atr-plan --symbolic PROBLEM [--domain DOMAIN] --json`` as a process.

    Without ``domain_path`` the command reads the tabletop domain as a user's does (the
    default domain, extended by installed skill plugins).
    """
    command = [*ATR_PLAN, "--symbolic", str(problem_path), "--json"]
    if domain_path is not None:
        command += ["--domain", str(domain_path)]
    if time_limit is not None:
        command += ["--timeout", str(time_limit)]
    # As installed: Python keeps the bytecode of the modules it imports (a run with
    # PYTHONDONTWRITEBYTECODE would compile every module of atr_tamp each time).
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, cwd=REPO,
                          env={**env, "PYTHONPATH": str(REPO)})
    whole = time.perf_counter() - start
    try:
        report = json.loads(done.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return OursProcessRun(status="error", whole=whole,
                              note=(done.stderr.strip().splitlines() or [""])[-1])
    return OursProcessRun(status=report["status"], cost=report["cost"], whole=whole)


def run_fast_downward(
    domain_path: Path, problem_path: Path, search: str, time_limit: float | None
) -> FastDownwardRun:
    """Run Fast Downward once; ``config`` tells which search configuration actually ran.

    The call runs in a forked child that leads its own process group, and the time limit
    is enforced by killing that group: ``solve_files``' own limit stops only the driver
    and leaves the search process running, which would slow down every later measurement
    on the machine.
    """
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(target=_fast_downward_child,
                            args=(domain_path, problem_path, search, sender), daemon=True)
    start = time.perf_counter()
    child.start()
    sender.close()
    try:
        if receiver.poll(time_limit):
            return receiver.recv()
        return FastDownwardRun(status="timeout", config=search,
                               whole=time.perf_counter() - start)
    except EOFError:
        return FastDownwardRun(status="error", note=f"child exited with {child.exitcode}")
    finally:
        receiver.close()
        try:
            os.killpg(child.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass  # the group has already exited (or was never made)
        if child.is_alive():
            child.kill()
        child.join()


def _fast_downward_child(domain_path: Path, problem_path: Path, search: str,
                         sender: multiprocessing.connection.Connection) -> None:
    """Run ``solve_files`` as the leader of a new process group and send back the run."""
    os.setsid()
    try:
        result = fast_downward.solve_files(domain_path, problem_path, search=search)
        run = FastDownwardRun(
            status=result.status,
            cost=result.cost,
            config=result.planner.removeprefix("fast-downward "),
            whole=result.seconds,
            search=result.timings.get("search", 0.0),
        )
    except RuntimeError as error:
        run = FastDownwardRun(status="error", note=str(error).splitlines()[0])
    sender.send(run)
    sender.close()


_FLOAT = r"([0-9.]+(?:[eE][-+]?[0-9]+)?)"


def run_pyperplan(domain_path: Path, problem_path: Path, timeout: float) -> PyperplanRun:
    """Run ``pyperplan -H lmcut -s astar`` as a subprocess and read its log."""
    with tempfile.TemporaryDirectory(prefix="atr-bench-pyperplan-") as work:
        # pyperplan writes PROBLEM.soln beside the problem: copy the files so the benchmark
        # folders (read-only, or shared with others) stay untouched.
        domain = Path(shutil.copy(domain_path, Path(work) / "domain.pddl"))
        problem = Path(shutil.copy(problem_path, Path(work) / problem_path.name))
        command = [sys.executable, "-m", "pyperplan", "-H", "lmcut", "-s", "astar",
                   str(domain), str(problem)]
        start = time.perf_counter()
        try:
            done = subprocess.run(command, cwd=work, capture_output=True, text=True,
                                  timeout=timeout)
        except subprocess.TimeoutExpired:
            return PyperplanRun(status="timeout", whole=timeout)
        whole = time.perf_counter() - start
    log = done.stdout + done.stderr
    search = re.findall(r"Search time: " + _FLOAT, log)
    length = re.findall(r"Plan length: ([0-9]+)", log)
    if done.returncode != 0:
        lines = [line.strip() for line in log.splitlines() if line.strip()]
        return PyperplanRun(status="n/a", whole=whole, note=lines[-1] if lines else "")
    if not length:
        return PyperplanRun(status="unsolvable", whole=whole,
                            search=float(search[-1]) if search else None)
    return PyperplanRun(status="solved", cost=float(length[-1]), whole=whole,
                        search=float(search[-1]) if search else None)


def _median_run(runs: Sequence[R]) -> R:
    """Return the first run with each timing field replaced by its median over ``runs``.

    A run whose cost differs from the first one's (the planners are deterministic, so this
    would be a bug) turns the status into ``"unstable"``.
    """
    first = runs[0]
    medians = {}
    for f in fields(first):
        values = [getattr(run, f.name) for run in runs]
        if f.metadata.get("timing") and None not in values:
            medians[f.name] = statistics.median(values)
    status = first.status
    if any(run.cost != first.cost or run.status != first.status for run in runs):
        status = "unstable"
    return replace(first, status=status, repeats=len(runs), **medians)


def measure_interleaved(
    measures: dict[str, Callable[[], _Run]], repeats: int
) -> dict[str, _Run]:
    """Run each measure ``repeats`` times, round-robin, and return the median run of each.

    Interleaving spreads a slow phase of a shared machine over all planners instead of
    one, and the order alternates (A B, then B A) so that neither always runs first. A
    measure is not repeated when its first run was unsuccessful or took over
    ``SLOW_SECONDS``.
    """
    runs: dict[str, list[_Run]] = {name: [] for name in measures}
    for index in range(repeats):
        names = list(measures) if index % 2 == 0 else list(reversed(measures))
        for name in names:
            measure = measures[name]
            if index > 0:
                first = runs[name][0]
                if first.status != "solved" or first.elapsed > SLOW_SECONDS:
                    continue
            runs[name].append(measure())
    return {name: _median_run(done) for name, done in runs.items()}


# -- benchmark instances ------------------------------------------------------------------------


@dataclass(frozen=True)
class Instance:
    """A problem file with its domain, and its optimal plan length where it is known."""

    suite: str
    """``"tabletop"``, ``"ipc-features"`` or the IPC domain's folder name."""
    name: str
    domain: Path
    problem: Path
    optimal: int | None = None


def find_ipc_dir(explicit: Path | None) -> Path | None:
    """Return the folder of the IPC instances (with ``optimal_lengths.json``), if any."""
    candidates = [explicit] if explicit else [REPO.parent / "shared" / "pddl-benchmarks",
                                              REPO / "shared" / "pddl-benchmarks"]
    for candidate in candidates:
        if candidate is not None and (candidate / "optimal_lengths.json").is_file():
            return candidate
    return None


def tabletop_instances(quick: bool) -> list[Instance]:
    """Return the sequential problems and, unless ``quick``, the single-step ones."""
    paths = sorted(PROBLEMS.glob("*.pddl"))
    if not quick:
        paths += sorted(PROBLEMS.glob("single_step/*/*.pddl"))
    return [
        Instance("tabletop", path.relative_to(PROBLEMS).with_suffix("").as_posix(),
                 TABLETOP_DOMAIN, path)
        for path in paths
    ]


def feature_instances(ipc_dir: Path) -> list[Instance]:
    """Return the ``ipc-features`` instances with their optimal costs (all of them)."""
    folder = ipc_dir / "ipc-features"
    if not (folder / "optimal_costs.json").is_file():
        return []
    costs: dict[str, int] = json.loads((folder / "optimal_costs.json").read_text())
    instances = []
    for relative in sorted(costs):
        problem = folder / relative
        domain = problem.parent / "domain.pddl"
        if not domain.is_file():
            domain = problem.parent / f"{problem.stem}-domain.pddl"
        instances.append(Instance(FEATURES, "ipc-features/" + Path(relative).with_suffix("")
                                  .as_posix(), domain, problem, costs[relative]))
    return instances


def ipc_instances(ipc_dir: Path, quick: bool) -> list[Instance]:
    """Return the instances of ``optimal_lengths.json``; with ``quick``, two small per domain.

    "Small" is by optimal length, then by name.
    """
    lengths: dict[str, int] = json.loads((ipc_dir / "optimal_lengths.json").read_text())
    by_domain: dict[str, list[tuple[int, str]]] = defaultdict(list)
    for relative, length in lengths.items():
        by_domain[relative.split("/")[0]].append((length, relative))
    chosen = sorted(lengths)
    if quick:
        chosen = sorted(rel for items in by_domain.values() for _, rel in sorted(items)[:2])
    instances = []
    for relative in chosen:
        problem = ipc_dir / relative
        instances.append(Instance(relative.split("/")[0], Path(relative).with_suffix("")
                                  .as_posix(), problem.parent / "domain.pddl", problem,
                                  lengths[relative]))
    return instances


# -- rows and targets ---------------------------------------------------------------------------


def _ratio(numerator: float | None, denominator: float | None) -> float | None:
    """Return numerator / denominator, or None when either is missing or zero."""
    if numerator is None or denominator is None or numerator <= 0 or denominator <= 0:
        return None
    return numerator / denominator


def _disagreements(
    ours: OursRun, fd: FastDownwardRun, optimal: int | None = None
) -> list[str]:
    """Return what is wrong with our and Fast Downward's outcomes on a solvable task."""
    problems = []
    if ours.status != "solved":
        problems.append(f"ours: {ours.status}")
    if fd.status not in ("solved", "timeout"):
        problems.append(f"Fast Downward: {fd.status} {fd.note}".rstrip())
    for who, run in (("ours", ours), ("Fast Downward", fd)):
        if optimal is not None and run.status == "solved" and run.cost != optimal:
            problems.append(f"{who} cost {run.cost:g} != optimal {optimal}")
    if ours.status == "solved" and fd.status == "solved" and ours.cost != fd.cost:
        problems.append(f"ours cost {ours.cost:g} != Fast Downward {fd.cost:g}")
    return problems


def _agreement(problems: Sequence[str], checked: bool) -> str:
    """Return the mark of a cost check: FAIL on a problem, UNKNOWN when nothing to compare."""
    return FAIL if problems else PASS if checked else UNKNOWN


@dataclass
class InstanceRow:
    """The measurements of one problem file by the three planners."""

    instance: Instance
    ours: OursRun
    fd: FastDownwardRun
    pyperplan: PyperplanRun
    process: OursProcessRun = field(default_factory=lambda: OursProcessRun("n/a"))
    """The same task as an ``atr-plan --symbolic`` process, timed alternately with FD."""
    validated: float | None = None
    """Our plan's cost as unified-planning's validator computes it (ipc-features), or None."""

    @property
    def process_ratio(self) -> float | None:
        """Return our whole process's time over Fast Downward's."""
        if self.process.status != "solved" or self.fd.status != "solved":
            return None
        return _ratio(self.process.whole, self.fd.whole)

    @property
    def fd_ratio(self) -> float | None:
        """Return our load + plan time over Fast Downward's whole-process time."""
        return _ratio(self.ours.total, self.fd.whole) if self._both_solved(self.fd) else None

    @property
    def pyperplan_ratio(self) -> float | None:
        """Return pyperplan's whole-process time over our load + plan time.

        With a pyperplan time-out this is a lower bound.
        """
        if self.ours.status != "solved" or self.pyperplan.status not in ("solved", "timeout"):
            return None
        return _ratio(self.pyperplan.whole, self.ours.total)

    @property
    def fd_search_ratio(self) -> float | None:
        """Return our search time over Fast Downward's own search time."""
        return _ratio(self.ours.search, self.fd.search) if self._both_solved(self.fd) else None

    @property
    def pyperplan_search_ratio(self) -> float | None:
        """Return pyperplan's search time over ours."""
        if not self._both_solved(self.pyperplan):
            return None
        return _ratio(self.pyperplan.search, self.ours.search)

    def _both_solved(self, other: FastDownwardRun | PyperplanRun) -> bool:
        return self.ours.status == "solved" and other.status == "solved"

    def mismatches(self) -> list[str]:
        """Return every disagreement about the plan cost, or a failure to solve.

        A baseline's time-out is not one: it leaves the cost unchecked (see ``checked``).
        """
        problems = _disagreements(self.ours, self.fd, self.instance.optimal)
        optimal = self.instance.optimal
        if self.process.status not in ("solved", "n/a"):
            problems.append(f"atr-plan: {self.process.status} {self.process.note}".rstrip())
        elif self.process.status == "solved" and self.process.cost != self.ours.cost:
            problems.append(f"atr-plan cost {self.process.cost:g} != {self.ours.cost:g}")
        if self.instance.suite == FEATURES and self.ours.status == "solved" and \
                self.validated != self.ours.cost:
            problems.append(f"unified-planning validates cost {self.validated}, not "
                            f"{self.ours.cost:g}")
        if self.pyperplan.status in ("unstable", "unsolvable") and self.ours.status == "solved":
            problems.append(f"pyperplan: {self.pyperplan.status}")
        if (optimal is not None and self.pyperplan.status == "solved"
                and self.pyperplan.cost != optimal):
            problems.append(f"pyperplan cost {self.pyperplan.cost:g} != optimal {optimal}")
        return problems

    @property
    def checked(self) -> bool:
        """Return whether our cost was checked against the optimum or Fast Downward's."""
        return self.instance.optimal is not None or self.fd.status == "solved"

    def marks(self) -> dict[str, str]:
        """Return this row's pass/fail mark against each target that applies to it."""
        marks = {"optimal": _agreement(self.mismatches(), self.checked)}
        factor = self.process_ratio
        marks["process"] = UNKNOWN if factor is None else PASS if factor <= _bound(self) else FAIL
        if self.instance.suite == "tabletop":
            fast = self.ours.status == "solved" and self.ours.plan < TABLETOP_PLAN_TARGET
            marks["10 ms"] = PASS if fast else FAIL
            return marks
        factor = self.pyperplan_ratio
        if factor is None:
            marks["pyperplan"] = UNKNOWN
        elif factor >= PYPERPLAN_FACTOR_TARGET:
            marks["pyperplan"] = PASS
        else:
            # A pyperplan time-out only bounds the factor from below.
            marks["pyperplan"] = UNKNOWN if self.pyperplan.status == "timeout" else FAIL
        factor = self.fd_ratio
        if factor is None:
            marks["fd"] = UNKNOWN
        else:
            marks["fd"] = PASS if factor <= FAST_DOWNWARD_FACTOR_TARGET else FAIL
        return marks


def measure_instance(
    instance: Instance, repeats: int, time_limit: float | None, pyperplan_timeout: float,
    fd_configs: dict[Path, str],
) -> InstanceRow:
    """Measure one problem file with all three planners.

    ``fd_configs`` remembers, per domain file, which Fast Downward configuration ran, so
    that the LM-cut attempt the tabletop domain's axioms reject is made only once.
    """
    fd_search = fd_configs.get(instance.domain, fast_downward.DEFAULT_SEARCH)
    # The tabletop command reads its default domain, as a user's does.
    command_domain = None if instance.suite == "tabletop" else instance.domain
    results = measure_interleaved({
        "ours": lambda: run_ours_file(instance.domain, instance.problem, time_limit),
        "process": lambda: run_ours_process(command_domain, instance.problem, time_limit),
        "fd": lambda: run_fast_downward(instance.domain, instance.problem, fd_search,
                                        time_limit),
        "pyperplan": (lambda: run_pyperplan(instance.domain, instance.problem,
                                            pyperplan_timeout)) if instance.suite != FEATURES
        else lambda: PyperplanRun(status="n/a", note="not run: pyperplan reads neither "
                                  "action costs nor these domains' ADL and syntax"),
    }, repeats)
    fd = results["fd"]
    if fd.config:
        fd_configs[instance.domain] = fd.config
    row = InstanceRow(instance, results["ours"], fd, results["pyperplan"], results["process"])
    if instance.suite == FEATURES and row.ours.status == "solved":
        row.validated = validated_cost(instance, row.ours.steps)
    return row


def validated_cost(instance: Instance, steps: Sequence[Sequence[str]]) -> float | None:
    """Return the cost of a plan as unified-planning's validator finds it, None if invalid.

    The validator is the tests' (``tests/validation.py``: unified-planning's
    ``SequentialPlanValidator``, which applies conditional effects and sums action costs).
    """
    sys.path.insert(0, str(REPO / "tests"))
    from validation import validated_cost as validate

    return validate(instance.domain, instance.problem, steps)


# -- LM-cut per state ---------------------------------------------------------------------------


@dataclass
class LmcutRow:
    """The time of one LM-cut evaluation on an instance's states, by each implementation."""

    instance: Instance
    states: int
    python: float
    """Seconds per state of the Python code (the planner's LM-cut before the compiled core)."""
    compiled: float | None
    """Seconds per state of the compiled core (None when it is not available)."""
    same: bool
    """Whether the two gave the same value on every state."""

    @property
    def speedup(self) -> float | None:
        """Return the Python time over the compiled one."""
        return _ratio(self.python, self.compiled)


def walk_states(task: StripsTask, count: int, seed: int) -> list[int]:
    """Return ``count`` states of a seeded random walk from the initial state."""
    rng = random.Random(seed)
    states, state = [], task.init
    while len(states) < count:
        states.append(state)
        children = [child for _, child in task.successors(state)]
        state = rng.choice(children) if children else task.init
    return states


def measure_lmcut(instance: Instance, repeats: int) -> LmcutRow:
    """Time LM-cut per state, Python and compiled alternately, on a walk's states."""
    from atr_tamp import heuristics

    task = ground(*pddl.load(instance.domain, instance.problem))
    states = walk_states(task, LMCUT_STATES, seed=0)
    python = heuristics.lmcut_heuristic(task, compiled=False)
    core = heuristics.lmcut_heuristic(task) if heuristics.compiled_core() else None
    times: dict[str, list[float]] = {"python": [], "compiled": []}
    values: dict[str, list[float]] = {}
    for index in range(repeats):
        order = [("python", python), ("compiled", core)]
        for name, h in order if index % 2 == 0 else reversed(order):
            if h is None:
                continue
            gc.collect()
            start = time.perf_counter()
            values[name] = [h(state) for state in states]
            times[name].append((time.perf_counter() - start) / len(states))
    compiled = statistics.median(times["compiled"]) if times["compiled"] else None
    return LmcutRow(instance, len(states), statistics.median(times["python"]), compiled,
                    values.get("compiled", values["python"]) == values["python"])


# -- generated tabletop problems ----------------------------------------------------------------


@dataclass(frozen=True)
class GeneratedProblem:
    """A seeded, generated tabletop problem whose goal a short random walk reaches."""

    name: str
    n_objects: int
    seed: int
    objects: dict[str, str]
    init: frozenset[Atom]
    goal: tuple[Atom, ...]
    walk: int
    """Length of the random walk the goal was taken from: an upper bound on the optimum."""

    def to_problem(self, domain: pddl.Domain) -> pddl.Problem:
        """Build the problem in memory."""
        return pddl.make_problem(domain, self.objects, self.init, self.goal, name=self.name)

    def to_pddl(self) -> str:
        """Return the problem as PDDL text (for Fast Downward)."""
        scene = SceneGraph.from_propositions(self.objects, self.init)
        return to_pddl_problem(scene, self.goal, name=self.name)


def generate_scene(rng: random.Random, n_objects: int) -> tuple[dict[str, str], set[Atom]]:
    """Return the typed objects and initial atoms of a valid random tabletop scene.

    The table and a rack (standing on the table) count towards ``n_objects``; the rest are
    random movables. A box or can stands on the table, on a box that stands on the table
    and carries nothing else (stacks are at most one high), or in a container on the
    table; containers and hooks stand on the table. When there is a hook, some movables on
    the table that carry nothing lie beyond the workspace; every other movable is in it.

    Raises:
        ValueError: if ``n_objects`` is below 3.
    """
    if n_objects < 3:
        raise ValueError(f"a generated scene needs at least 3 objects, not {n_objects}")
    objects = {"table": "table", "rack": "rack"}
    init: set[Atom] = {("on", "rack", "table")}
    counts: Counter[str] = Counter()
    kinds = rng.choices(list(MOVABLE_WEIGHTS), weights=list(MOVABLE_WEIGHTS.values()),
                        k=n_objects - len(objects))
    carried: dict[str, int] = {}  # movables on the table -> how many objects they carry
    for kind in kinds:
        counts[kind] += 1
        name = f"{kind}{counts[kind]}"
        objects[name] = kind
        bases = [base for base, load in carried.items()
                 if objects[base] == "container" or (objects[base] == "box" and load == 0)]
        if kind in ("box", "can") and bases and rng.random() < 0.4:
            base = rng.choice(bases)
            carried[base] += 1
            init.add(("on", name, base))
        else:
            carried[name] = 0
            init.add(("on", name, "table"))
    has_hook = "hook" in counts
    for name, kind in objects.items():
        if kind in FIXED_TYPES:
            continue
        beyond = (has_hook and kind != "hook" and carried.get(name) == 0
                  and rng.random() < 0.3)
        init.add(("beyondworkspace" if beyond else "inworkspace", name))
    return objects, init


def generate_problem(domain: pddl.Domain, n_objects: int, seed: int) -> GeneratedProblem:
    """Return a solvable problem with a goal of 2-4 atoms reached by a walk of 2-4 steps.

    The walk applies random applicable ground actions to the initial state, never
    revisiting a state (and stops early in a dead end); the goal takes atoms that hold at
    its end but not at the start (at least one, so the goal does not already hold), then
    relations that held at both.

    Raises:
        RuntimeError: if no suitable goal turns up in 100 attempts.
    """
    rng = random.Random(seed)
    for _ in range(100):
        objects, init = generate_scene(rng, n_objects)
        task = ground(domain, pddl.make_problem(domain, objects, init, goal=()))
        walk = rng.randint(2, 4)
        state, visited = task.init, {task.init}
        for _ in range(walk):
            children = [child for _, child in task.successors(state) if child not in visited]
            if not children:
                break
            state = rng.choice(children)
            visited.add(state)
        start, end = task.atoms(task.init), task.atoms(state)
        made = sorted(a for a in end - start if a[0] in GOAL_PREDICATES)
        # place-nextto also puts its object on the table; such an atom says little beside
        # the nextto one, so it only fills up the goal.
        on_table = [a for a in made if a[0] == "on" and a[2] == "table"]
        kept = sorted(a for a in end & start
                      if a[0] in RELATIONS and objects[a[1]] not in FIXED_TYPES)
        size = rng.randint(2, 4)
        goal: list[Atom] = []
        for pool in ([a for a in made if a not in on_table], on_table, kept):
            goal += rng.sample(pool, min(len(pool), size - len(goal)))
        if made and len(goal) >= 2:
            return GeneratedProblem(f"generated-{n_objects}-{seed}", n_objects, seed, objects,
                                    frozenset(init), tuple(sorted(goal)), len(visited) - 1)
    raise RuntimeError(f"no goal found for a {n_objects}-object scene with seed {seed}")


@dataclass
class ScalingRow:
    """One generated problem measured in-process and with Fast Downward."""

    problem: GeneratedProblem
    ours: OursRun
    fd: FastDownwardRun

    def mismatches(self) -> list[str]:
        """Return every disagreement about the plan cost, or a failure to solve.

        A Fast Downward time-out is not one: it leaves the cost unchecked.
        """
        problems = _disagreements(self.ours, self.fd)
        if self.ours.status == "solved" and self.ours.cost > self.problem.walk:
            problems.append(f"ours cost {self.ours.cost:g} > walk length {self.problem.walk}")
        return problems

    def agreement(self) -> str:
        """Return the pass/fail/unknown mark of the cost check."""
        return _agreement(self.mismatches(), self.fd.status == "solved")


def measure_scaling(
    domain: pddl.Domain, sizes: Iterable[int], seed: int, repeats: int,
    time_limit: float | None, work: Path, fd_configs: dict[Path, str],
) -> list[ScalingRow]:
    """Generate ``PROBLEMS_PER_SIZE`` problems per size and measure them.

    The domain is parsed once and each repeat plans a freshly built problem, as an
    application planning from scene graphs would; Fast Downward reads files written to
    ``work``. ``fd_configs`` is as for :func:`measure_instance`.
    """
    rows = []
    for n_objects in sizes:
        for index in range(PROBLEMS_PER_SIZE):
            problem = generate_problem(domain, n_objects, seed * 1000 + n_objects * 10 + index)
            path = work / f"{problem.name}.pddl"
            path.write_text(problem.to_pddl())
            fd_search = fd_configs.get(TABLETOP_DOMAIN, fast_downward.DEFAULT_SEARCH)
            results = measure_interleaved({
                "ours": lambda problem=problem: run_ours(domain, problem.to_problem(domain),
                                                         time_limit),
                "fd": lambda path=path, fd_search=fd_search: run_fast_downward(
                    TABLETOP_DOMAIN, path, fd_search, time_limit),
            }, repeats)
            row = ScalingRow(problem, results["ours"], results["fd"])
            if row.fd.config:
                fd_configs[TABLETOP_DOMAIN] = row.fd.config
            rows.append(row)
            _progress(f"scaling {problem.name}: cost {_cost(row.ours)}, plan "
                      f"{_ms(row.ours.plan)} ms, FD {_wall(row.fd)} ms"
                      + "".join(f"  MISMATCH: {m}" for m in row.mismatches()))
    return rows


# -- formatting ---------------------------------------------------------------------------------


def _ms(seconds: float | None) -> str:
    """Format seconds as milliseconds with about three significant digits."""
    if seconds is None:
        return "–"
    ms = seconds * 1000
    return f"{ms:.2f}" if ms < 10 else f"{ms:.1f}" if ms < 100 else f"{ms:.0f}"


def _factor(value: float | None, bound: str = "") -> str:
    """Format a ratio as ``3.2x``, after ``bound`` (``">"``, ``"<"``); ``–`` when missing."""
    if value is None:
        return "–"
    text = f"{value:.2f}x" if value < 10 else f"{value:.1f}x" if value < 100 else f"{value:.0f}x"
    return bound + text


def _search(run: FastDownwardRun | PyperplanRun) -> str:
    """Format a process's own search time, ``–`` when it did not finish."""
    return _ms(run.search) if run.status == "solved" else "–"


def _wall(run: FastDownwardRun | PyperplanRun) -> str:
    """Format a process's wall time: ``>`` before a time-out's, the status if it failed."""
    if run.status == "timeout":
        return ">" + _ms(run.whole)
    return _ms(run.whole) if run.status in ("solved", "unsolvable") else run.status


def _cost(run: OursRun | FastDownwardRun | PyperplanRun) -> str:
    """Format a run's cost, or its status when it did not solve the task."""
    return f"{run.cost:g}" if run.status == "solved" and run.cost is not None else run.status


def _table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """Return the lines of a Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def _progress(message: str) -> None:
    """Report progress on stderr, so that stdout holds only the results."""
    print(message, file=sys.stderr, flush=True)


def _median(values: Iterable[float]) -> float:
    return statistics.median(list(values))


def _cpu_model() -> str:
    """Return the CPU model name where the platform tells it."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown CPU"


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def _pass_count(rows: Sequence[InstanceRow], key: str) -> str:
    """Summarise one target's marks over ``rows``, naming the rows that miss it."""
    marks = [(row.instance.name, row.marks()[key]) for row in rows]
    passed = sum(mark == PASS for _, mark in marks)
    failed = [name for name, mark in marks if mark == FAIL]
    unknown = [name for name, mark in marks if mark == UNKNOWN]
    text = f"{passed}/{len(marks)} pass"
    if failed:
        text += f"; **missed by {len(failed)}**: " + ", ".join(f"`{n}`" for n in failed)
    if unknown:
        text += "; undecided (a planner timed out or failed): " + ", ".join(
            f"`{n}`" for n in unknown)
    return text if marks else "no rows"


def format_report(
    command: str, args: argparse.Namespace, tabletop: Sequence[InstanceRow],
    ipc: Sequence[InstanceRow], scaling: Sequence[ScalingRow], ipc_dir: Path | None,
    load_average: tuple[float, float, float] | None, features: Sequence[InstanceRow] = (),
    lmcut: Sequence[LmcutRow] = (),
) -> str:
    """Return the Markdown section, markers included."""
    now = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    load = "" if load_average is None else (
        f"; load average at start {load_average[0]:.2f}")
    lines = [
        START_MARKER,
        "## Planner: built-in A* / LM-cut vs Fast Downward and pyperplan",
        "",
        f"Produced by `{command}` on {now}.",
        "",
        f"Machine: {platform.platform()}, {os.cpu_count()} CPUs ({_cpu_model()}), "
        f"Python {platform.python_version()}{load}. atr-tamp {_version('atr-tamp')}, "
        f"up-fast-downward {_version('up-fast-downward')}, pyperplan {_version('pyperplan')}.",
        "",
        (f"Each time is the median of {args.repeat} runs ({TABLETOP_REPEATS} for a tabletop "
         "problem), interleaved across the planners in alternating order "
         f"(a run over {SLOW_SECONDS:g} s is taken once)" if args.repeat > 1
         else "Each time is from a single run")
        + "; ratios compare times measured in this same run. Times are in milliseconds. "
        "*Ours* is `atr_tamp.planner.plan` in-process "
        "(optimal A* with LM-cut): *load* is `atr_tamp.pddl.load` (domain parse included), "
        "*plan* is grounding + search; *atr-plan* is the whole `atr-plan --symbolic PROBLEM "
        "--json` process (Python's start, imports, reading, planning; the tabletop problems "
        "with the default domain, the others with `--domain`), with the compiled LM-cut "
        "core already built. *FD* is Fast Downward "
        "`astar(lmcut())` through `atr_tamp.fast_downward.solve_files`, timed as a whole "
        "process (driver, translator, search) with its own search time beside it; "
        "*pyperplan* is `pyperplan -H lmcut -s astar` as a subprocess "
        f"(time-out {args.pyperplan_timeout:g} s).",
        "",
    ]
    if args.quick:
        lines += ["**Quick smoke run** (`--quick`): a subset of the problems; not a benchmark "
                  "result.", ""]

    all_rows = [*tabletop, *ipc, *features]
    lines += _targets_section(tabletop, ipc, features, scaling, lmcut)
    mismatches = [(row.instance.name, m) for row in all_rows for m in row.mismatches()]
    mismatches += [(row.problem.name, m) for row in scaling for m in row.mismatches()]
    if mismatches:
        lines += ["**COST MISMATCHES OR FAILURES:**", ""]
        lines += [f"- `{name}`: {message}" for name, message in mismatches]
        lines.append("")

    lines += _tabletop_section(tabletop)
    lines += _ipc_section(ipc, ipc_dir)
    lines += _process_section([*tabletop, *ipc, *features])
    if features:
        lines += _features_section(features)
    if lmcut:
        lines += _lmcut_section(lmcut)
    if scaling:
        lines += _scaling_section(scaling)
    lines.append(END_MARKER)
    return "\n".join(lines) + "\n"


def _tabletop_section(tabletop: Sequence[InstanceRow]) -> list[str]:
    """Return the Markdown lines of the tabletop table."""
    lines: list[str] = []
    if tabletop:
        lines += ["### Tabletop problems", ""]
        lines += _table(
            ["Problem", "Cost (ours / FD)", "Expanded", "Load", "Plan (ground + search)",
             "Load + plan", "FD whole[^fd-blind]", "FD search", "Ours / FD whole",
             "Search ours / FD", "pyperplan[^pyperplan-na]",
             f"Plan < {TABLETOP_PLAN_TARGET * 1000:g} ms", "Costs agree"],
            ([f"`{row.instance.name}`", f"{_cost(row.ours)} / {_cost(row.fd)}",
              str(row.ours.expanded), _ms(row.ours.load),
              f"{_ms(row.ours.plan)} ({_ms(row.ours.ground)} + {_ms(row.ours.search)})",
              _ms(row.ours.total), _wall(row.fd), _search(row.fd),
              _factor(row.fd_ratio), _factor(row.fd_search_ratio),
              _wall(row.pyperplan),
              row.marks()["10 ms"], row.marks()["optimal"]] for row in tabletop))
        lines += ["", "Tabletop medians: plan " + _ms(_median(r.ours.plan for r in tabletop))
                  + " ms, load " + _ms(_median(r.ours.load for r in tabletop))
                  + " ms, FD whole " + _ms(_median(r.fd.whole for r in tabletop)) + " ms.", ""]
        fd_configs = sorted({row.fd.config for row in tabletop if row.fd.config})
        notes = [row.pyperplan.note for row in tabletop if row.pyperplan.status == "n/a"]
        lines += [
            f"[^fd-blind]: Fast Downward ran `{', '.join(fd_configs) or '?'}` on the tabletop "
            "domain: its LM-cut does not support the axioms its translator makes for the "
            "negated quantified preconditions (\"nothing is on ?i\"), so the backend falls back "
            "to `astar(blind())`, which is still optimal. The rejected LM-cut attempt is not "
            "included in the times.",
            "[^pyperplan-na]: pyperplan does not support the tabletop domain's quantified and "
            "negative preconditions"
            + (f"; it stops with `{notes[0]}`." if notes else "."),
            "",
        ]

    return lines


def _ipc_section(ipc: Sequence[InstanceRow], ipc_dir: Path | None) -> list[str]:
    """Return the Markdown lines of the IPC tables."""
    lines: list[str] = []
    ipc_costs = [row for row in ipc if row.mismatches()]
    if ipc:
        lines += ["### IPC instances: times", ""]
        lines += _table(
            ["Instance", "Optimal", "Cost ours / FD / pyperplan", "Expanded", "Load",
             "Plan (ground + search)", "Load + plan", "FD whole", "FD search",
             "pyperplan whole", "pyperplan search"],
            ([f"`{row.instance.name}`", str(row.instance.optimal),
              f"{_cost(row.ours)} / {_cost(row.fd)} / {_cost(row.pyperplan)}",
              str(row.ours.expanded), _ms(row.ours.load),
              f"{_ms(row.ours.plan)} ({_ms(row.ours.ground)} + {_ms(row.ours.search)})",
              _ms(row.ours.total), _wall(row.fd), _search(row.fd), _wall(row.pyperplan),
              _search(row.pyperplan)] for row in ipc))
        lines.append("")
        repeated = Counter(row.ours.repeats for row in ipc)
        lines += ["In-process runs per instance: " + ", ".join(
                      f"{runs} for {count}" for runs, count in sorted(repeated.items()))
                  + ". Fast Downward's *search* time excludes its translator and "
                  "preprocessing, ours excludes grounding, pyperplan's excludes parsing and "
                  "grounding.", ""]
        lines += ["### IPC instances: ratios and targets", ""]
        lines += _table(
            ["Instance", "Ours (load + plan) / FD whole", "pyperplan whole / ours (load + plan)",
             "Search ours / FD", "Search pyperplan / ours",
             f"≥ {PYPERPLAN_FACTOR_TARGET:g}x faster than pyperplan",
             f"≤ {FAST_DOWNWARD_FACTOR_TARGET:g}x FD", "Optimal"],
            ([f"`{row.instance.name}`", _factor(row.fd_ratio),
              _factor(row.pyperplan_ratio, ">" if row.pyperplan.status == "timeout" else ""),
              _factor(row.fd_search_ratio), _factor(row.pyperplan_search_ratio),
              row.marks()["pyperplan"], row.marks()["fd"], row.marks()["optimal"]]
             for row in ipc))
        lines.append("")
        if ipc_costs:
            lines += [f"{len(ipc_costs)} IPC instance(s) with a cost problem, see above.", ""]
    elif ipc_dir is None:
        lines += ["### IPC instances", "", "Not measured: no `pddl-benchmarks` folder with "
                  "`optimal_lengths.json` was found (give one with `--ipc-dir`).", ""]

    return lines


def _targets_section(tabletop: Sequence[InstanceRow], ipc: Sequence[InstanceRow],
                     features: Sequence[InstanceRow], scaling: Sequence[ScalingRow],
                     lmcut: Sequence[LmcutRow]) -> list[str]:
    """Return the Markdown lines of the targets table."""
    all_rows = [*tabletop, *ipc, *features]
    lines: list[str] = []
    scaling_bad = [row for row in scaling if row.mismatches()]
    lines += ["### Targets", ""]
    lines += _table(["Target", "Result"], [
        [f"every tabletop problem planned in-process in under {TABLETOP_PLAN_TARGET * 1000:g} "
         "ms (plan = grounding + search; loading is shown apart)",
         _pass_count(tabletop, "10 ms")],
        [f"IPC: at least {PYPERPLAN_FACTOR_TARGET:g}x faster than pyperplan "
         "(its whole process / our load + plan)", _pass_count(ipc, "pyperplan")],
        [f"tabletop: `atr-plan --symbolic` takes at most {TABLETOP_PROCESS_TARGET:g}x Fast "
         "Downward's whole process (both whole processes, timed alternately)",
         _pass_count(tabletop, "process")],
        [f"IPC and ipc-features: `atr-plan --symbolic` takes at most "
         f"{FAST_DOWNWARD_FACTOR_TARGET:g}x Fast Downward's whole process",
         _pass_count([*ipc, *features], "process")],
        [f"IPC: our in-process load + plan within {FAST_DOWNWARD_FACTOR_TARGET:g}x of Fast "
         "Downward's whole process", _pass_count(ipc, "fd")],
        ["ipc-features: solved at `optimal_costs.json`'s cost, equal to Fast Downward's, "
         "the plan validated by unified-planning at that cost", _pass_count(features, "optimal")],
        [f"LM-cut per state at least {LMCUT_SPEEDUP_TARGET:g}x faster than the Python code "
         "(compiled core)", _lmcut_count(lmcut)],
        ["same optimal lengths (IPC: `optimal_lengths.json`; every task: ours = FD)",
         _pass_count(all_rows, "optimal")
         + (f"; generated: {len(scaling) - len(scaling_bad)}/{len(scaling)} agree"
            if scaling else "")],
    ])
    lines.append("")
    return lines


def _lmcut_count(rows: Sequence[LmcutRow]) -> str:
    """Summarise the LM-cut speed target over ``rows``."""
    missed = [f"`{row.instance.name}`" for row in rows
              if row.speedup is None or row.speedup < LMCUT_SPEEDUP_TARGET or not row.same]
    text = f"{len(rows) - len(missed)}/{len(rows)} pass"
    if rows:
        text += f" (median {_factor(_median(r.speedup or 0 for r in rows))})"
    return text + (f"; **missed by {len(missed)}**: " + ", ".join(missed) if missed else "")


def _bound(row: InstanceRow) -> float:
    """Return the whole-process target of a row: tabletop 1x, IPC 3x Fast Downward's."""
    return TABLETOP_PROCESS_TARGET if row.instance.suite == "tabletop" else \
        FAST_DOWNWARD_FACTOR_TARGET


def _process_section(rows: Sequence[InstanceRow]) -> list[str]:
    """Return the Markdown lines of the whole-process comparison."""
    measured = [row for row in rows if row.process.status != "n/a"]
    if not measured:
        return []
    lines = ["### Whole process: `atr-plan --symbolic` and Fast Downward", "",
             "Both are whole processes started from this benchmark, timed alternately (A B, "
             "then B A) and reported as medians; the ratio is between the two medians of the "
             "same run. Times in milliseconds.", ""]
    lines += _table(
        ["Instance", "Cost atr-plan / FD", "atr-plan whole", "FD whole", "FD config",
         "atr-plan / FD", "Target"],
        ([f"`{row.instance.name}`", f"{_cost(row.process)} / {_cost(row.fd)}",
          _wall(row.process), _wall(row.fd), row.fd.config or "–",
          _factor(row.process_ratio), f"{row.marks()['process']} (≤ {_bound(row):g}x)"]
         for row in measured))
    ratios = [row.process_ratio for row in measured if row.process_ratio is not None]
    if ratios:
        lines += ["", f"Median atr-plan / FD: {_factor(_median(ratios))}; largest "
                  f"{_factor(max(ratios))}.", ""]
    return lines


def _features_section(rows: Sequence[InstanceRow]) -> list[str]:
    """Return the Markdown lines of the ipc-features table."""
    solved = sum(row.ours.status == "solved" for row in rows)
    lines = ["### ipc-features: action costs, conditional effects, ADL and syntax", "",
             f"Coverage {solved}/{len(rows)}. *Validated* is the cost of our plan as "
             "unified-planning's `SequentialPlanValidator` computes it (it applies the "
             "conditional effects and sums the action costs; `tests/validation.py`).", ""]
    lines += _table(
        ["Instance", "Optimal", "Cost ours / FD / validated", "Expanded",
         "Load + plan (in-process)", "atr-plan whole", "FD whole", "FD config",
         "atr-plan / FD", "Optimal and valid"],
        ([f"`{row.instance.name}`", str(row.instance.optimal),
          f"{_cost(row.ours)} / {_cost(row.fd)} / "
          f"{'–' if row.validated is None else f'{row.validated:g}'}",
          str(row.ours.expanded), _ms(row.ours.total), _wall(row.process), _wall(row.fd),
          row.fd.config or "–", _factor(row.process_ratio), row.marks()["optimal"]]
         for row in rows))
    return [*lines, ""]


def _lmcut_section(rows: Sequence[LmcutRow]) -> list[str]:
    """Return the Markdown lines of the LM-cut timing table."""
    lines = ["### LM-cut per state: the compiled core and the Python code", "",
             f"Each instance's first {LMCUT_STATES} states of a seeded random walk from its "
             "initial state, evaluated by `lmcut_heuristic(task, compiled=False)` (the "
             "planner's Python LM-cut, as before the compiled core) and by the compiled core "
             "(`atr_tamp/lmcut.c`), alternately; microseconds per state, medians.", ""]
    lines += _table(
        ["Instance", "States", "Python", "Compiled", "Speed-up", "Same values",
         f"≥ {LMCUT_SPEEDUP_TARGET:g}x"],
        ([f"`{row.instance.name}`", str(row.states), f"{row.python * 1e6:.1f}",
          "–" if row.compiled is None else f"{row.compiled * 1e6:.1f}", _factor(row.speedup),
          PASS if row.same else FAIL,
          PASS if row.same and (row.speedup or 0) >= LMCUT_SPEEDUP_TARGET else FAIL]
         for row in rows))
    return [*lines, ""]


def _scaling_section(scaling: Sequence[ScalingRow]) -> list[str]:
    """Return the Markdown lines of the scaling tables."""
    configs = ", ".join(sorted({row.fd.config for row in scaling if row.fd.config})) or "?"
    lines = [
        "### Scaling on generated tabletop problems", "",
        f"{PROBLEMS_PER_SIZE} seeded problems per size; the object count includes the table "
        "and a rack, the rest are random containers, hooks, boxes and cans (stacks at most "
        "one high, some objects beyond the workspace when there is a hook). Each goal has 2-4 "
        "atoms taken from the end of a random 2-4 step walk from the initial state. Ours "
        "plans a problem built in memory with `atr_tamp.pddl.make_problem` (no parsing); "
        f"Fast Downward (`{configs}`, see above) reads it from a file. Medians over the "
        "problems of each size.", "",
    ]
    by_size: dict[int, list[ScalingRow]] = defaultdict(list)
    for row in scaling:
        by_size[row.problem.n_objects].append(row)
    summary = []
    for n_objects, rows in sorted(by_size.items()):
        # A Fast Downward time-out bounds its time from below, so the median of the
        # whole-process times becomes a lower bound and that of the ratios an upper one.
        timed_out = any(row.fd.status == "timeout" for row in rows)
        ratios = [_ratio(row.ours.plan, row.fd.whole) for row in rows
                  if row.ours.status == "solved" and row.fd.status in ("solved", "timeout")]
        ratios = [r for r in ratios if r is not None]
        fd_solved = [row for row in rows if row.fd.status == "solved"]
        fd_search = _ms(_median(r.fd.search for r in fd_solved)) if fd_solved else "–"
        if len(fd_solved) < len(rows):
            fd_search += f" ({len(fd_solved)} solved)"
        summary.append([
            str(n_objects), str(len(rows)),
            ", ".join(_cost(row.ours) for row in rows),
            _ms(_median(r.ours.plan for r in rows)), _ms(max(r.ours.plan for r in rows)),
            _ms(_median(r.ours.ground for r in rows)), _ms(_median(r.ours.search for r in rows)),
            f"{_median(r.ours.expanded for r in rows):g}",
            (">" if timed_out else "") + _ms(_median(r.fd.whole for r in rows)), fd_search,
            _factor(_median(ratios), "<" if timed_out else "") if ratios else "–",
            f"{sum(r.ours.plan < TABLETOP_PLAN_TARGET for r in rows)}/{len(rows)}",
            _agreement([m for r in rows for m in r.mismatches()],
                       all(r.fd.status == "solved" for r in rows)),
        ])
    lines += _table(["Objects", "Problems", "Optimal lengths", "Plan (median)", "Plan (max)",
                     "Ground", "Search", "Expanded", "FD whole", "FD search",
                     "Ours plan / FD whole",
                     f"Plan < {TABLETOP_PLAN_TARGET * 1000:g} ms (informative)",
                     "Costs agree"], summary)
    lines += ["", "<details><summary>Per problem</summary>", ""]
    lines += _table(
        ["Problem", "Goal", "Walk", "Cost ours / FD", "Plan (ground + search)", "Expanded",
         "FD whole", "Costs agree"],
        ([f"`{row.problem.name}`", " ".join(f"({' '.join(a)})" for a in row.problem.goal),
          str(row.problem.walk), f"{_cost(row.ours)} / {_cost(row.fd)}",
          f"{_ms(row.ours.plan)} ({_ms(row.ours.ground)} + {_ms(row.ours.search)})",
          str(row.ours.expanded), _wall(row.fd),
          row.agreement()] for row in scaling))
    lines += ["", "</details>", ""]
    return lines


# -- command line -------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description="Benchmark the built-in planner against Fast Downward and pyperplan; "
                    "print the tables and write them into a Markdown file.")
    parser.add_argument("--quick", action="store_true",
                        help="smoke test: the 3 sequential tabletop problems, 2 small IPC "
                             "instances per domain, sizes 3 and 6, one repeat")
    parser.add_argument("--repeat", type=int, default=None, metavar="N",
                        help="runs per measurement, of which the median is reported "
                             f"(default 3, 1 with --quick; runs over {SLOW_SECONDS:g} s "
                             "are taken once)")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md",
                        help="Markdown file whose benchmark section is written "
                             "(default: docs/benchmarks.md)")
    parser.add_argument("--ipc-dir", type=Path, default=None,
                        help="folder with the IPC instances and optimal_lengths.json "
                             "(default: ../shared/pddl-benchmarks beside the repository)")
    parser.add_argument("--pyperplan-timeout", type=float, default=120.0, metavar="S",
                        help="time limit per pyperplan run in seconds (default 120)")
    parser.add_argument("--time-limit", type=float, default=120.0, metavar="S",
                        help="time limit per run of ours and of Fast Downward (default 120)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the generated scaling problems (default 0)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; return 1 when a plan cost disagrees, else 0."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)
    if args.repeat is None:
        args.repeat = 1 if args.quick else 3
    if args.repeat < 1:
        _parser().error("--repeat must be at least 1")
    if not fast_downward.available():
        _parser().error("Fast Downward is not installed: pip install 'atr-tamp[bench]'")
    load_average = os.getloadavg() if hasattr(os, "getloadavg") else None
    command = shlex.join(["python", "benchmarks/planner.py", *argv])
    ipc_dir = find_ipc_dir(args.ipc_dir)
    if ipc_dir is None:
        _progress("no pddl-benchmarks folder found: the IPC instances are skipped")

    tabletop = tabletop_instances(args.quick)
    ipc = ipc_instances(ipc_dir, args.quick) if ipc_dir else []
    features = feature_instances(ipc_dir) if ipc_dir else []
    # Warm up: the first planner call pays for imports and builds the compiled core if it is
    # not built yet, and the first process runs read their files from disk.
    _progress("warming up")
    warm = tabletop[0]
    run_ours_file(warm.domain, warm.problem, None)
    run_ours_process(None, warm.problem, None)
    run_fast_downward(warm.domain, warm.problem, fast_downward.FALLBACK_SEARCH, None)
    if ipc:
        run_pyperplan(ipc[0].domain, ipc[0].problem, args.pyperplan_timeout)

    fd_configs: dict[Path, str] = {}
    rows = []
    for instance in [*tabletop, *ipc, *features]:
        repeats = max(args.repeat, TABLETOP_REPEATS) if instance.suite == "tabletop" and \
            not args.quick else args.repeat
        row = measure_instance(instance, repeats, args.time_limit,
                               args.pyperplan_timeout, fd_configs)
        rows.append(row)
        _progress(f"{instance.name}: ours {_cost(row.ours)} in {_ms(row.ours.total)} ms "
                  f"(plan {_ms(row.ours.plan)}), FD {_cost(row.fd)} in {_wall(row.fd)} ms, "
                  f"pyperplan {_cost(row.pyperplan)} in {_wall(row.pyperplan)} ms"
                  + "".join(f"  MISMATCH: {m}" for m in row.mismatches()))
    tabletop_rows = [row for row in rows if row.instance.suite == "tabletop"]
    feature_rows = [row for row in rows if row.instance.suite == FEATURES]
    ipc_rows = [row for row in rows if row.instance.suite not in ("tabletop", FEATURES)]
    lmcut = []
    for instance in [*tabletop[:3], *ipc, *features]:
        lmcut.append(measure_lmcut(instance, max(args.repeat, 2)))
        _progress(f"LM-cut {instance.name}: python {lmcut[-1].python * 1e6:.1f} us, compiled "
                  f"{(lmcut[-1].compiled or 0) * 1e6:.1f} us per state")

    sizes = QUICK_SCALING_SIZES if args.quick else SCALING_SIZES
    domain = pddl.load_domain(TABLETOP_DOMAIN)
    with tempfile.TemporaryDirectory(prefix="atr-bench-generated-") as work:
        scaling = measure_scaling(domain, sizes, args.seed, args.repeat, args.time_limit,
                                  Path(work), fd_configs)

    section = format_report(command, args, tabletop_rows, ipc_rows, scaling, ipc_dir,
                            load_average, feature_rows, lmcut)
    print(section)
    write_section(args.out, section, START_MARKER, END_MARKER)
    _progress(f"wrote the planner benchmark section of {args.out}")
    bad = [row.instance.name for row in rows if row.mismatches()]
    bad += [row.instance.name for row in lmcut if not row.same]
    bad += [row.problem.name for row in scaling if row.mismatches()]
    if bad:
        _progress("COST MISMATCH OR FAILURE in: " + ", ".join(bad))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
