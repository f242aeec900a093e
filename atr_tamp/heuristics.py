"""Delete-relaxation heuristics over a ``StripsTask``: h_max, LM-cut, h_add and h_FF.

All four share one precomputed relaxed task: facts and operators as integer indices, an
artificial fact that every state contains (the precondition of operators that have
none) and an artificial goal operator whose add effect is the goal fact. Negative
preconditions and negative goals are ignored, which only relaxes further, so h_max and
LM-cut stay admissible. Every heuristic returns ``INFINITY`` for a state from which the
goal is unreachable even without deletes: such a state is a proven dead end.

An operator with conditional effects becomes several relaxed operators: one for its
unconditional adds, and one per conditional effect whose precondition is the operator's
and the effect's condition. They share the operator's cost: LM-cut lowers the cost of an
operator in all its relaxed copies at once, so that a plan, which pays for an operator
once however many of its effects fire, still pays for every landmark (a landmark of the
split relaxation, mapped to the operators it comes from, is a landmark of the task: the
relaxed copies of a plan's operators whose conditions held form a relaxed plan).
"""

from __future__ import annotations

import ctypes
import functools
import heapq
import os
import sys
import weakref
import zlib
from array import array
from collections.abc import Callable
from pathlib import Path

from atr_tamp.grounding import StripsTask, bits

INFINITY = float("inf")

Heuristic = Callable[[int], float]


class RelaxedTask:
    """Index structures of the delete relaxation of a task."""

    def __init__(self, task: StripsTask) -> None:
        n = len(task.facts)
        self.num_facts = n + 2
        self.always_fact = n
        self.goal_fact = n + 1
        pre: list[tuple[int, ...]] = []
        add: list[tuple[int, ...]] = []
        cost: list[int] = []
        #: The task operator each relaxed operator comes from (the goal operator's is the
        #: number of task operators).
        self.origin: list[int] = []
        #: The relaxed operators of each task operator.
        self.copies: list[list[int]] = []
        for k, op in enumerate(task.operators):
            mine = [len(pre)]
            pre.append(tuple(bits(op.pre)) or (self.always_fact,))
            add.append(tuple(bits(op.add)))
            for condition, _, added, _ in op.effects:
                if added:
                    mine.append(len(pre))
                    pre.append(tuple(bits(op.pre | condition)) or (self.always_fact,))
                    add.append(tuple(bits(added)))
            cost.extend([op.cost] * len(mine))
            self.origin.extend([k] * len(mine))
            self.copies.append(mine)
        pre.append(tuple(bits(task.goal)) or (self.always_fact,))
        add.append((self.goal_fact,))
        cost.append(0)
        self.origin.append(len(task.operators))
        self.copies.append([len(pre) - 1])
        self.goal_operator = len(pre) - 1
        self.pre = pre
        self.add = add
        self.cost = cost
        #: Whether some operator has several relaxed copies (conditional effects).
        self.split = len(pre) > len(task.operators) + 1
        self.num_pre = [len(p) for p in pre]
        self.pre_of: list[list[int]] = [[] for _ in range(self.num_facts)]
        self.achievers: list[list[int]] = [[] for _ in range(self.num_facts)]
        for o, facts in enumerate(pre):
            for f in facts:
                self.pre_of[f].append(o)
        for o, facts in enumerate(add):
            for f in facts:
                self.achievers[f].append(o)

    def start_facts(self, state: int) -> list[int]:
        """Return the fact indices of ``state`` plus the always-true fact."""
        facts = list(bits(state))
        facts.append(self.always_fact)
        return facts

    def hmax(self, state: int, cost: list[int]) -> tuple[list[float], list[int], list[float]]:
        """Return h_max of every fact and, per operator, its supporter and the supporter's cost.

        The supporter (precondition choice) is the precondition with the largest h_max, the
        last one reached in Dijkstra order; it is -1 for unreached operators. Costs are
        integers, so a bucket queue replaces the heap.
        """
        fact_cost: list[float] = [INFINITY] * self.num_facts
        unsatisfied = self.num_pre[:]
        supporter = [-1] * len(cost)
        supporter_cost: list[float] = [INFINITY] * len(cost)
        pre_of, add = self.pre_of, self.add
        start = self.start_facts(state)
        for f in start:
            fact_cost[f] = 0
        buckets = [start]
        c = 0
        while c < len(buckets):
            bucket = buckets[c]
            i = 0
            while i < len(bucket):
                f = bucket[i]
                i += 1
                if fact_cost[f] != c:
                    continue
                for o in pre_of[f]:
                    left = unsatisfied[o] - 1
                    unsatisfied[o] = left
                    if left == 0:
                        supporter[o] = f
                        supporter_cost[o] = c
                        reached = c + cost[o]
                        for e in add[o]:
                            if reached < fact_cost[e]:
                                fact_cost[e] = reached
                                while len(buckets) <= reached:
                                    buckets.append([])
                                buckets[reached].append(e)
            c += 1
        return fact_cost, supporter, supporter_cost

    def hadd(self, state: int) -> tuple[list[float], list[int]]:
        """Return h_add of every fact and the best achiever of each reached fact."""
        fact_cost = [INFINITY] * self.num_facts
        unsatisfied = self.num_pre[:]
        op_cost = [0] * len(self.cost)
        supporter = [-1] * self.num_facts
        pre_of, add, cost = self.pre_of, self.add, self.cost
        heap = []
        for f in self.start_facts(state):
            fact_cost[f] = 0
            heap.append((0, f))
        heapq.heapify(heap)
        pop, push = heapq.heappop, heapq.heappush
        while heap:
            c, f = pop(heap)
            if c > fact_cost[f]:
                continue
            for o in pre_of[f]:
                op_cost[o] += c
                left = unsatisfied[o] - 1
                unsatisfied[o] = left
                if left == 0:
                    reached = op_cost[o] + cost[o]
                    for e in add[o]:
                        if reached < fact_cost[e]:
                            fact_cost[e] = reached
                            supporter[e] = o
                            push(heap, (reached, e))
        return fact_cost, supporter


