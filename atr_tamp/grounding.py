"""Ground a lifted PDDL task into a STRIPS task the search can use.

Grounding is driven by relaxed reachability: an action instance is created only when
the positive atoms of its precondition are reachable when deletes are ignored, so the
Cartesian product of parameter bindings is never built. Along the way:

* static atoms (predicates no action changes) and equalities are decided at grounding
  time and vanish from preconditions;
* quantifiers expand over the typed objects of the problem;
* a precondition with disjunctions is split into one operator per disjunct (its
  disjunctive normal form); a disjunctive goal becomes zero-cost goal operators;
* universal effects expand; conditional effects whose condition is static are decided,
  and those whose condition changes during a plan become conditional effects of the
  operator (condition and effect bitmasks, split per disjunct of the condition), tested
  in the state the operator is applied in;
* an action's cost is what its ``(increase (total-cost) ...)`` adds (a number, or a static
  function's value from the problem's ``:init``) when the problem minimises the total cost,
  0 without a cost effect, and 1 for every action when the problem has no metric;
* quantified subformulas and universal effects are expanded once per value of the
  parameters they depend on, and the reachability fixpoint joins on atoms indexed by
  argument, revisiting an action only when a predicate it mentions gains atoms.

The result (``StripsTask``) holds facts as bit positions, so a state is one Python int.
"""

from __future__ import annotations

import functools
import itertools
from collections import defaultdict, deque
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

from pddlpy import pddl as _pp

from atr_tamp.limits import UNLIMITED, Limits
from atr_tamp.pddl import TOTAL_COST, Domain, PDDLError, Problem

Atom = tuple[str, ...]

#: Name given to the artificial operators that achieve a disjunctive goal.
GOAL_OPERATOR = "__goal__"
#: The most disjuncts a precondition or goal may have in disjunctive normal form.
MAX_DISJUNCTS = 100_000


#: A conditional effect: (condition facts, forbidden facts, added facts, deleted facts).
Effect = tuple[int, int, int, int]


@dataclass(frozen=True)
class Operator:
    """A ground STRIPS operator; preconditions and effects are fact bitmasks.

    ``effects`` holds the conditional effects: each adds and deletes its facts when its
    condition holds in the state the operator is applied in.
    """

    name: str
    args: tuple[str, ...]
    pre: int
    neg: int
    add: int
    delete: int
    cost: int = 1
    effects: tuple[Effect, ...] = ()

    def applicable(self, state: int) -> bool:
        """Return whether the operator applies in ``state``."""
        return state & self.pre == self.pre and not state & self.neg

    def apply(self, state: int) -> int:
        """Return the successor of ``state`` (deletes first, then adds)."""
        if not self.effects:
            return (state & ~self.delete) | self.add
        add, delete = self.add, self.delete
        for condition, forbidden, added, deleted in self.effects:
            if state & condition == condition and not state & forbidden:
                add |= added
                delete |= deleted
        return (state & ~delete) | add

    @property
    def is_goal_operator(self) -> bool:
        """Return whether this is an artificial goal-achieving operator."""
        return self.name == GOAL_OPERATOR


@dataclass(frozen=True)
class StripsTask:
    """A ground task: facts, initial state, goal and operators.

    ``goal`` and ``goal_neg`` are bitmasks of facts that must be true and false.
    """

    facts: tuple[Atom, ...]
    init: int
    goal: int
    goal_neg: int
    operators: tuple[Operator, ...]

    def goal_reached(self, state: int) -> bool:
        """Return whether ``state`` satisfies the goal."""
        return state & self.goal == self.goal and not state & self.goal_neg

    def successors(self, state: int) -> Iterator[tuple[Operator, int]]:
        """Yield ``(operator, successor)`` for every operator applicable in ``state``."""
        for op in self.operators:
            if state & op.pre == op.pre and not state & op.neg:
                yield op, op.apply(state)

    def atoms(self, state: int) -> frozenset[Atom]:
        """Return the ground atoms true in ``state``."""
        return frozenset(self.facts[i] for i in bits(state))


def bits(mask: int) -> Iterator[int]:
    """Yield the positions of the set bits of ``mask`` in increasing order."""
    while mask:
        low = mask & -mask
        yield low.bit_length() - 1
        mask ^= low


# ---------------------------------------------------------------------------------------
# Lifted formulas in a compact tuple form. pddlpy's trees are converted once per action.
#   ("true",) ("false",) ("atom", pred, args) ("eq", a, b) ("not", f) ("and", fs) ("or", fs)
#   ("exists", vars, f) ("forall", vars, f)           vars: ((name, type), ...)
# Effects become a flat list of (quantified vars, condition or None, is_add, pred, args).
# ---------------------------------------------------------------------------------------

_TRUE = ("true",)
_FALSE = ("false",)


