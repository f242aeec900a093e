"""Symbolic planning: optimal A*, greedy best-first search and a Fast Downward backend.

The search sees only the seam of a ground task (``StripsTask``): an initial state, a
goal test and a successor generator over integer-bitmask states. It knows nothing of
the tabletop domain; grounding lives in ``atr_tamp.grounding`` and heuristics in
``atr_tamp.heuristics``.

* ``astar`` with an admissible heuristic (LM-cut by default, or h_max) returns an
  optimal plan. LM-cut is admissible but not consistent, so a cheaper path to a
  closed state reopens it.
* ``gbfs`` with h_FF (default) or h_add finds plans fast on larger problems, without
  a guarantee of optimality.
* With ``symmetry`` (the default for A*), interchangeable objects are detected and the
  search keeps one representative per orbit of symmetric states (``atr_tamp.symmetry``);
  plans are mapped back to real operators and stay optimal.
* When the open list runs dry the reachable space (minus proven relaxed dead ends) is
  exhausted: the task is unsolvable, and the result says so.
* A time limit and a memory ceiling (``atr_tamp.limits``) bound the whole call: grounding,
  symmetry detection, building the heuristic and the search all check them, and a call that
  reaches one returns the status ``"timeout"`` or ``"memory-limit"`` with a message saying
  which bound and where.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from atr_tamp.grounding import Operator, StripsTask, ground
from atr_tamp.heuristics import ADMISSIBLE, HEURISTICS, INFINITY
from atr_tamp.limits import LimitReached, Limits
from atr_tamp.pddl import Domain, Problem
from atr_tamp.symmetry import Symmetries, find_symmetries

#: Search algorithms of the built-in planner, and the heuristic each uses by default.
SEARCHES: dict[str, str] = {"astar": "lmcut", "gbfs": "hff"}


@dataclass
class PlanResult:
    """The outcome of one planner call.

    ``status`` is ``"solved"``, ``"unsolvable"`` (proven: the reachable space was
    exhausted), ``"timeout"`` or ``"memory-limit"`` (``message`` says where the bound was
    reached). ``plan`` holds ``(action, *objects)`` tuples.
    """

    status: str
    plan: list[tuple[str, ...]] | None = None
    cost: float | None = None
    expanded: int = 0
    evaluated: int = 0
    generated: int = 0
    seconds: float = 0.0
    optimal: bool = False
    planner: str = ""
    timings: dict[str, float] = field(default_factory=dict)
    message: str = ""

    @property
    def solved(self) -> bool:
        """Return whether a plan was found."""
        return self.status == "solved"


#: The status of a call that reached each bound.
LIMIT_STATUS = {"time": "timeout", "memory": "memory-limit"}


def limit_result(reached: LimitReached, planner: str, seconds: float) -> PlanResult:
    """Return the result of a call that reached a bound."""
    return PlanResult(status=LIMIT_STATUS[reached.bound], seconds=seconds, planner=planner,
                      message=str(reached), **reached.counters)


def _limits(time_limit: float | None, limits: Limits | None) -> Limits:
    """Return ``limits``, or new ones for ``time_limit`` seconds from now."""
    return limits if limits is not None else Limits(time_limit)


def _counting_check(limits: Limits, counters: dict[str, int]) -> Callable[[str], None]:
    """Return ``limits.check``, attaching the search's ``counters`` to what it raises."""
    def check(stage: str) -> None:
        try:
            limits.check(stage)
        except LimitReached as reached:
            reached.counters = dict(counters)
            raise

    return check


def _extract(parents: dict[int, tuple | None], state: int) -> list:
    """Follow parent pointers back from ``state`` to the initial state.

    Return the operators, or (operator, renaming) pairs when the links carry renamings.
    """
    steps = []
    link = parents[state]
    while link is not None:
        state, *step = link
        steps.append(step[0] if len(step) == 1 else tuple(step))
        link = parents[state]
    steps.reverse()
    return steps


def astar(
    task: StripsTask,
    heuristic: Callable[[int], float],
    time_limit: float | None = None,
    symmetries: Symmetries | None = None,
    limits: Limits | None = None,
) -> tuple[list[Operator] | None, dict[str, int]]:
    """Run A* from the initial state; return the plan (None if unsolvable) and counters.

    The heuristic is evaluated lazily: a new state enters the open list with its parent's
    bound ``max(h(parent) - cost, 0)``, which an admissible h never exceeds, and is
    evaluated only when it reaches the front; if its true f is larger it goes back. Most
    generated states are never evaluated, and plans stay optimal. Ties on f are broken
    towards lower h, then towards the most recent state.

    With ``symmetries`` the search keeps one representative per orbit of symmetric
    states (see ``atr_tamp.symmetry``) and maps the plan back to real operators.

    Raises:
        LimitReached: if ``time_limit`` seconds pass first, or ``limits`` are reached.
    """
    counters = {"expanded": 0, "evaluated": 0, "generated": 0}
    check = _counting_check(_limits(time_limit, limits), counters)
    canonical = symmetries.canonical if symmetries else None
    init, start_renaming = canonical(task.init) if canonical else (task.init, ())
    best_g = {init: 0}
    h_cache: dict[int, float] = {}
    parents: dict[int, tuple] = {init: None}
    tie = itertools.count(0, -1)
    open_list = [(0, 0, next(tie), 0, init)]
    pop, push = heapq.heappop, heapq.heappush
    goal, goal_neg = task.goal, task.goal_neg
    operators = task.operators
    while open_list:
        f, _, _, g, state = pop(open_list)
        if g > best_g[state]:
            continue
        h = h_cache.get(state)
        if h is None:
            h = heuristic(state)
            h_cache[state] = h
            counters["evaluated"] += 1
            if h == INFINITY:
                continue
            if g + h > f:
                push(open_list, (g + h, h, next(tie), g, state))
                continue
        if state & goal == goal and not state & goal_neg:
            if canonical is None:
                return _extract(parents, state), counters
            return symmetries.real_plan(start_renaming, _extract(parents, state)), counters
        counters["expanded"] += 1
        check("search")
        for op in operators:
            if state & op.pre != op.pre or state & op.neg:
                continue
            child = op.apply(state) if op.effects else (state & ~op.delete) | op.add
            renaming = ()
            if canonical is not None:
                child, renaming = canonical(child)
            counters["generated"] += 1
            child_g = g + op.cost
            if child_g >= best_g.get(child, INFINITY):
                continue
            child_h = h_cache.get(child)
            if child_h is None:
                child_h = max(h - op.cost, 0)
            elif child_h == INFINITY:
                continue
            best_g[child] = child_g
            parents[child] = (state, op, renaming) if canonical else (state, op)
            push(open_list, (child_g + child_h, child_h, next(tie), child_g, child))
    return None, counters