def hmax_heuristic(task: StripsTask, compiled: bool | None = None) -> Heuristic:
    """Return the admissible h_max heuristic of ``task``.

    Args:
        task: The ground task.
        compiled: Use the compiled core (True), the Python code (False), or the compiled
            core where it is available (None, the default).
    """
    relaxed = RelaxedTask(task)
    core = _core(relaxed, compiled)
    if core is not None:
        return core.hmax
    cost = relaxed.cost

    def h(state: int) -> float:
        return relaxed.hmax(state, cost)[0][relaxed.goal_fact]

    return h


def lmcut_heuristic(task: StripsTask, compiled: bool | None = None) -> Heuristic:
    """Return the admissible LM-cut heuristic (Helmert & Domshlak 2009) of ``task``.

    ``compiled`` chooses the compiled core or the Python code as for :func:`hmax_heuristic`;
    both compute the same values.

    As in Fast Downward, h_max is computed in full once per state; after each cut only
    the facts whose cost drops are updated.

    The cut is taken as every reached operator whose supporter lies outside the goal zone
    and that adds a fact inside it, without the usual forward search for the supporters
    reachable from the state around the zone. That set contains the standard cut, and it
    is a landmark by the same argument (the first operator of any relaxed plan to reach
    the zone is in it), so the cost partitioning stays admissible. It is usually the
    very same set: on 300 random states h is unchanged on logistics and 0.5-2% lower in
    total on blocks and depot, while an evaluation runs about 2.5x faster.
    """
    relaxed = RelaxedTask(task)
    core = _core(relaxed, compiled)
    if core is not None:
        return core.lmcut
    return _python_lmcut(relaxed)