def _formula(node) -> tuple:
    """Convert a pddlpy condition tree into the tuple form."""
    if node is None:
        return _TRUE
    if isinstance(node, _pp.Lit):
        pred, *args = (str(t).lower() for t in node.atom.predicate)
        return ("atom", pred, tuple(args))
    if isinstance(node, _pp.Not):
        return ("not", _formula(node.child))
    if isinstance(node, _pp.And):
        return ("and", tuple(_formula(c) for c in node.children))
    if isinstance(node, _pp.Or):
        return ("or", tuple(_formula(c) for c in node.children))
    if isinstance(node, _pp.Equality):
        return ("eq", node.left.lower(), node.right.lower())
    if isinstance(node, (_pp.Exists, _pp.Forall)):
        kind = "exists" if isinstance(node, _pp.Exists) else "forall"
        variables = tuple((v.lower(), t.lower() if t else None) for v, t in node.varlist.items())
        return (kind, variables, _formula(node.body))
    raise PDDLError(None, None, f"unsupported condition {node!r} (numeric conditions are not "
                    "supported by the built-in planner; try --planner fast-downward)")


def _effects(node, variables=(), condition=None) -> list[tuple]:
    """Flatten a pddlpy effect tree into (vars, condition, is_add, pred, args) leaves."""
    if node is None:
        return []
    if isinstance(node, _pp.AddDel):
        pred, *args = (str(t).lower() for t in node.atom.predicate)
        return [(variables, condition, node.add, pred, tuple(args))]
    if isinstance(node, _pp.EffAnd):
        return [leaf for child in node.children for leaf in _effects(child, variables, condition)]
    if isinstance(node, _pp.When):
        cond = _formula(node.condition)
        if condition is not None:
            cond = ("and", (condition, cond))
        return _effects(node.effect, variables, cond)
    if isinstance(node, _pp.Universal):
        extra = tuple((v.lower(), t.lower() if t else None) for v, t in node.varlist.items())
        return _effects(node.effect, variables + extra, condition)
    if isinstance(node, _pp.NumEff) and node.effect.head.head == (TOTAL_COST,):
        return []  # the action's cost: Action.cost
    raise PDDLError(None, None, f"unsupported effect {node!r} (numeric effects are not "
                    "supported by the built-in planner; try --planner fast-downward)")


@functools.lru_cache(maxsize=64)
def _lifted_effects(domain: Domain) -> tuple[dict[str, tuple[tuple, ...]], frozenset[str]]:
    """Return each action's effect leaves and the static predicates, once per domain.

    Static predicates are those no action changes, so they need every action's effects.
    A domain is hashed by identity and never changes, so a task generator that grounds
    one action in many scenes converts its trees once.
    """
    effects = {name: tuple(_effects(action.effect)) for name, action in domain.actions.items()}
    changed = {leaf[3] for leaves in effects.values() for leaf in leaves}
    return effects, frozenset(domain.predicates) - changed


@functools.lru_cache(maxsize=1024)
def _precondition(domain: Domain, action: str) -> tuple:
    """Return an action's precondition in the tuple form, once per domain and action."""
    return _formula(domain.actions[action].precondition)