def gbfs(
    task: StripsTask,
    heuristic: Callable[[int], float],
    time_limit: float | None = None,
    limits: Limits | None = None,
) -> tuple[list[Operator] | None, dict[str, int]]:
    """Run greedy best-first search on h; return the plan (None if unsolvable) and counters.

    Raises:
        LimitReached: if ``time_limit`` seconds pass first, or ``limits`` are reached.
    """
    counters = {"expanded": 0, "evaluated": 1, "generated": 0}
    check = _counting_check(_limits(time_limit, limits), counters)
    h0 = heuristic(task.init)
    if h0 == INFINITY:
        return None, counters
    parents: dict[int, tuple[int, Operator] | None] = {task.init: None}
    tie = itertools.count()
    open_list = [(h0, next(tie), task.init)]
    pop, push = heapq.heappop, heapq.heappush
    while open_list:
        _, _, state = pop(open_list)
        if task.goal_reached(state):
            return _extract(parents, state), counters
        counters["expanded"] += 1
        check("search")
        for op, child in task.successors(state):
            counters["generated"] += 1
            if child in parents:
                continue
            parents[child] = (state, op)
            h = heuristic(child)
            counters["evaluated"] += 1
            if h != INFINITY:
                push(open_list, (h, next(tie), child))
    return None, counters


_SEARCH_FUNCTIONS = {"astar": astar, "gbfs": gbfs}


def plan_task(
    task: StripsTask,
    search: str = "astar",
    heuristic: str | None = None,
    time_limit: float | None = None,
    symmetry: bool = True,
    limits: Limits | None = None,
) -> PlanResult:
    """Search a ground task and return the outcome.

    With ``symmetry`` (A* only), interchangeable objects are detected and the search runs
    over orbits of symmetric states; plans stay optimal. ``time_limit`` (seconds from now)
    or ``limits`` bound symmetry detection and the search.

    Raises:
        ValueError: for an unknown search or heuristic name.
    """
    if search not in _SEARCH_FUNCTIONS:
        raise ValueError(f"unknown search {search!r}; choose one of {sorted(_SEARCH_FUNCTIONS)}")
    heuristic = heuristic or SEARCHES[search]
    if heuristic not in HEURISTICS:
        raise ValueError(f"unknown heuristic {heuristic!r}; choose one of {sorted(HEURISTICS)}")
    limits = _limits(time_limit, limits)
    name = f"{search}({heuristic})"
    start = time.perf_counter()
    try:
        h = HEURISTICS[heuristic](task)
        if search == "astar":
            symmetries = find_symmetries(task, limits) if symmetry else None
            ops, counters = astar(task, h, symmetries=symmetries or None, limits=limits)
        else:
            ops, counters = gbfs(task, h, limits=limits)
    except LimitReached as reached:
        return limit_result(reached, name, time.perf_counter() - start)
    seconds = time.perf_counter() - start
    if ops is None:
        return PlanResult(status="unsolvable", seconds=seconds, planner=name, **counters)
    steps = [op for op in ops if not op.is_goal_operator]
    return PlanResult(
        status="solved",
        plan=[(op.name, *op.args) for op in steps],
        cost=sum(op.cost for op in steps),
        seconds=seconds,
        optimal=search == "astar" and heuristic in ADMISSIBLE,
        planner=name,
        **counters,
    )


def plan(
    domain: Domain,
    problem: Problem,
    search: str = "astar",
    heuristic: str | None = None,
    time_limit: float | None = None,
    symmetry: bool = True,
    limits: Limits | None = None,
) -> PlanResult:
    """Ground ``problem`` and search it; ``seconds`` covers grounding and search.

    ``time_limit`` (seconds from now) or ``limits`` bound the whole call, grounding
    included; ``timings`` splits grounding from search.

    Raises:
        PDDLError: if the task uses a feature the built-in planner does not support.
    """
    limits = _limits(time_limit, limits)
    start = time.perf_counter()
    try:
        task = ground(domain, problem, limits)
    except LimitReached as reached:
        seconds = time.perf_counter() - start
        result = limit_result(reached, f"{search}({heuristic or SEARCHES.get(search, '')})",
                              seconds)
        result.timings = {"ground": seconds, "search": 0.0}
        return result
    grounded = time.perf_counter()
    result = plan_task(task, search, heuristic, symmetry=symmetry, limits=limits)
    result.timings = {"ground": grounded - start, "search": result.seconds}
    result.seconds = time.perf_counter() - start
    return result