def _python_lmcut(relaxed: RelaxedTask) -> Heuristic:
    """Return LM-cut on ``relaxed``, in Python (the compiled core mirrors this code)."""
    base_cost = relaxed.cost
    goal_fact, num_facts = relaxed.goal_fact, relaxed.num_facts
    num_ops = len(base_cost)
    achievers, pre_of, pre, add = relaxed.achievers, relaxed.pre_of, relaxed.pre, relaxed.add
    split, copies, origin = relaxed.split, relaxed.copies, relaxed.origin
    pop, push = heapq.heappop, heapq.heappush

    def h(state: int) -> float:
        cost = base_cost[:]
        fact_cost, supporter, supporter_cost = relaxed.hmax(state, cost)
        if fact_cost[goal_fact] == INFINITY:
            return INFINITY
        total = 0
        while fact_cost[goal_fact] != 0:
            # Goal zone: facts from which the goal is reached by zero-cost justification edges.
            zone = bytearray(num_facts)
            zone[goal_fact] = 1
            zone_facts = [goal_fact]
            stack = [goal_fact]
            while stack:
                f = stack.pop()
                for o in achievers[f]:
                    p = supporter[o]
                    if p >= 0 and cost[o] == 0 and not zone[p]:
                        zone[p] = 1
                        zone_facts.append(p)
                        stack.append(p)
            # The cut: reached operators that enter the goal zone from outside it.
            cut = []
            in_cut = bytearray(num_ops)
            for f in zone_facts:
                for o in achievers[f]:
                    p = supporter[o]
                    if p >= 0 and not zone[p] and not in_cut[o]:
                        in_cut[o] = 1
                        cut.append(o)
            landmark = min(cost[o] for o in cut)
            total += landmark
            if split:
                # The copies of an operator share its cost: lower it in all of them once.
                cut = list(dict.fromkeys(c for o in cut for c in copies[origin[o]]))
            # Lower the cut's costs and propagate the decrease through h_max.
            heap = []
            for o in cut:
                cost[o] -= landmark
                if supporter[o] < 0:
                    continue
                reached = supporter_cost[o] + cost[o]
                for e in add[o]:
                    if reached < fact_cost[e]:
                        fact_cost[e] = reached
                        push(heap, (reached, e))
            while heap:
                c, f = pop(heap)
                if c > fact_cost[f]:
                    continue
                for o in pre_of[f]:
                    if supporter[o] != f or supporter_cost[o] <= c:
                        continue
                    old = supporter_cost[o]
                    best, best_cost = f, c
                    for p in pre[o]:
                        if fact_cost[p] > best_cost:
                            best, best_cost = p, fact_cost[p]
                    supporter[o] = best
                    supporter_cost[o] = best_cost
                    if best_cost != old:
                        reached = best_cost + cost[o]
                        for e in add[o]:
                            if reached < fact_cost[e]:
                                fact_cost[e] = reached
                                push(heap, (reached, e))
        return total

    return h


def hadd_heuristic(task: StripsTask) -> Heuristic:
    """Return the (inadmissible) additive heuristic of ``task``."""
    relaxed = RelaxedTask(task)

    def h(state: int) -> float:
        return relaxed.hadd(state)[0][relaxed.goal_fact]

    return h


def hff_heuristic(task: StripsTask) -> Heuristic:
    """Return the (inadmissible) FF heuristic: the cost of a relaxed plan built on h_add."""
    relaxed = RelaxedTask(task)
    goal_fact, pre, cost, origin = relaxed.goal_fact, relaxed.pre, relaxed.cost, relaxed.origin

    def h(state: int) -> float:
        fact_cost, supporter = relaxed.hadd(state)
        if fact_cost[goal_fact] == INFINITY:
            return INFINITY
        chosen = set()
        stack = [goal_fact]
        while stack:
            o = supporter[stack.pop()]
            if o < 0 or o in chosen:
                continue
            chosen.add(o)
            stack.extend(f for f in pre[o] if fact_cost[f] > 0)
        # An operator is paid once however many of its relaxed copies the plan uses.
        return sum(cost[relaxed.copies[k][0]] for k in {origin[o] for o in chosen})

    return h


# -- the compiled core ------------------------------------------------------------------------

#: The C source of the compiled core of h_max and LM-cut.
CORE_SOURCE = Path(__file__).with_name("lmcut.c")
#: Set to ``1`` to plan with the Python code only.
PURE_PYTHON_ENV = "ATR_TAMP_PURE_PYTHON"


@functools.cache
def compiled_core() -> ctypes.CDLL | None:
    """Return the compiled core of h_max and LM-cut, building it on first use; None if absent.

    ``lmcut.c`` is compiled with the C compiler (``$CC``, else ``cc``) into the package's
    ``__pycache__`` folder (or atr-tamp's cache folder when that is not writable), named by
    a hash of the source and the platform, and loaded from there by later processes. Where
    there is no compiler (or ``ATR_TAMP_PURE_PYTHON=1``), the heuristics run in Python:
    the same values, about 10x slower.
    """
    if os.environ.get(PURE_PYTHON_ENV) == "1" or os.name == "nt":
        return None
    try:
        source = CORE_SOURCE.read_bytes()
    except OSError:
        return None
    tag = zlib.crc32(source + f"{os.uname().machine}-{sys.platform}".encode())
    name = f"lmcut-{tag:08x}-{len(source)}.so"
    folders = [CORE_SOURCE.parent / "__pycache__"]
    for folder in folders:
        if (folder / name).is_file():
            return _load_core(folder / name)
    from atr_tamp.suites import cache_dir  # only when the package's folder is read-only

    folders.append(cache_dir() / "compiled")
    if (folders[1] / name).is_file():
        return _load_core(folders[1] / name)
    return _build_core(folders, name)