class _Grounder:
    """Grounding state for one (domain, problem) pair."""

    def __init__(self, domain: Domain, problem: Problem, only: str | None = None,
                 limits: Limits = UNLIMITED) -> None:
        self.domain = domain
        self.limits = limits
        self.problem = problem
        self.init = frozenset(problem.init)
        effects, self.static = _lifted_effects(domain)
        self.actions = {
            name: (action, _precondition(domain, name), effects[name])
            for name, action in domain.actions.items() if only in (None, name)
        }
        self._objects_by_type: dict[str | None, list[str]] = {}
        self._memo: dict[tuple, tuple] = {}
        self._truths: dict[tuple, bool] = {}
        self._free: dict[int, tuple[str, ...]] = {}
        self._object_sets: dict[str | None, frozenset[str]] = {}
        self._parameter_types: dict[str, dict[str, str | None]] = {}

    def objects_of_type(self, type_name: str | None) -> list[str]:
        """Return (cached) the objects that fit ``type_name``."""
        if type_name not in self._objects_by_type:
            self._objects_by_type[type_name] = self.problem.objects_of_type(
                self.domain, type_name)
        return self._objects_by_type[type_name]

    # -- simplification to negation normal form over fluent literals -------------------
    def simplify(self, formula: tuple, binding: Mapping[str, str], negate: bool = False) -> tuple:
        """Ground ``formula`` under ``binding`` into negation normal form.

        Quantifiers expand, static atoms and equalities are decided, and negations move
        down to ("pos", atom) / ("neg", atom) literals.
        """
        kind = formula[0]
        if kind == "atom":
            pred = formula[1]
            atom = (pred, *[binding.get(a, a) for a in formula[2]])
            if pred in self.static:
                return _TRUE if (atom in self.init) != negate else _FALSE
            return ("neg", atom) if negate else ("pos", atom)
        if kind == "not":
            return self.simplify(formula[1], binding, not negate)
        if kind in ("and", "or"):
            conjunctive = (kind == "and") != negate
            parts = [self.simplify(f, binding, negate) for f in formula[1]]
            return _junction("and" if conjunctive else "or", parts)
        if kind == "eq":
            holds = binding.get(formula[1], formula[1]) == binding.get(formula[2], formula[2])
            return _TRUE if holds != negate else _FALSE
        if kind in ("exists", "forall"):
            # A quantified subformula depends on few of the action's parameters (``nothing
            # is on ?i`` only on ?i), so many bindings share its expansion: memoise it.
            free = self._free_variables(formula)
            key = (id(formula), negate, *(binding.get(v) for v in free))
            cached = self._memo.get(key)
            if cached is None:
                cached = self._expand(formula, binding, negate)
                self._memo[key] = cached
            return cached
        if kind == "true":
            return _FALSE if negate else _TRUE
        if kind == "false":
            return _TRUE if negate else _FALSE
        raise AssertionError(f"unknown formula {formula!r}")

    def holds(self, formula: tuple, binding: Mapping[str, str]) -> bool:
        """Return whether a lifted formula holds in the initial state under ``binding``."""
        kind = formula[0]
        if kind == "atom":
            return (formula[1], *[binding.get(a, a) for a in formula[2]]) in self.init
        if kind == "not":
            return not self.holds(formula[1], binding)
        if kind == "and":
            return all(self.holds(f, binding) for f in formula[1])
        if kind == "or":
            return any(self.holds(f, binding) for f in formula[1])
        if kind == "eq":
            return binding.get(formula[1], formula[1]) == binding.get(formula[2], formula[2])
        if kind in ("exists", "forall"):
            # As in ``simplify``: the quantified formula depends on few of the bound
            # variables (``nothing is on ?i`` only on ?i), so bindings share its truth.
            key = (id(formula), *(binding.get(v) for v in self._free_variables(formula)))
            truth = self._truths.get(key)
            if truth is None:
                _, variables, body = formula
                names = [v for v, _ in variables]
                combos = itertools.product(*(self.objects_of_type(t) for _, t in variables))
                truths = (self.holds(body, {**binding, **dict(zip(names, combo, strict=True))})
                          for combo in combos)
                truth = any(truths) if kind == "exists" else all(truths)
                self._truths[key] = truth
            return truth
        return kind == "true"

    def _expand_effect(self, leaf: tuple, binding: Mapping[str, str]) -> tuple[Atom, ...]:
        """Return the atoms of an unconditional universal effect leaf under ``binding``."""
        variables, _, _, pred, args = leaf
        names = [v for v, _ in variables]
        domains = [self.objects_of_type(t) for _, t in variables]
        slots = [names.index(a) if a in names else -1 for a in args]
        fixed = [binding.get(a, a) for a in args]
        return tuple(
            (pred, *[combo[k] if k >= 0 else value for k, value in zip(slots, fixed, strict=True)])
            for combo in itertools.product(*domains)
        )

    def _expand(self, formula: tuple, binding: Mapping[str, str], negate: bool) -> tuple:
        """Expand a quantifier over the typed objects of its variables."""
        kind, variables, body = formula
        names = [v for v, _ in variables]
        domains = [self.objects_of_type(t) for _, t in variables]
        parts = []
        tick = self.limits.tick
        for combo in itertools.product(*domains):
            tick("grounding")
            inner = dict(binding)
            inner.update(zip(names, combo, strict=True))
            parts.append(self.simplify(body, inner, negate))
        conjunctive = (kind == "forall") != negate
        return _junction("and" if conjunctive else "or", parts)

    def _free_variables(self, formula: tuple) -> tuple[str, ...]:
        """Return (cached) the variables a lifted formula uses without binding them."""
        key = id(formula)
        if key not in self._free:
            self._free[key] = tuple(sorted(_free_variables(formula)))
        return self._free[key]

    # -- binding enumeration -----------------------------------------------------------
    def bindings(self, action, precondition: tuple, reachable: _Reachable):
        """Yield parameter bindings whose top-level positive atoms are reachable."""
        literals = self.join_literals(precondition)
        order = _join_order(literals, set())
        for partial in self.join([literals[k] for k in order], [{}], reachable):
            yield from self.complete(action, partial)

    def join_literals(self, precondition: tuple) -> list[tuple]:
        """Return the atoms of a precondition's top-level conjunction, which bindings join."""
        return [
            f for f in (precondition[1] if precondition[0] == "and" else (precondition,))
            if f[0] == "atom" and all(a.startswith("?") or a in self.problem.objects
                                      for a in f[2])
        ]

    def join(self, literals: list[tuple], partials: list[dict[str, str]],
             reachable: _Reachable) -> list[dict[str, str]]:
        """Extend ``partials`` by matching each literal, in order, with reachable atoms."""
        tick = self.limits.tick
        for _, pred, args in literals:
            extended = []
            for partial in partials:
                tick("grounding")
                for atom in reachable.matching(pred, args, partial):
                    binding = _unify(partial, args, atom[1:])
                    if binding is not None:
                        extended.append(binding)
            partials = extended
            if not partials:
                break
        return partials

    def complete(self, action, partial: dict[str, str]) -> Iterator[dict[str, str]]:
        """Yield the bindings of all parameters that extend ``partial`` and fit the types."""
        types = self._parameter_types.get(action.name)
        if types is None:
            types = {v.lower(): t.lower() if t else None for v, t in action.parameters}
            self._parameter_types[action.name] = types
        if any(not self._fits(partial[v], types[v]) for v in partial if v in types):
            return
        free = [v for v in types if v not in partial]
        tick = self.limits.tick
        for combo in itertools.product(*(self.objects_of_type(types[v]) for v in free)):
            tick("grounding")
            binding = dict(partial)
            binding.update(zip(free, combo, strict=True))
            yield binding

    def _fits(self, obj: str, type_name: str | None) -> bool:
        if type_name not in self._object_sets:
            self._object_sets[type_name] = frozenset(self.objects_of_type(type_name))
        return obj in self._object_sets[type_name]

    # -- effects -----------------------------------------------------------------------
    def ground_effects(self, leaves, binding) -> tuple[set[Atom], set[Atom], dict]:
        """Return the add and delete sets of an action instance and its conditional effects.

        The conditional effects map each condition that changes during a plan (a grounded
        formula in negation normal form) to the atoms it adds and deletes.
        """
        adds: set[Atom] = set()
        deletes: set[Atom] = set()
        conditional: dict[tuple, tuple[set[Atom], set[Atom]]] = {}
        for leaf in leaves:
            self.limits.tick("grounding")
            variables, condition, is_add, pred, args = leaf
            target = adds if is_add else deletes
            names = [v for v, _ in variables]
            if not names and condition is None:
                target.add((pred, *[binding.get(a, a) for a in args]))
                continue
            if condition is None:
                # A universal effect depends only on the parameters in its atom (``?i`` in
                # "every (on ?i ?x) is deleted"): expand it once per value of those.
                key = (id(leaf), *[binding.get(a) for a in args if a not in names])
                atoms = self._memo.get(key)
                if atoms is None:
                    atoms = self._expand_effect(leaf, binding)
                    self._memo[key] = atoms
                target.update(atoms)
                continue
            domains = [self.objects_of_type(t) for _, t in variables]
            slots = [names.index(a) if a in names else -1 for a in args]
            fixed = [binding.get(a, a) for a in args]
            for combo in itertools.product(*domains):
                self.limits.tick("grounding")
                full = dict(binding)
                full.update(zip(names, combo, strict=True))
                decided = self.simplify(condition, full)
                if decided == _FALSE:
                    continue
                atom = (pred, *[combo[k] if k >= 0 else value
                                for k, value in zip(slots, fixed, strict=True)])
                if decided == _TRUE:
                    target.add(atom)
                else:
                    conditional.setdefault(decided, (set(), set()))[0 if is_add else 1].add(atom)
        return adds, deletes, conditional

    def cost(self, action, binding: Mapping[str, str]) -> int:
        """Return the cost of an action instance (see the module docstring).

        Raises:
            PDDLError: if a static function's value is not given in the problem's ``:init``.
        """
        if not self.problem.cost_metric:
            return 1
        cost = action.cost
        if cost is None or isinstance(cost, int):
            return cost or 0
        term = (cost[0], *[binding.get(a, a) for a in cost[1:]])
        value = self.problem.values.get(term)
        if value is None:
            shown = "(" + " ".join(term) + ")"
            instance = f"({action.name} {' '.join(binding[v] for v, _ in action.parameters)})"
            raise PDDLError(self.problem.path, None, f"the cost {shown} of {instance} is not "
                            "given in :init; give it a value such as (= " + shown + " 1)")
        return value


