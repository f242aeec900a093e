"""Object symmetries of a ground task, for search over orbits of states.

Two objects are interchangeable when swapping their names maps the initial state, the
goal and the set of operators onto themselves (in gripper, every ball is like every
other). Swaps that are symmetries generate, within each class of interchangeable objects,
every permutation of the class. A search may then store one representative per set of
symmetric states: ``Symmetries.canonical`` sorts each class's objects by what holds of
them and renames them in that order. Every representative is the image of its state under
a symmetry, so goal distances are preserved and A* stays optimal; the renaming used is
returned too, so that a plan found among representatives can be mapped back to real
operators (``Symmetries.real_plan``).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

from atr_tamp.grounding import Operator, StripsTask, bits
from atr_tamp.limits import UNLIMITED, Limits

Atom = tuple[str, ...]
Renaming = tuple[tuple[str, str], ...]

#: Largest number of (object pair x (fact + operator)) checks spent looking for symmetries.
DETECTION_BUDGET = 400_000


@dataclass(frozen=True)
class _Class:
    """Interchangeable objects and, for each, the facts that mention it."""

    objects: tuple[str, ...]
    mentions: tuple[tuple[tuple[int, int], ...], ...]
    """Per object: (fact bit mask, pattern id) for each fact that mentions it."""


class Symmetries:
    """The interchangeable-object classes of one task and their canonical renaming."""

    def __init__(self, task: StripsTask, classes: Sequence[Sequence[str]],
                 limits: Limits = UNLIMITED) -> None:
        self.task = task
        self.index = {fact: i for i, fact in enumerate(task.facts)}
        members = {obj: (c, k) for c, cls in enumerate(classes) for k, obj in enumerate(cls)}
        mentions: list[list[list[tuple[int, int]]]] = [[[] for _ in cls] for cls in classes]
        patterns: dict[tuple, int] = {}
        for i, fact in enumerate(task.facts):
            limits.tick("symmetry detection")
            for obj in dict.fromkeys(fact[1:]):
                if obj in members:
                    c, k = members[obj]
                    pattern = (fact[0], *("*" if a == obj else a for a in fact[1:]))
                    mentions[c][k].append((1 << i, patterns.setdefault(pattern, len(patterns))))
        built = [_Class(tuple(cls), tuple(map(tuple, mentions[c])))
                 for c, cls in enumerate(classes)]
        self.classes = tuple(built)
        self._by_key: dict[tuple[str, tuple[str, ...]], list[Operator]] = defaultdict(list)
        for op in task.operators:
            self._by_key[(op.name, op.args)].append(op)
        self._rename_cache: dict[tuple[int, Renaming], int] = {}

    def __bool__(self) -> bool:
        return bool(self.classes)

    def canonical(self, state: int) -> tuple[int, Renaming]:
        """Return the representative of ``state``'s orbit and the renaming that made it.

        The renaming maps each moved object to the name it has in the representative.
        """
        renaming: list[tuple[str, str]] = []
        for cls in self.classes:
            signatures = [
                tuple(sorted(pattern for bit, pattern in mentions if state & bit))
                for mentions in cls.mentions
            ]
            order = sorted(range(len(cls.objects)), key=signatures.__getitem__)
            for slot, position in enumerate(order):
                if position != slot:
                    renaming.append((cls.objects[position], cls.objects[slot]))
        if not renaming:
            return state, ()
        key = tuple(renaming)
        return self.rename_state(state, key), key

    def rename_state(self, state: int, renaming: Renaming) -> int:
        """Return ``state`` with its objects renamed."""
        mapping = dict(renaming)
        result = 0
        facts, index = self.task.facts, self.index
        for i in bits(state):
            fact = facts[i]
            if any(a in mapping for a in fact[1:]):
                fact = (fact[0], *(mapping.get(a, a) for a in fact[1:]))
                i = index[fact]
            result |= 1 << i
        return result

    def real_plan(self, start: Renaming,
                  steps: Sequence[tuple[Operator, Renaming]]) -> list[Operator]:
        """Map a plan over representatives back to operators applicable from the real start.

        ``start`` is the renaming that canonicalised the initial state; ``steps`` holds
        each operator applied to a representative and the renaming that canonicalised its
        result.

        Raises:
            RuntimeError: if an operator cannot be mapped (a bug, not bad input).
        """
        names = [obj for cls in self.classes for obj in cls.objects]
        # inverse: names in the current representative -> names in the real state.
        inverse = {new: old for old, new in start}
        state = self.task.init
        plan = []
        for op, renaming in steps:
            args = tuple(inverse.get(a, a) for a in op.args)
            candidates = [o for o in self._by_key.get((op.name, args), ())
                          if o.applicable(state)]
            if not candidates:
                raise RuntimeError(f"cannot map {op.name}{op.args} back to the real state")
            real = candidates[0]
            plan.append(real)
            state = real.apply(state)
            # The next representative renamed the operator's result: compose the inverses.
            step_inverse = {new: old for old, new in renaming}
            composed = {}
            for name in names:
                before = step_inverse.get(name, name)
                composed[name] = inverse.get(before, before)
            inverse = composed
        return plan


def _swap(fact: Atom, a: str, b: str) -> Atom:
    return (fact[0], *(b if x == a else a if x == b else x for x in fact[1:]))


def _is_symmetry(task: StripsTask, index: dict[Atom, int], ops: dict, a: str, b: str,
                 mentions: dict[str, int], limits: Limits = UNLIMITED) -> bool:
    """Return whether swapping objects ``a`` and ``b`` maps the task onto itself.

    ``mentions`` holds, per object, the mask of the facts that mention it: only those
    facts move under the swap.
    """
    touched = mentions.get(a, 0) | mentions.get(b, 0)
    permutation = {}
    for i in bits(touched):
        image = index.get(_swap(task.facts[i], a, b))
        if image is None:
            return False
        permutation[i] = image

    def image(mask: int) -> int:
        moved = mask & touched
        if not moved:
            return mask
        result = mask ^ moved
        for i in bits(moved):
            result |= 1 << permutation[i]
        return result

    if image(task.init) != task.init or image(task.goal) != task.goal:
        return False
    if image(task.goal_neg) != task.goal_neg:
        return False
    for op in task.operators:
        limits.tick("symmetry detection")
        args = tuple(b if x == a else a if x == b else x for x in op.args)
        mentioned = op.pre | op.neg | op.add | op.delete
        for effect in op.effects:
            mentioned |= effect[0] | effect[1] | effect[2] | effect[3]
        if args == op.args and not mentioned & touched:
            continue
        mapped = (image(op.pre), image(op.neg), image(op.add), image(op.delete), op.cost,
                  frozenset(tuple(map(image, effect)) for effect in op.effects))
        if mapped not in ops.get((op.name, args), ()):
            return False
    return True


def find_symmetries(task: StripsTask, limits: Limits | None = None) -> Symmetries:
    """Return the classes of interchangeable objects of ``task`` (possibly none).

    Raises:
        LimitReached: if ``limits`` (time, memory) are reached first.
    """
    limits = limits or UNLIMITED
    if task.goal >> len(task.facts):
        return Symmetries(task, [])  # grounding marked the goal unreachable: nothing to gain
    index = {fact: i for i, fact in enumerate(task.facts)}
    ops: dict[tuple[str, tuple[str, ...]], set] = defaultdict(set)
    for op in task.operators:
        ops[(op.name, op.args)].add((op.pre, op.neg, op.add, op.delete, op.cost,
                                     frozenset(op.effects)))
    # Objects can only be interchangeable if they occur alike: group by a cheap profile.
    profile: dict[str, list] = defaultdict(lambda: [0, 0, 0, defaultdict(int)])
    init, goal = set(bits(task.init)), set(bits(task.goal))
    mentions: dict[str, int] = defaultdict(int)
    for fact, i in index.items():
        for position, obj in enumerate(fact[1:]):
            mentions[obj] |= 1 << i
            entry = profile[obj]
            entry[0] += 1
            entry[1] += i in init
            entry[2] += i in goal
            entry[3][(fact[0], position)] += 1
    for op in task.operators:
        for position, obj in enumerate(op.args):
            profile[obj][3][(op.name, position, "op")] += 1
    groups: dict[tuple, list[str]] = defaultdict(list)
    for obj, (count, in_init, in_goal, roles) in profile.items():
        groups[(count, in_init, in_goal, tuple(sorted(roles.items())))].append(obj)
    budget = DETECTION_BUDGET
    work = len(task.facts) + len(task.operators)  # what checking one pair costs
    classes = []
    for members in groups.values():
        pending = sorted(members)
        while len(pending) > 1:
            first, rest = pending[0], pending[1:]
            if budget < work * len(rest):
                return Symmetries(task, classes, limits)
            budget -= work * len(rest)
            same = []
            for other in rest:
                limits.check("symmetry detection")
                if _is_symmetry(task, index, ops, first, other, mentions, limits):
                    same.append(other)
            if same:
                classes.append((first, *same))
            pending = [other for other in rest if other not in same]
    return Symmetries(task, classes, limits)
