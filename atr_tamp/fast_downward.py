"""Fast Downward as an optional planner backend (PyPI package ``up-fast-downward``).

Fast Downward runs as a separate process on PDDL files. Its LM-cut heuristic does not
support axioms, which the translator creates for negated quantified preconditions such
as the tabletop domain's "nothing is on ?i"; for such tasks the backend falls back to
``astar(blind())``, which is still optimal.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from atr_tamp.planner import PlanResult

#: Fast Downward's search configurations: optimal A* with LM-cut, and its axiom-safe fallback.
DEFAULT_SEARCH = "astar(lmcut())"
FALLBACK_SEARCH = "astar(blind())"

# Fast Downward's driver exit codes that matter here.
_TRANSLATE_UNSOLVABLE = 10
_SEARCH_UNSOLVABLE = 11
_SEARCH_OUT_OF_TIME = 23
_DRIVER_TIMEOUT = -1
_SEARCH_UNSUPPORTED = 34


class FastDownwardUnavailable(RuntimeError):
    """Raised when the ``up-fast-downward`` package is not installed."""


def driver_path() -> Path:
    """Return the path of Fast Downward's driver script.

    Raises:
        FastDownwardUnavailable: if the package is not installed.
    """
    try:
        import up_fast_downward
    except ImportError as error:
        raise FastDownwardUnavailable(
            "Fast Downward is not installed; install it with "
            "`pip install 'atr-tamp[fast-downward]'` (package up-fast-downward)") from error
    script = Path(up_fast_downward.__file__).parent / "downward" / "fast-downward.py"
    if not script.is_file():
        raise FastDownwardUnavailable(f"Fast Downward's driver is missing at {script}")
    return script


def available() -> bool:
    """Return whether the Fast Downward backend can run."""
    try:
        driver_path()
    except FastDownwardUnavailable:
        return False
    return True


def _read_plan(path: Path) -> list[tuple[str, ...]]:
    """Parse a Fast Downward plan file into lowercase (action, *objects) tuples."""
    steps = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line.startswith("(") and line.endswith(")"):
            steps.append(tuple(line[1:-1].lower().split()))
    return steps


def _counter(pattern: str, text: str) -> float | None:
    match = re.findall(pattern, text)
    return float(match[-1]) if match else None


def _run(command: list[str], workdir: str, time_limit: float | None) -> tuple[int, str]:
    """Run the driver in its own process group; on time-out kill the whole group.

    The driver starts the translator and the search as child processes: killing the
    driver alone would leave the search running.
    """
    process = subprocess.Popen(command, cwd=workdir, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        output, _ = process.communicate(timeout=time_limit)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        return _DRIVER_TIMEOUT, ""
    return process.returncode, output


def solve_files(
    domain_path: str | Path,
    problem_path: str | Path,
    search: str = DEFAULT_SEARCH,
    time_limit: float | None = None,
) -> PlanResult:
    """Run Fast Downward on a domain and problem file and return the outcome.

    ``seconds`` is the whole process's wall time; ``timings["search"]`` is Fast
    Downward's own search time.

    Raises:
        FastDownwardUnavailable: if the package is not installed.
        RuntimeError: if Fast Downward fails for another reason (its output is included).
    """
    driver = driver_path()
    domain_path, problem_path = Path(domain_path).resolve(), Path(problem_path).resolve()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="atr-fd-") as workdir:
        plan_file = Path(workdir) / "plan"
        command = [sys.executable, str(driver), "--plan-file", str(plan_file),
                   str(domain_path), str(problem_path), "--search", search]
        code, output = _run(command, workdir, time_limit)
        seconds = time.perf_counter() - start
        if code == _SEARCH_UNSUPPORTED and search != FALLBACK_SEARCH:
            remaining = None if time_limit is None else max(time_limit - seconds, 0.001)
            return solve_files(domain_path, problem_path, FALLBACK_SEARCH, remaining)
        planner = f"fast-downward {search}"
        timings = {"search": _counter(r"Search time: ([0-9.]+)s", output) or 0.0}
        expanded = int(_counter(r"Expanded ([0-9]+) state", output) or 0)
        if code == 0 and plan_file.is_file():
            steps = _read_plan(plan_file)
            cost = _counter(r"; cost = ([0-9]+)", plan_file.read_text())
            return PlanResult(status="solved", plan=steps,
                              cost=len(steps) if cost is None else cost, expanded=expanded,
                              seconds=seconds, optimal=search.startswith("astar"),
                              planner=planner, timings=timings)
    if code in (_TRANSLATE_UNSOLVABLE, _SEARCH_UNSOLVABLE):
        return PlanResult(status="unsolvable", expanded=expanded, seconds=seconds,
                          planner=planner, timings=timings)
    if code in (_SEARCH_OUT_OF_TIME, _DRIVER_TIMEOUT):
        return PlanResult(status="timeout", seconds=seconds, planner=planner)
    raise RuntimeError(f"Fast Downward failed with exit code {code}:\n{output[-2000:]}")