def _free_variables(formula: tuple) -> set[str]:
    """Return the variables that occur free in a lifted formula."""
    kind = formula[0]
    if kind == "atom":
        return {a for a in formula[2] if a.startswith("?")}
    if kind == "eq":
        return {a for a in formula[1:] if a.startswith("?")}
    if kind == "not":
        return _free_variables(formula[1])
    if kind in ("and", "or"):
        return set().union(*(_free_variables(f) for f in formula[1]))
    if kind in ("exists", "forall"):
        return _free_variables(formula[2]) - {v for v, _ in formula[1]}
    return set()


class _Reachable:
    """Relaxed-reachable atoms, indexed by predicate and by (predicate, position, object)."""

    def __init__(self) -> None:
        self.by_predicate: dict[str, list[Atom]] = defaultdict(list)
        self.by_argument: dict[tuple[str, int, str], list[Atom]] = defaultdict(list)
        self.atoms: set[Atom] = set()

    def add(self, atom: Atom) -> bool:
        """Add an atom; return whether it was new."""
        if atom in self.atoms:
            return False
        self.atoms.add(atom)
        self.by_predicate[atom[0]].append(atom)
        for position, value in enumerate(atom[1:]):
            self.by_argument[(atom[0], position, value)].append(atom)
        return True

    def get(self, predicate: str, default=()):
        """Return the reachable atoms of a predicate."""
        return self.by_predicate.get(predicate, default)

    def count(self, predicate: str) -> int:
        """Return how many atoms of a predicate are reachable."""
        return len(self.by_predicate.get(predicate, ()))

    def matching(self, predicate: str, args: tuple[str, ...],
                 binding: Mapping[str, str]) -> list[Atom]:
        """Return candidate atoms for ``(predicate *args)``.

        They share the bound argument that the fewest atoms have.
        """
        best = self.by_predicate.get(predicate, [])
        for position, term in enumerate(args):
            value = binding.get(term) if term[0] == "?" else term
            if value is not None:
                bucket = self.by_argument.get((predicate, position, value), [])
                if len(bucket) < len(best):
                    best = bucket
                    if not best:
                        break
        return best