def _build_core(folders: list[Path], name: str) -> ctypes.CDLL | None:
    """Compile ``lmcut.c`` into the first folder that takes it; None without a compiler."""
    import shutil
    import subprocess
    import tempfile

    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        return None
    for folder in folders:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=folder) as work:
                built = Path(work) / name
                subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(built),
                                str(CORE_SOURCE)], check=True, capture_output=True, timeout=120)
                os.replace(built, folder / name)
            return _load_core(folder / name)
        except (OSError, subprocess.SubprocessError):
            continue
    return None


def _load_core(path: Path) -> ctypes.CDLL | None:
    """Load the compiled core and declare its functions; None if it cannot be loaded."""
    try:
        lib = ctypes.CDLL(str(path))
    except OSError:
        return None
    pointer, integer = ctypes.c_void_p, ctypes.c_int
    lib.atr_task_new.restype = pointer
    lib.atr_task_new.argtypes = [integer] * 6 + [pointer] * 11 + [integer, pointer]
    lib.atr_task_free.argtypes = [pointer]
    # The evaluations are called per state: without argtypes (their arguments are already
    # a c_void_p, bytes and an int) a call costs a third less.
    for name in ("atr_hmax", "atr_lmcut"):
        function = getattr(ctypes.CDLL(str(path)), name)
        function.restype = ctypes.c_int64
        setattr(lib, f"{name}_raw", function)
    return lib


def _flat(lists: list[list[int]] | list[tuple[int, ...]]) -> tuple[array, array]:
    """Return lists of integers as (start offsets, concatenated values) arrays."""
    starts, values = array("i", [0]), array("i")
    for items in lists:
        values.extend(items)
        starts.append(len(values))
    return starts, values


class _CompiledTask:
    """A relaxed task held by the compiled core; ``hmax`` and ``lmcut`` evaluate states."""

    def __init__(self, relaxed: RelaxedTask, lib: ctypes.CDLL) -> None:
        arrays = [*_flat(relaxed.pre), *_flat(relaxed.add), *_flat(relaxed.pre_of),
                  *_flat(relaxed.achievers), *_flat(relaxed.copies)]
        self._keep = [*arrays, array("i", relaxed.origin), array("q", relaxed.cost)]
        address = [buffer.buffer_info()[0] for buffer in self._keep]
        handle = lib.atr_task_new(
            relaxed.num_facts, len(relaxed.pre), relaxed.always_fact, relaxed.goal_fact,
            relaxed.goal_operator, int(relaxed.split), *address[:11], len(relaxed.copies),
            address[11])
        weakref.finalize(self, lib.atr_task_free, handle)
        size = (relaxed.always_fact + 7) // 8 or 1
        self.hmax = _evaluator(lib.atr_hmax_raw, ctypes.c_void_p(handle), size, self)
        self.lmcut = _evaluator(lib.atr_lmcut_raw, ctypes.c_void_p(handle), size, self)


def _evaluator(function: Callable, handle: ctypes.c_void_p, size: int,
               owner: _CompiledTask) -> Heuristic:
    """Return the heuristic that evaluates a state with the compiled ``function``."""
    def h(state: int) -> float:
        value = function(handle, state.to_bytes(size, "little"), size)
        return INFINITY if value < 0 else value

    h.owner = owner  # type: ignore[attr-defined]  # keeps the task's arrays alive
    return h


def _core(relaxed: RelaxedTask, compiled: bool | None) -> _CompiledTask | None:
    """Return the compiled core's task for ``relaxed`` as ``compiled`` asks, or None."""
    if compiled is False:
        return None
    lib = compiled_core()
    if lib is None:
        if compiled:
            raise RuntimeError("the compiled core of the heuristics is not available (no C "
                               "compiler, or ATR_TAMP_PURE_PYTHON=1)")
        return None
    return _CompiledTask(relaxed, lib)


#: Heuristic factories by name.
HEURISTICS: dict[str, Callable[[StripsTask], Heuristic]] = {
    "lmcut": lmcut_heuristic,
    "hmax": hmax_heuristic,
    "hadd": hadd_heuristic,
    "hff": hff_heuristic,
}
#: Heuristics that never overestimate, so A* with them returns optimal plans.
ADMISSIBLE = frozenset({"lmcut", "hmax"})