def _predicates(formula: tuple) -> set[str]:
    """Return the predicates a lifted formula mentions."""
    kind = formula[0]
    if kind == "atom":
        return {formula[1]}
    if kind == "not":
        return _predicates(formula[1])
    if kind in ("and", "or"):
        return set().union(*(_predicates(f) for f in formula[1]))
    if kind in ("exists", "forall"):
        return _predicates(formula[2])
    return set()


def _unify(partial: dict[str, str], pattern: tuple[str, ...], values: tuple[str, ...]):
    """Extend ``partial`` so that ``pattern`` matches ``values``; None if impossible."""
    if len(pattern) != len(values):
        return None
    binding = partial
    for term, value in zip(pattern, values, strict=True):
        if term.startswith("?"):
            bound = binding.get(term)
            if bound is None:
                if binding is partial:
                    binding = dict(partial)
                binding[term] = value
            elif bound != value:
                return None
        elif term != value:
            return None
    return binding


def _junction(kind: str, parts: list[tuple]) -> tuple:
    """Build an and/or node, flattening nested ones and folding constants."""
    absorbing, neutral = (_FALSE, _TRUE) if kind == "and" else (_TRUE, _FALSE)
    flat: list[tuple] = []
    for part in parts:
        if part == absorbing:
            return absorbing
        if part == neutral:
            continue
        if part[0] == kind:
            flat.extend(part[1])
        else:
            flat.append(part)
    if not flat:
        return neutral
    if len(flat) == 1:
        return flat[0]
    return (kind, tuple(flat))


def _dnf(formula: tuple, limits: Limits = UNLIMITED,
         ) -> list[tuple[frozenset[Atom], frozenset[Atom]]]:
    """Return the disjuncts (positive atoms, negative atoms) of an NNF formula.

    Contradictory disjuncts (an atom both required and forbidden) are dropped; the size of
    a disjunctive normal form can grow exponentially, so ``limits`` are checked as it grows.
    """
    kind = formula[0]
    if kind == "true":
        return [(frozenset(), frozenset())]
    if kind == "false":
        return []
    if kind == "pos":
        return [(frozenset([formula[1]]), frozenset())]
    if kind == "neg":
        return [(frozenset(), frozenset([formula[1]]))]
    if kind == "or":
        return _dedupe([d for f in formula[1] for d in _dnf(f, limits)], limits)
    if kind == "and":
        result = [(frozenset(), frozenset())]
        for f in formula[1]:
            options = _dnf(f, limits)
            limits.check("grounding")
            if len(result) * len(options) > MAX_DISJUNCTS:
                raise _TooManyDisjuncts
            result = [
                (pos | p, neg | n) for pos, neg in result for p, n in options
                if not (pos | p) & (neg | n)
            ]
            if not result:
                return []
        return _dedupe(result, limits)
    raise AssertionError(f"not in negation normal form: {formula!r}")


class _TooManyDisjuncts(Exception):
    """A formula has more than ``MAX_DISJUNCTS`` disjuncts in disjunctive normal form."""


def _too_many(path: str | None, what: str) -> PDDLError:
    """Return the error for a formula whose disjunctive normal form is too large."""
    return PDDLError(path, None, f"{what} has more than {MAX_DISJUNCTS} disjuncts in "
                     "disjunctive normal form, more than the built-in planner grounds; try "
                     "--planner fast-downward")


def _dedupe(disjuncts, limits: Limits = UNLIMITED):
    """Drop repeated disjuncts and those implied by a weaker one."""
    unique = list(dict.fromkeys(disjuncts))
    if len(unique) < 2:
        return unique
    kept = []
    for d in unique:
        limits.tick("grounding")
        if not any(o != d and o[0] <= d[0] and o[1] <= d[1] for o in unique):
            kept.append(d)
    return kept


def ground(domain: Domain, problem: Problem, limits: Limits | None = None) -> StripsTask:
    """Return the STRIPS task of ``problem`` with only relaxed-reachable operators.

    Raises:
        PDDLError: if the task uses a feature the built-in planner does not support.
        LimitReached: if ``limits`` (time, memory) are reached first.
    """
    limits = limits or UNLIMITED
    grounder = _Grounder(domain, problem, limits=limits)
    fluent_init = {a for a in problem.init if a[0] not in grounder.static}
    reached = _Reachability(grounder)
    reached.run(sorted(problem.init))
    known = reached.known
    try:
        goal = _dnf(grounder.simplify(_formula(problem.goal), {}), limits)
    except _TooManyDisjuncts:
        raise _too_many(problem.path, "the goal") from None
    goal_disjuncts = [d for d in goal if d[0] <= known]
    return _index(grounder, fluent_init, reached.instances, goal_disjuncts, known)


class _Reachability:
    """The relaxed reachability analysis that finds a task's action instances.

    Atoms are processed one at a time from a queue. When an atom is processed, each action
    whose precondition's top-level conjunction has an atom of its predicate joins it with
    the atoms processed before it, so that each binding is found once, when the last of
    its atoms is processed (semi-naive evaluation: a task whose reachable atoms grow over
    many steps, as sokoban's player walking its grid, is not re-enumerated at each step).
    A binding whose precondition (in disjunctive normal form) is not yet satisfiable waits
    on one missing atom per disjunct, and is checked again when that atom is reached.
    """

    def __init__(self, grounder: _Grounder) -> None:
        self.grounder = grounder
        self.known: set[Atom] = set()
        self.processed = _Reachable()
        self.queue: deque[Atom] = deque()
        self.instances: dict[tuple[str, tuple[str, ...]], list] = {}
        self.considered: set[tuple[str, tuple[str, ...]]] = set()
        self.waiting: dict[Atom, list[tuple[list, int]]] = defaultdict(list)
        self.literals: dict[str, list[tuple]] = {}
        self.orders: dict[tuple[str, int], list[tuple]] = {}
        self.triggers: dict[str, list[tuple[str, int]]] = defaultdict(list)
        for name, (_, precondition, _) in grounder.actions.items():
            literals = grounder.join_literals(precondition)
            self.literals[name] = literals
            for k, literal in enumerate(literals):
                self.triggers[literal[1]].append((name, k))
                bound = {a for a in literal[2] if a.startswith("?")}
                rest = [literals[i] for i in range(len(literals)) if i != k]
                self.orders[(name, k)] = [rest[i] for i in _join_order(rest, bound)]

    def run(self, init: Iterable[Atom]) -> None:
        """Reach ``init`` and everything the actions reach from it, in the relaxation."""
        for atom in init:
            self.reach(atom)
        grounder = self.grounder
        for name, (action, _, _) in grounder.actions.items():
            if not self.literals[name]:
                for binding in grounder.complete(action, {}):
                    self.consider(name, binding)
        tick = grounder.limits.tick
        while self.queue:
            tick("grounding")
            atom = self.queue.popleft()
            self.processed.add(atom)
            for entry, disjunct in self.waiting.pop(atom, ()):
                self.check(entry, disjunct)
            for name, k in self.triggers.get(atom[0], ()):
                partial = _unify({}, self.literals[name][k][2], atom[1:])
                if partial is None:
                    continue
                action = grounder.actions[name][0]
                for joined in grounder.join(self.orders[(name, k)], [partial], self.processed):
                    for binding in grounder.complete(action, joined):
                        self.consider(name, binding)

    def reach(self, atom: Atom) -> None:
        """Mark ``atom`` reached and queue it for processing."""
        if atom not in self.known:
            self.known.add(atom)
            self.queue.append(atom)

    def consider(self, name: str, binding: dict[str, str]) -> None:
        """Take a binding whose top-level atoms are reached: add it, or let it wait."""
        action, precondition, _ = self.grounder.actions[name]
        key = (name, tuple(binding[v.lower()] for v, _ in action.parameters))
        if key in self.considered:
            return
        self.considered.add(key)
        try:
            disjuncts = _dnf(self.grounder.simplify(precondition, binding),
                             self.grounder.limits)
        except _TooManyDisjuncts:
            instance = "(" + " ".join([name, *key[1]]) + ")"
            raise _too_many(self.grounder.domain.path, f"the precondition of {instance}"
                            ) from None
        entry = [key, disjuncts, binding, False]
        for index in range(len(disjuncts)):
            self.check(entry, index)

    def check(self, entry: list, index: int) -> None:
        """Add the instance of ``entry`` if its disjunct ``index`` holds, else wait on it."""
        key, disjuncts, binding, active = entry
        if active:
            return
        missing = next((atom for atom in disjuncts[index][0] if atom not in self.known), None)
        if missing is not None:
            self.waiting[missing].append((entry, index))
            return
        entry[3] = True
        name = key[0]
        action, _, leaves = self.grounder.actions[name]
        adds, deletes, conditional = self.grounder.ground_effects(leaves, binding)
        self.instances[key] = [disjuncts, adds, deletes, conditional,
                               self.grounder.cost(action, binding)]
        # Relaxed reachability takes every conditional effect as one that may fire.
        for atom in itertools.chain(adds, *(a for a, _ in conditional.values())):
            self.reach(atom)


def _join_order(literals: list[tuple], bound: set[str]) -> list[int]:
    """Return an order to join ``literals`` in: next, the one with the most bound arguments."""
    bound = set(bound)
    order: list[int] = []
    left = list(range(len(literals)))
    while left:
        def unbound(k: int) -> tuple[int, int]:
            args = literals[k][2]
            return (sum(a.startswith("?") and a not in bound for a in args), -len(args))

        best = min(left, key=unbound)
        order.append(best)
        left.remove(best)
        bound.update(a for a in literals[best][2] if a.startswith("?"))
    return order


def applicable_groundings(domain: Domain, problem: Problem, action: str,
                          ) -> list[tuple[str, ...]]:
    """Return, sorted, the arguments of every grounding of ``action`` applicable initially.

    Unlike :func:`ground`, this grounds one action against the initial state alone (no
    relaxed fixpoint) and evaluates its precondition directly in that state, which is
    what a task generator asks of every scene it draws: measured on 1000 random scenes
    of the four skills, about 6x faster than the full grounding, and 1.5x faster than
    simplifying the precondition into disjunctive normal form first.

    Raises:
        KeyError: if the domain has no such action.
    """
    grounder = _Grounder(domain, problem, only=action)
    if action not in grounder.actions:
        raise KeyError(f"the domain {domain.name!r} has no action {action!r}")
    lifted, precondition, _ = grounder.actions[action]
    state = _Reachable()
    for atom in problem.init:
        state.add(atom)
    found = {tuple(binding[v.lower()] for v, _ in lifted.parameters)
             for binding in grounder.bindings(lifted, precondition, state)
             if grounder.holds(precondition, binding)}
    return sorted(found)


def ground_effect(domain: Domain, problem: Problem, action: str, args: tuple[str, ...]
                  ) -> tuple[frozenset[Atom], frozenset[Atom]]:
    """Return the add and delete sets of the instance ``(action *args)`` in the initial state.

    Universal effects expand over the problem's objects; a conditional effect counts
    when its condition holds initially.

    Raises:
        KeyError: if the domain has no such action.
        ValueError: if ``args`` does not give one object per parameter.
    """
    return ground_effects(domain, problem, action, [args])[0]


def ground_effects(domain: Domain, problem: Problem, action: str,
                   instances: Iterable[tuple[str, ...]]
                   ) -> list[tuple[frozenset[Atom], frozenset[Atom]]]:
    """Return :func:`ground_effect` of each argument tuple, grounding the problem once.

    Raises:
        KeyError: if the domain has no such action.
        ValueError: if an argument tuple does not give one object per parameter.
    """
    grounder = _Grounder(domain, problem, only=action)
    if action not in grounder.actions:
        raise KeyError(f"the domain {domain.name!r} has no action {action!r}")
    lifted, _, leaves = grounder.actions[action]
    variables = [v.lower() for v, _ in lifted.parameters]
    effects = []
    for args in instances:
        if len(args) != len(variables):
            raise ValueError(f"{action} takes {len(variables)} arguments, got {len(args)}")
        binding = dict(zip(variables, args, strict=True))
        adds: set[Atom] = set()
        deletes: set[Atom] = set()
        for variables_of_leaf, condition, is_add, pred, leaf_args in leaves:
            names = [v for v, _ in variables_of_leaf]
            domains = [grounder.objects_of_type(t) for _, t in variables_of_leaf]
            for combo in itertools.product(*domains):
                full = {**binding, **dict(zip(names, combo, strict=True))}
                if condition is not None and not grounder.holds(condition, full):
                    continue
                (adds if is_add else deletes).add((pred, *[full.get(a, a) for a in leaf_args]))
        effects.append((frozenset(adds), frozenset(deletes - adds)))
    return effects


def effect_leaves(action) -> list[tuple]:
    """Return a lifted action's effects as ``(variables, condition, is_add, predicate, args)``.

    ``variables`` are the universally quantified ``(name, type)`` pairs around the
    effect, ``condition`` the ``when`` condition in the tuple form of ``_formula`` (None
    when unconditional); names are lowercase.
    """
    return _effects(action.effect)


def precondition_formula(action) -> tuple:
    """Return a lifted action's precondition in the tuple form of ``_formula``."""
    return _formula(action.precondition)


def _index(grounder, fluent_init, instances, goal_disjuncts, known) -> StripsTask:
    """Number the fluent facts and build bitmask operators."""
    limits = grounder.limits
    relevant: set[Atom] = set(fluent_init)
    for instance in instances.values():
        disjuncts, adds, _, conditional, _ = instance
        # The conditional effects in disjunctive normal form, reachable ones only.
        try:
            instance[3] = [(pos, neg, cadds, cdels) for condition, (cadds, cdels) in
                           conditional.items() for pos, neg in _dnf(condition, limits)
                           if pos <= known]
        except _TooManyDisjuncts:
            raise _too_many(grounder.domain.path, "a conditional effect's condition") from None
        for pos, neg in disjuncts:
            relevant |= pos | neg
        relevant |= adds
        for pos, neg, cadds, _ in instance[3]:
            relevant |= pos | neg | cadds
    for pos, neg in goal_disjuncts:
        relevant |= pos | neg
    relevant = {a for a in relevant if a[0] not in grounder.static}
    facts = sorted(relevant)
    goal_fact = None
    if len(goal_disjuncts) > 1:
        goal_fact = ("__goal-reached__",)
        facts.append(goal_fact)
    index = {atom: i for i, atom in enumerate(facts)}

    def mask(atoms: Iterable[Atom]) -> int:
        value = 0
        for atom in atoms:
            i = index.get(atom)
            if i is not None:
                value |= 1 << i
        return value

    operators = []
    for (name, args), (disjuncts, adds, deletes, conditional, cost) in sorted(instances.items()):
        limits.tick("grounding")
        # Keep only the disjuncts whose positive atoms turned out reachable.
        for pos, neg in disjuncts:
            if not pos <= known:
                continue
            add, delete, effects = _conditional_effects(pos, neg, set(adds), set(deletes),
                                                        conditional)
            operators.append(Operator(name, args, mask(pos), mask(neg), mask(add),
                                      mask(delete - add), cost,
                                      tuple((mask(c), mask(f), mask(a), mask(d - add))
                                            for c, f, a, d in effects)))
    if not goal_disjuncts:
        goal, goal_neg = 1 << len(facts), 0  # a fact no operator adds: unsolvable
    elif goal_fact is None:
        goal, goal_neg = mask(goal_disjuncts[0][0]), mask(goal_disjuncts[0][1])
    else:
        goal, goal_neg = mask([goal_fact]), 0
        for pos, neg in goal_disjuncts:
            operators.append(Operator(GOAL_OPERATOR, (), mask(pos), mask(neg),
                                      mask([goal_fact]), 0, cost=0))
    return StripsTask(
        facts=tuple(facts),
        init=mask(fluent_init),
        goal=goal,
        goal_neg=goal_neg,
        operators=tuple(operators),
    )


def _conditional_effects(pos: frozenset[Atom], neg: frozenset[Atom], adds: set[Atom],
                         deletes: set[Atom], conditional: list[tuple]) -> tuple:
    """Simplify an operator's conditional effects against its precondition ``pos``/``neg``.

    A condition that contradicts the precondition never holds (the effect goes), parts of
    it the precondition implies are dropped, and ``(when (not a) a)`` and ``(when a (not
    a))`` lose their condition on ``a`` when no other effect of the operator touches ``a``
    the other way (adding a true atom, or deleting a false one, changes nothing). An effect
    left without a condition joins the unconditional ones.

    Returns:
        The unconditional adds and deletes, and the effects as (condition, forbidden, adds,
        deletes) atom sets, merged by condition.
    """
    single = [(cpos - pos, cneg - neg, atom, True) for cpos, cneg, cadds, _ in conditional
              if not (cpos & neg or cneg & pos) for atom in cadds]
    single += [(cpos - pos, cneg - neg, atom, False) for cpos, cneg, _, cdels in conditional
               if not (cpos & neg or cneg & pos) for atom in cdels]
    may_add = adds | {atom for _, _, atom, is_add in single if is_add}
    may_delete = deletes | {atom for _, _, atom, is_add in single if not is_add}
    merged: dict[tuple[frozenset, frozenset], tuple[set, set]] = {}
    for cpos, cneg, atom, is_add in single:
        if is_add and atom in cneg and atom not in may_delete:
            cneg = cneg - {atom}
        elif not is_add and atom in cpos and atom not in may_add:
            cpos = cpos - {atom}
        if is_add and atom in adds:
            continue  # added anyway
        if not cpos and not cneg:
            (adds if is_add else deletes).add(atom)
            continue
        merged.setdefault((cpos, cneg), (set(), set()))[0 if is_add else 1].add(atom)
    effects = [(c, f, a, d) for (c, f), (a, d) in sorted(merged.items(), key=_effect_order)
               if a or d - adds]
    return adds, deletes, effects


def _effect_order(item: tuple) -> tuple:
    """Order conditional effects deterministically (by their condition's atoms)."""
    (cpos, cneg), _ = item
    return (sorted(cpos), sorted(cneg))
