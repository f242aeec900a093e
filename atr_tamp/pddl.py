"""Load PDDL domains and problems into plain, validated data.

:mod:`atr_tamp.pddl_text` reads a file into s-expressions that know their lines (one loop,
bounded in file size and nesting depth); this module checks them against PDDL's grammar and
against the declarations, and builds each condition and effect as a tree of pddlpy's
classes (``And``/``Or``/``Not``/``Lit``/``Equality``/``Exists``/``Forall`` conditions,
``AddDel``/``EffAnd``/``When``/``Universal``/``NumEff`` effects), the model that grounding,
the closed loop and plugins read.

pddlpy's own reader (an ANTLR grammar) is not the parser, for what it cannot do: its
recursive-descent parser raises ``RecursionError`` on formulas nested a few hundred levels
deep; its grammar has a fixed order of sections, no names written directly before a
variable (``(at?t ?from)``, which Fast Downward reads) and a listener that flattens goals;
and ANTLR's Python runtime takes 70 ms to parse the tabletop domain in a fresh process
(10-40 s for a 10 MB file), where this reader takes a few milliseconds. The tests check
that on every file both can read, the two build the same trees.

What is read:

* sections in any order, each at most once; ``:requirements`` are recorded, not enforced;
* types with one parent or several (a type declared twice, under two parents, is a subtype
  of both, as in Fast Downward) and ``(either t1 t2)`` types for variables;
* constants, predicates, and ``:functions`` for action costs: ``(increase (total-cost) N)``
  with N a non-negative integer or a static function (one whose values the problem's
  ``:init`` gives and no action changes) and ``(:metric minimize (total-cost))``;
* actions with ``:parameters``, ``:precondition`` (any formula of ``and``, ``or``, ``not``,
  ``imply``, ``exists``, ``forall``, ``=`` and atoms) and ``:effect`` (``and``, ``not``,
  ``forall``, ``when`` and the cost);
* a problem's ``:domain``, ``:objects``, ``:init`` (atoms, negated atoms, function values)
  and ``:goal``.

Durative actions, derived predicates, constraints, numeric conditions, other numeric
effects and timed initial literals are refused with a :class:`PDDLError` that says so.

PDDL is case-insensitive, so every name in a :class:`Domain` or :class:`Problem` is lowercase.
In a typed domain (one with ``:types`` or ``:typing``) every type is a declared type name, an
``(either ...)`` of them, and an untyped parameter, constant or object has type ``"object"``;
in an untyped domain every type is None.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

from pddlpy.pddl import (
    AddDel,
    And,
    Atom,
    EffAnd,
    Equality,
    Exists,
    Fluent,
    Forall,
    Lit,
    Not,
    Num,
    NumEff,
    NumericEffect,
    Or,
    Universal,
    When,
)

from atr_tamp.limits import UNLIMITED, Limits
from atr_tamp.pddl_text import PDDLError, SList, parse, read_file

__all__ = [
    "TOTAL_COST",
    "Action",
    "Domain",
    "PDDLError",
    "Problem",
    "extend_domain",
    "extended_domain_text",
    "load",
    "load_domain",
    "load_problem",
    "make_problem",
]

#: The root of every type hierarchy.
_OBJECT = "object"
#: The function that action costs increase and the metric minimises.
TOTAL_COST = "total-cost"

_K = TypeVar("_K")
_V = TypeVar("_V")
_StrPath = str | os.PathLike
_MAX_LISTED = 12
_WORD = re.compile(r"[a-z][a-z0-9_\-]*\Z")
_VARIABLE = re.compile(r"\?[a-z][a-z0-9_\-]*\Z")
_INTEGER = re.compile(r"[0-9]+\Z")
_NUMBER = re.compile(r"[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?\Z")
_COMPARISONS = frozenset({"<", ">", "<=", ">="})
_NUMERIC_EFFECTS = frozenset({"increase", "decrease", "assign", "scale-up", "scale-down"})

#: Cost of an action: None (no cost effect), a non-negative integer, or a static function
#: term ``(function, *terms)`` whose value the problem's ``:init`` gives.
Cost = int | tuple[str, ...] | None


class _FrozenMap(Mapping[_K, _V]):
    """A read-only mapping that, unlike ``types.MappingProxyType``, can be pickled."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[_K, _V] | Iterable[tuple[_K, _V]] = ()) -> None:
        self._data: dict[_K, _V] = dict(data)

    def __getitem__(self, key: _K) -> _V:
        return self._data[key]

    def __iter__(self) -> Iterator[_K]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return repr(self._data)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_FrozenMap, (self._data,))


def _freeze(obj: object, **mappings: Mapping[Any, Any]) -> None:
    """Store each mapping on the frozen dataclass ``obj`` as a read-only copy."""
    for name, value in mappings.items():
        if not isinstance(value, _FrozenMap):
            object.__setattr__(obj, name, _FrozenMap(value))


@dataclass(frozen=True)
class Action:
    """A lifted action schema.

    Attributes:
        name: The action name, lowercase.
        parameters: ``(variable, type)`` pairs in the written order, e.g.
            ``(("?i", "movable"), ("?j", "object"))``; the type is None in an untyped domain.
        precondition: The lifted pddlpy condition tree, or None when the action has none.
        effect: The lifted pddlpy effect tree (an empty ``EffAnd`` when the action has none);
            a cost is a ``NumEff`` in it.
        cost: What ``(increase (total-cost) ...)`` adds: None when the action has no cost
            effect, an integer, or a static function term such as ``("road-length", "?a",
            "?b")``.
    """

    name: str
    parameters: tuple[tuple[str, str | None], ...]
    precondition: Any
    effect: Any
    cost: Cost = None


# eq=False: the actions and goals hold pddlpy trees, which compare by identity anyway; this
# keeps domains and problems hashable (by identity), e.g. as cache keys for grounding.
@dataclass(frozen=True, eq=False)
class Domain:
    """A validated PDDL domain.

    Attributes:
        name: The domain name from ``(define (domain NAME))``.
        path: The file it was loaded from, or None.
        requirements: The declared requirement keys, e.g. ``":typing"``.
        types: Each type mapped to its parent types (one, or several when it is declared
            under several); ``"object"`` maps to ``()``. Empty for an untyped domain.
        predicates: Each predicate mapped to its parameter types (its arity is their number).
        constants: Each domain constant mapped to its type.
        actions: Each action name mapped to its schema, in the written order.
        functions: Each function of ``:functions`` mapped to its parameter types.
    """

    name: str
    path: str | None
    requirements: frozenset[str]
    types: Mapping[str, tuple[str, ...]]
    predicates: Mapping[str, tuple[str | None, ...]]
    constants: Mapping[str, str | None]
    actions: Mapping[str, Action]
    functions: Mapping[str, tuple[str | None, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "requirements", frozenset(self.requirements))
        _freeze(
            self,
            types=self.types,
            predicates=self.predicates,
            constants=self.constants,
            actions=self.actions,
            functions=self.functions,
        )
        # Every type's supertypes, for is_subtype (a type may have several parents).
        object.__setattr__(self, "_supertypes", {
            t: frozenset(_ancestors(self.types, t)) for t in self.types})

    def is_subtype(self, t: str | None, ancestor: str | None) -> bool:
        """Return whether type ``t`` is ``ancestor`` or one of its (transitive) subtypes.

        An ``ancestor`` of None or ``"object"`` accepts every type, so in an untyped domain
        everything matches None; an ``(either a b)`` accepts the subtypes of each of them.

        Args:
            t: The type to test, or None.
            ancestor: The type it must fit, or None.
        """
        return _is_subtype(self._supertypes, t, ancestor)

    def ancestors(self, t: str | None) -> tuple[str, ...]:
        """Return the supertypes of ``t``, nearest first, ending with ``"object"``.

        ``t`` itself is not included; the ancestors of ``"object"`` and of None are ``()``.

        Args:
            t: A declared type, or None.

        Raises:
            PDDLError: If ``t`` is not a declared type.
        """
        if t is None or t == _OBJECT:
            return ()
        if t not in self.types:
            raise PDDLError(self.path, None, _unknown("type", t, self.types))
        return _ancestors(self.types, t)


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated PDDL problem, checked against its domain.

    Attributes:
        name: The problem name from ``(define (problem NAME))``.
        path: The file it was loaded from, or None for a problem built in memory.
        domain_name: The domain it is written for, from ``(:domain NAME)``.
        objects: Each problem object and domain constant mapped to its type.
        init: The initial state as ground atoms, e.g. ``("on", "salt", "table")``.
        goal: The ground pddlpy condition tree of the goal, as written (an empty ``And`` when
            there is nothing to achieve).
        values: The function values of ``:init``, e.g. ``{("road-length", "a", "b"): 5}``.
        cost_metric: Whether the problem asks to ``(:metric minimize (total-cost))``: then
            each action costs what its cost effect adds (0 without one); otherwise every
            action costs 1, so that the plan length is minimised (as in Fast Downward).
    """

    name: str
    path: str | None
    domain_name: str
    objects: Mapping[str, str | None]
    init: frozenset[tuple[str, ...]]
    goal: Any
    values: Mapping[tuple[str, ...], int] = field(default_factory=dict)
    cost_metric: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "init", frozenset(self.init))
        _freeze(self, objects=self.objects, values=self.values)

    def objects_of_type(self, domain: Domain, t: str | None) -> list[str]:
        """Return the sorted names of the objects of type ``t`` or of one of its subtypes.

        Args:
            domain: The domain that declares the types.
            t: A declared type or an ``(either ...)`` of them; None or ``"object"`` selects
                every object.

        Raises:
            PDDLError: If ``t`` is not a type of ``domain``.
        """
        for member in _members(t):
            if member is not None and member != _OBJECT and member not in domain.types:
                raise PDDLError(None, None, _unknown("type", member, domain.types))
        return sorted(o for o, ot in self.objects.items() if domain.is_subtype(ot, t))


def load_domain(path: _StrPath, limits: Limits | None = None) -> Domain:
    """Load and validate a PDDL domain file.

    Args:
        path: The domain file.
        limits: Time and memory bounds, checked while reading (none by default).

    Returns:
        The domain, with every name lowercase.

    Raises:
        PDDLError: If the file cannot be read, is too large, does not parse, uses an
            unsupported feature (durative actions, numeric conditions and effects other than
            action costs, derived predicates, constraints) or refers to an undeclared
            predicate, type, constant, function or variable.
        LimitReached: If ``limits`` are reached.
    """
    shown = os.fspath(path)
    return _build_domain(shown, read_file(shown), limits or UNLIMITED)


def extend_domain(base: _StrPath, fragments: Sequence[_StrPath]) -> Domain:
    """Load a domain with the actions of plugin fragments added to it.

    A fragment is a file of ``(:action ...)`` definitions (and comments) over the base
    domain's types and predicates; this is how a skill plugin's action extends the
    tabletop domain. Each fragment is checked on its own first, so an error names the
    fragment file and its own line.

    Raises:
        PDDLError: if the base or a fragment cannot be read or is invalid.
    """
    base_path = os.fspath(base)
    text = read_file(base_path)
    closing = text.rstrip().rfind(")")
    if closing < 0:
        raise PDDLError(base_path, None, "the domain has no closing parenthesis")
    head = text[:closing]
    offset = head.count("\n") + 1
    pieces = []
    for fragment in fragments:
        shown = os.fspath(fragment)
        body = read_file(shown)
        try:
            _build_domain(base_path, _splice(head, [body]))
        except PDDLError as error:
            line = error.line - offset if error.line is not None and error.line > offset else None
            raise PDDLError(shown, line, error.message) from error
        pieces.append(body)
    names = " + ".join([base_path, *map(os.fspath, fragments)])
    return _build_domain(names, _splice(head, pieces))


def extended_domain_text(base: _StrPath, fragments: Sequence[_StrPath]) -> str:
    """Return the text of ``base`` with the fragments' actions added (see ``extend_domain``).

    Use it to hand an extended domain to an external planner; it does not validate.
    """
    text = read_file(os.fspath(base))
    head = text[:text.rstrip().rfind(")")]
    return _splice(head, [read_file(os.fspath(fragment)) for fragment in fragments])


def _splice(head: str, bodies: Sequence[str]) -> str:
    """Close a domain's text (``head`` lacks its final parenthesis) after adding bodies."""
    return head + "".join(f"\n{body}" for body in bodies) + "\n)"


def load_problem(path: _StrPath, domain: Domain, limits: Limits | None = None) -> Problem:
    """Load a PDDL problem file and validate it against ``domain``.

    Args:
        path: The problem file.
        domain: The domain it is written for.
        limits: Time and memory bounds, checked while reading (none by default).

    Returns:
        The problem, with every name lowercase.

    Raises:
        PDDLError: If the file cannot be read, is too large or does not parse, if it names
            another domain, or if its objects, initial state, goal or metric do not fit the
            domain.
        LimitReached: If ``limits`` are reached.
    """
    shown = os.fspath(path)
    return _build_problem(shown, read_file(shown), domain, limits or UNLIMITED)


def load(domain_path: _StrPath, problem_path: _StrPath,
         limits: Limits | None = None) -> tuple[Domain, Problem]:
    """Load a domain file and a problem file written for it.

    Args:
        domain_path: The domain file.
        problem_path: The problem file.
        limits: Time and memory bounds, checked while reading (none by default).

    Returns:
        The domain and the problem.

    Raises:
        PDDLError: As :func:`load_domain` and :func:`load_problem` do.
        LimitReached: If ``limits`` are reached.
    """
    domain = load_domain(domain_path, limits)
    return domain, load_problem(problem_path, domain, limits)


def make_problem(
    domain: Domain,
    objects: Mapping[str, str | None],
    init: Iterable[tuple[str, ...]],
    goal: Iterable[tuple[Any, ...]],
    name: str = "generated",
) -> Problem:
    """Build a problem in memory, validated as a parsed one would be.

    Names are lowercased, as PDDL is case-insensitive. The domain's constants are added to
    the objects.

    Args:
        domain: The domain the problem is for.
        objects: Each object name mapped to its type (None in an untyped domain).
        init: The true ground atoms, e.g. ``("on", "salt", "table")``.
        goal: The goal atoms, all to be achieved; ``("not", atom)`` asks for ``atom`` to be
            false.
        name: The problem name.

    Returns:
        The problem; its goal is an ``And`` of ``Lit`` and ``Not(Lit)``.

    Raises:
        PDDLError: If an object's type, an atom's predicate, arity or object is unknown or
            does not fit the domain; the message names the object or atom.
    """
    checker = _ProblemChecker(None, domain)
    for obj, t in objects.items():
        checker.add_object(str(obj).lower(), None if t is None else str(t).lower(), None)
    atoms = _Checker(None, domain, checker.objects, "object", UNLIMITED)
    state: set[tuple[str, ...]] = set()
    for item in init:
        atom = _atom_tuple(item, ":init")
        atoms.check(atom[0], atom[1:], None, {}, ":init")
        state.add(atom)
    literals: list[Any] = []
    for item in goal:
        negated = (
            isinstance(item, (tuple, list))
            and len(item) == 2
            and item[0] == "not"
            and not isinstance(item[1], str)
        )
        atom = _atom_tuple(item[1] if negated else item, ":goal")
        atoms.check(atom[0], atom[1:], None, {}, ":goal")
        lit = Lit(Atom(list(atom)))
        literals.append(Not(lit) if negated else lit)
    return Problem(
        name=name.lower(),
        path=None,
        domain_name=domain.name,
        objects=checker.objects,
        init=frozenset(state),
        goal=And(literals),
    )


# -- the outline of a file: (define (KIND NAME) sections...) ---------------------------------


def _definition(path: str, text: str, kind: str,
                limits: Limits) -> tuple[str, dict[str, list[SList]], Any]:
    """Return the name, the sections by keyword and a finisher of a domain or problem file.

    The finisher is called once the definition has been validated; it raises the error for
    a definition left unclosed at the end of the file. An error found inside an unclosed
    definition is raised with a note that a ``)`` is missing.
    """
    root, unclosed, stray = parse(text, path, limits)
    if not root:
        raise PDDLError(path, None, "file is empty: it holds no PDDL, only blanks or comments")
    define = root[0]
    other = "problem" if kind == "domain" else "domain"
    if not (isinstance(define, SList) and define and define[0] == "define"):
        raise PDDLError(path, root.lines[0], f"syntax error: a {kind} file holds "
                        f"(define ({kind} NAME) ...), not {_show(define)}")
    header = define[1] if len(define) > 1 else None
    if isinstance(header, SList) and header and header[0] == other:
        loader = "load_problem" if other == "problem" else "load_domain"
        raise PDDLError(path, header.line, f"this is a {other} file, not a {kind} file: "
                        f"load it with {loader}()")
    if not (isinstance(header, SList) and len(header) == 2 and header[0] == kind
            and isinstance(header[1], str)):
        raise PDDLError(path, define.line, f"syntax error: expected ({kind} NAME) after "
                        f"define, got {_show(header)}")
    sections: dict[str, list[SList]] = {}
    for section, line in zip(define[2:], define.lines[2:], strict=True):
        if not (isinstance(section, SList) and section and isinstance(section[0], str)
                and section[0].startswith(":")):
            raise PDDLError(path, line, f"syntax error: expected a section such as "
                            f"(:{'init' if kind == 'problem' else 'predicates'} ...) in the "
                            f"{kind}, got {_show(section)}")
        sections.setdefault(section[0], []).append(section)
    if len(root) > 1:
        after = root[1]
        shown = "'('" if isinstance(after, SList) else repr(after)
        raise PDDLError(path, root.lines[1], f"syntax error: unexpected {shown} after the end "
                        f"of the {kind} (is there an extra ')' before it?)")
    if stray is not None:
        raise PDDLError(path, stray, "syntax error: unexpected ')' after the end of the "
                        f"{kind}: it closes nothing")

    def finish() -> None:
        if unclosed is not None:
            raise PDDLError(path, unclosed.end, "syntax error: unexpected end of file (is a ')' "
                            f"missing?): the '(' at line {unclosed.line} is never closed")

    return header[1], sections, finish


def _build(path: str, text: str, kind: str, build: Any, limits: Limits) -> Any:
    """Run ``build(name, sections)`` on a file's definition, locating a missing ``)``."""
    name, sections, finish = _definition(path, text, kind, limits)
    try:
        result = build(name, sections)
    except PDDLError as error:
        try:
            finish()
        except PDDLError as missing:
            raise PDDLError(error.path, error.line, f"{error.message} ({missing.message})"
                            ) from None
        raise
    finish()
    return result


def _single(path: str, sections: dict[str, list[SList]], key: str) -> SList | None:
    """Return the one section ``key`` (None if absent), refusing it given twice."""
    found = sections.get(key, [])
    if len(found) > 1:
        raise PDDLError(path, found[1].line,
                        f"section {key} is given twice (first at line {found[0].line})")
    return found[0] if found else None


def _unsupported(path: str | None, line: int | None, what: str) -> PDDLError:
    """Return the error for a PDDL feature the planner does not support."""
    return PDDLError(path, line, f"not supported: {what} (atr_tamp plans with instantaneous "
                     "STRIPS/ADL actions and action costs only)")


# -- domains -------------------------------------------------------------------------------------

_DOMAIN_SECTIONS = (":requirements", ":types", ":constants", ":predicates", ":functions",
                    ":action")
_UNSUPPORTED_SECTIONS = {":derived": "derived predicates (:derived)",
                         ":durative-action": "durative actions (:durative-action)",
                         ":constraints": "constraints (:constraints)"}


def _build_domain(path: str, text: str, limits: Limits = UNLIMITED) -> Domain:
    """Validate the domain ``text`` (read from ``path``) and return it as a Domain."""
    return _build(path, text, "domain",
                  lambda name, sections: _domain(path, name, sections, limits), limits)


def _domain(path: str, name: str, sections: dict[str, list[SList]], limits: Limits) -> Domain:
    """Build a Domain from the sections of its definition."""
    for key, found in sections.items():
        if key in _UNSUPPORTED_SECTIONS:
            what = _UNSUPPORTED_SECTIONS[key]
            if key == ":durative-action" and len(found[0]) > 1:
                what = f"durative action '{found[0][1]}'"
            raise _unsupported(path, found[0].line, what)
        if key not in _DOMAIN_SECTIONS:
            raise PDDLError(path, found[0].line, f"syntax error: unknown section {key} in the "
                            f"domain; a domain has {', '.join(_DOMAIN_SECTIONS)}")
    _word(path, None, name, "domain name")
    requirements = _requirements(path, _single(path, sections, ":requirements"))
    type_section = _single(path, sections, ":types")
    types = _build_types(path, type_section, type_section is not None or ":typing" in requirements,
                         limits)
    resolver = _Types(path, types)
    constants: dict[str, str | None] = {}
    constants_section = _single(path, sections, ":constants")
    if constants_section is not None:
        _add_names(path, resolver, constants_section, constants, "constant", limits)
    predicates = _build_predicates(path, _single(path, sections, ":predicates"), resolver)
    functions = _build_functions(path, _single(path, sections, ":functions"), resolver)
    partial = Domain(name, path, requirements, types, predicates, constants, {}, functions)
    checker = _Checker(path, partial, constants, "constant", limits)
    actions: dict[str, Action] = {}
    lines: dict[str, int] = {}
    for node in sections.get(":action", []):
        action = _build_action(path, node, checker, resolver)
        if action.name in actions:
            raise PDDLError(path, node.line, f"action '{action.name}' is defined twice (first "
                            f"at line {lines[action.name]})")
        actions[action.name] = action
        lines[action.name] = node.line
    return Domain(name, path, requirements, types, predicates, constants, actions, functions)


def _requirements(path: str, section: SList | None) -> frozenset[str]:
    """Return the requirement keys of a ``(:requirements ...)`` section."""
    if section is None:
        return frozenset()
    for item, line in zip(section[1:], section.lines[1:], strict=True):
        if not (isinstance(item, str) and item.startswith(":")):
            raise PDDLError(path, line, f"syntax error: {_show(item)} in :requirements is not a "
                            "requirement such as :strips")
    return frozenset(section[1:])


def _build_types(path: str, section: SList | None, typed: bool,
                 limits: Limits) -> dict[str, tuple[str, ...]]:
    """Return the type hierarchy of a ``(:types ...)`` section as ``{type: parents}``."""
    if section is None:
        return {_OBJECT: ()} if typed else {}
    parents: dict[str, list[str]] = {}
    lines: dict[str, int] = {}
    for name, line, parent in _typed_items(path, section, "the :types declaration",
                                           limits=limits):
        _word(path, line, name, "type name")
        if isinstance(parent, SList):
            raise PDDLError(path, parent.line, f"type {_show(parent)} in the :types declaration "
                            f"of '{name}': a type's parent is a type name ('either' types are "
                            "for variables)")
        parent = _OBJECT if parent is None else parent
        if name == _OBJECT:
            if parent != _OBJECT:
                raise PDDLError(path, line, f"'object' is the root type; it cannot be a '{parent}'")
            continue
        declared = parents.setdefault(name, [])
        if parent not in declared:
            declared.append(parent)
        lines.setdefault(name, line)
    for name, declared in parents.items():
        for parent in declared:
            if parent != _OBJECT and parent not in parents:
                raise PDDLError(path, lines[name], _unknown(
                    "type", parent, [_OBJECT, *parents], f"the :types declaration of '{name}'"))
        if len(declared) > 1 and _OBJECT in declared:
            declared.remove(_OBJECT)  # under another type it is an object anyway
    cycle = _cycle(parents)
    if cycle:
        raise PDDLError(path, lines[cycle[0]],
                        f"the type hierarchy has a cycle: {' - '.join(cycle)}")
    return {_OBJECT: (), **{name: tuple(declared) for name, declared in parents.items()}}


def _cycle(parents: Mapping[str, Sequence[str]]) -> list[str]:
    """Return a cycle of the type graph as ``[a, b, ..., a]``, or ``[]`` when it has none."""
    done: set[str] = set()
    for start in parents:
        if start in done:
            continue
        path = [start]
        pending = [iter(parents[start])]
        while pending:
            step = next(pending[-1], None)
            if step is None:
                pending.pop()
                done.add(path.pop())
            elif step in path:
                return [*path[path.index(step):], step]
            elif step not in done and step in parents:
                path.append(step)
                pending.append(iter(parents[step]))
    return []


def _build_predicates(path: str, section: SList | None,
                      resolver: _Types) -> dict[str, tuple[str | None, ...]]:
    """Return each predicate of a ``(:predicates ...)`` section with its parameter types."""
    predicates: dict[str, tuple[str | None, ...]] = {}
    lines: dict[str, int] = {}
    for skeleton, line in zip(section[1:] if section else (), section.lines[1:] if section else (),
                              strict=True):
        if not (isinstance(skeleton, SList) and skeleton and isinstance(skeleton[0], str)):
            raise PDDLError(path, line, f"syntax error: expected a predicate declaration such as "
                            f"(on ?x ?y) in :predicates, got {_show(skeleton)}")
        name = skeleton[0]
        _word(path, line, name, "predicate name")
        if name in predicates:
            raise PDDLError(path, line, f"predicate '{name}' is declared twice (first at line "
                            f"{lines[name]})")
        params = _variables(path, skeleton, 1, resolver, f"predicate '{name}'")
        # Variable names in a declaration do not matter; logistics declares (in ?obj ?obj).
        predicates[name] = tuple(t for _, t, _ in params)
        lines[name] = line
    return predicates


def _build_functions(path: str, section: SList | None,
                     resolver: _Types) -> dict[str, tuple[str | None, ...]]:
    """Return each function of a ``(:functions ...)`` section with its parameter types."""
    functions: dict[str, tuple[str | None, ...]] = {}
    if section is None:
        return functions
    for skeleton, line, kind in _typed_items(path, section, ":functions", words=False):
        if not (isinstance(skeleton, SList) and skeleton and isinstance(skeleton[0], str)):
            raise PDDLError(path, line, f"syntax error: expected a function declaration such "
                            f"as (total-cost) in :functions, got {_show(skeleton)}")
        name = skeleton[0]
        _word(path, line, name, "function name")
        if kind is not None and kind != "number":
            raise _unsupported(path, line, f"function '{name}' of type {_show(kind)} (functions "
                               "are numbers)")
        if name in functions:
            raise PDDLError(path, line, f"function '{name}' is declared twice")
        params = _variables(path, skeleton, 1, resolver, f"function '{name}'")
        functions[name] = tuple(t for _, t, _ in params)
    return functions


def _build_action(path: str, node: SList, checker: _Checker, resolver: _Types) -> Action:
    """Validate one ``(:action ...)`` section and return its schema."""
    if len(node) < 2 or not isinstance(node[1], str):
        raise PDDLError(path, node.line, "syntax error: an action starts with (:action NAME")
    name = node[1]
    _word(path, node.lines[1], name, "action name")
    where = f"action '{name}'"
    parts: dict[str, tuple[Any, int]] = {}
    index = 2
    while index < len(node):
        key, line = node[index], node.lines[index]
        if key not in (":parameters", ":precondition", ":effect"):
            raise PDDLError(path, line, f"syntax error: unexpected {_show(key)} in {where}; an "
                            "action has :parameters, :precondition and :effect")
        if index + 1 >= len(node):
            raise PDDLError(path, line, f"syntax error: {key} in {where} has no value after it")
        if key in parts:
            raise PDDLError(path, line, f"{key} is given twice in {where}")
        parts[key] = (node[index + 1], node.lines[index + 1])
        index += 2
    params: dict[str, str | None] = {}
    if ":parameters" in parts:
        value, line = parts[":parameters"]
        if not isinstance(value, SList):
            raise PDDLError(path, line, f"syntax error: the parameters of {where} are a list "
                            f"such as (?x - block), not {_show(value)}")
        params = _scope(path, value, resolver, f"the parameters of {where}")
    precondition = None
    if ":precondition" in parts and parts[":precondition"][0] != []:
        value, line = parts[":precondition"]
        precondition = checker.condition(value, line, params, where)
    effect, costs = EffAnd([]), []
    if ":effect" in parts:
        value, line = parts[":effect"]
        effect = checker.effect(value, line, params, where, costs)
    if len(costs) > 1:
        raise PDDLError(path, costs[1][1], f"{where} increases (total-cost) twice; give its "
                        "cost in one (increase (total-cost) ...)")
    return Action(name, tuple(params.items()), precondition, effect,
                  costs[0][0] if costs else None)


# -- problems ------------------------------------------------------------------------------------

_PROBLEM_SECTIONS = (":domain", ":requirements", ":objects", ":init", ":goal", ":metric")


def _build_problem(path: str, text: str, domain: Domain, limits: Limits = UNLIMITED) -> Problem:
    """Validate the problem ``text`` (read from ``path``) against ``domain``."""
    return _build(path, text, "problem",
                  lambda name, sections: _problem(path, name, sections, domain, limits), limits)


def _problem(path: str, name: str, sections: dict[str, list[SList]], domain: Domain,
             limits: Limits) -> Problem:
    """Build a Problem from the sections of its definition."""
    for key, found in sections.items():
        if key == ":constraints":
            raise _unsupported(path, found[0].line, "constraints (:constraints)")
        if key not in _PROBLEM_SECTIONS:
            raise PDDLError(path, found[0].line, f"syntax error: unknown section {key} in the "
                            f"problem; a problem has {', '.join(_PROBLEM_SECTIONS)}")
    _word(path, None, name, "problem name")
    domain_section = _single(path, sections, ":domain")
    if domain_section is None or len(domain_section) != 2 or not isinstance(domain_section[1],
                                                                            str):
        line = domain_section.line if domain_section is not None else None
        raise PDDLError(path, line, "syntax error: a problem names its domain in one "
                        "(:domain NAME) section")
    domain_name = domain_section[1]
    if domain_name != domain.name:
        shown = domain.path if domain.path is not None else "the domain"
        raise PDDLError(path, domain_section.line, f"problem {path} is for domain "
                        f"'{domain_name}' but the domain file {shown} defines '{domain.name}'")
    _requirements(path, _single(path, sections, ":requirements"))
    checker = _ProblemChecker(path, domain)
    objects_section = _single(path, sections, ":objects")
    if objects_section is not None:
        for obj, line, r_type in _typed_items(path, objects_section, ":objects", limits=limits):
            _word(path, line, obj, "object name")
            t = None if r_type is None else checker.types.term(r_type, line, f"object '{obj}'")
            checker.add_object(obj, t, line)
    atoms = _Checker(path, domain, checker.objects, "object", limits)
    init_section = _single(path, sections, ":init")
    goal_section = _single(path, sections, ":goal")
    for key, section in ((":init", init_section), (":goal", goal_section)):
        if section is None:
            raise PDDLError(path, None, f"the problem has no ({key} ...) section")
    state, values = _init(path, init_section, atoms)
    if len(goal_section) != 2:
        raise PDDLError(path, goal_section.line, "syntax error: (:goal ...) holds one formula")
    goal = atoms.condition(goal_section[1], goal_section.lines[1], {}, ":goal")
    return Problem(name, path, domain_name, checker.objects, frozenset(state), goal, values,
                   _metric(path, _single(path, sections, ":metric"), domain))


def _init(path: str, section: SList, atoms: _Checker
          ) -> tuple[set[tuple[str, ...]], dict[tuple[str, ...], int]]:
    """Return the true atoms and the function values of an ``(:init ...)`` section."""
    state: set[tuple[str, ...]] = set()
    values: dict[tuple[str, ...], int] = {}
    for element, line in zip(section[1:], section.lines[1:], strict=True):
        if not (isinstance(element, SList) and element and isinstance(element[0], str)):
            raise PDDLError(path, line, f"syntax error: expected an atom such as (on a b) in "
                            f":init, got {_show(element)}")
        head = element[0]
        if head == "=":
            term, value = atoms.function_value(element, ":init")
            if values.get(term, value) != value:
                raise PDDLError(path, line, f"{_atom_text(term[0], term[1:])} is given two "
                                f"values in :init, {values[term]} and {value}")
            values[term] = value
        elif head == "at" and len(element) > 1 and isinstance(element[1], str) \
                and _NUMBER.match(element[1]):
            raise _unsupported(path, line, f"timed initial literal {_show(element)} in :init")
        elif head == "not" and len(element) == 2:
            # A negative initial literal states what the closed world assumes anyway.
            atoms.ground_atom(element[1], element.lines[1], ":init")
        else:
            state.add(atoms.ground_atom(element, line, ":init"))
    return state, values


def _metric(path: str, section: SList | None, domain: Domain) -> bool:
    """Return whether a ``(:metric ...)`` section asks to minimise the total cost."""
    if section is None:
        return False
    if not (len(section) == 3 and section[1] == "minimize" and section[2] == [TOTAL_COST]):
        raise _unsupported(path, section.line, f"the metric {_show(section)}; the one metric "
                           "supported is (:metric minimize (total-cost))")
    if TOTAL_COST not in domain.functions:
        raise PDDLError(path, section.line, f"(:metric minimize (total-cost)) needs the domain "
                        f"'{domain.name}' to declare (:functions (total-cost) - number)")
    return True


class _ProblemChecker:
    """Collect and check a problem's objects against its domain."""

    def __init__(self, path: str | None, domain: Domain) -> None:
        self.path = path
        self.types = _Types(path, domain.types)
        self.objects: dict[str, str | None] = dict(domain.constants)

    def add_object(self, name: str, t: str | None, line: int | None) -> None:
        """Add one object, checking its type; None means untyped."""
        where = f"object '{name}'"
        resolved = self.types.default if t is None else self.types.check(t, line, where)
        _add_name(self.path, self.objects, name, resolved, line, "object")


def _atom_tuple(item: Any, where: str) -> tuple[str, ...]:
    """Return ``item`` as a lowercase atom tuple, raising PDDLError if it is not one."""
    if (
        isinstance(item, str)
        or not isinstance(item, Iterable)
        or not item
        or not all(isinstance(part, str) for part in item)
    ):
        raise PDDLError(
            None,
            None,
            f"bad atom {item!r} in {where}: give a tuple of names such as ('on', 'a', 'b')",
        )
    return tuple(part.lower() for part in item)


# -- names, types and typed lists ----------------------------------------------------------------


def _show(node: Any, limit: int = 60) -> str:
    """Return an s-expression as short PDDL text, e.g. ``(on ?x ?y)``."""
    if node is None:
        return "nothing"
    if isinstance(node, str):
        return repr(node)
    text = _unparse(node)
    return text if len(text) <= limit else text[:limit - 4] + " ...)"


def _unparse(node: Any) -> str:
    """Return an s-expression as PDDL text with single spaces."""
    if isinstance(node, SList):
        return "(" + " ".join(_unparse(item) for item in node) + ")"
    return str(node)


def _word(path: str | None, line: int | None, name: Any, what: str) -> str:
    """Return ``name`` if it is a PDDL name (a letter, then letters, digits, '-', '_')."""
    if not isinstance(name, str) or not _WORD.match(name):
        raise PDDLError(path, line, f"syntax error: {_show(name)} is not a valid {what} (a PDDL "
                        "name starts with a letter and holds letters, digits, '-' and '_')")
    return name


def _typed_items(path: str | None, node: SList, where: str, start: int = 1,
                 words: bool = True, limits: Limits = UNLIMITED) -> list[tuple[Any, int, Any]]:
    """Return ``(item, line, type or None)`` of the typed list ``node[start:]``, in order.

    A type is a word or an ``(either ...)`` list, checked by the caller. With ``words``,
    every item must be a word (names and variables); otherwise items may be lists.
    """
    items: list[tuple[Any, int, Any]] = []
    pending: list[tuple[Any, int]] = []
    index = start
    while index < len(node):
        limits.tick(f"reading {path}")
        item, line = node[index], node.lines[index]
        if item == "-":
            if index + 1 >= len(node):
                raise PDDLError(path, line, f"syntax error in {where}: '-' has no type after it")
            if not pending:
                raise PDDLError(path, line, f"syntax error in {where}: a type with no names "
                                "before it")
            items.extend((name, at, node[index + 1]) for name, at in pending)
            pending = []
            index += 2
            continue
        if words and not isinstance(item, str):
            raise PDDLError(path, line, f"syntax error in {where}: expected a name, got "
                            f"{_show(item)}")
        pending.append((item, line))
        index += 1
    items.extend((name, at, None) for name, at in pending)
    return items


def _add_names(path: str | None, resolver: _Types, node: SList, out: dict[str, str | None],
               kind: str, limits: Limits) -> None:
    """Add the names of a typed name list to ``out``, checking their types."""
    for name, line, r_type in _typed_items(path, node, f"the {kind}s", limits=limits):
        _word(path, line, name, f"{kind} name")
        t = resolver.default if r_type is None else resolver.term(r_type, line, f"{kind} '{name}'")
        _add_name(path, out, name, t, line, kind)


def _add_name(path: str | None, out: dict[str, str | None], name: str, t: str | None,
              line: int | None, kind: str) -> None:
    """Add ``name: t`` to ``out``, refusing one already there with another type."""
    if out.get(name, t) != t:
        raise PDDLError(
            path, line, f"{kind} '{name}' is declared with two types, '{out[name]}' and '{t}'"
        )
    out[name] = t


def _variables(path: str | None, node: SList, start: int, resolver: _Types,
               where: str) -> list[tuple[str, str | None, int]]:
    """Return ``(variable, type, line)`` of the typed variable list ``node[start:]``."""
    out = []
    for var, line, r_type in _typed_items(path, node, where, start):
        if not _VARIABLE.match(var):
            raise PDDLError(path, line, f"syntax error in {where}: expected a variable such as "
                            f"?x, got {_show(var)}")
        t = resolver.default if r_type is None else resolver.term(r_type, line, where, either=True)
        out.append((var, t, line))
    return out


def _scope(path: str | None, node: SList, resolver: _Types, where: str,
           start: int = 0) -> dict[str, str | None]:
    """Return ``{variable: type}`` of a typed variable list, refusing duplicates."""
    out: dict[str, str | None] = {}
    for name, t, line in _variables(path, node, start, resolver, where):
        if name in out:
            raise PDDLError(path, line, f"variable '{name}' is declared twice in {where}")
        out[name] = t
    return out


def _members(t: str | None) -> tuple[str | None, ...]:
    """Return the member types of an ``(either ...)`` type, or ``(t,)``."""
    if t is not None and t.startswith("(either "):
        return tuple(t[len("(either "):-1].split())
    return (t,)


def _ancestors(types: Mapping[str, tuple[str, ...]], t: str) -> tuple[str, ...]:
    """Return the supertypes of the declared type ``t``, nearest first (breadth first)."""
    seen: list[str] = []
    frontier = list(types.get(t, ()))
    while frontier:
        step = []
        for parent in frontier:
            if parent not in seen and parent != t:
                seen.append(parent)
                step.extend(types.get(parent, ()))
        frontier = step
    if _OBJECT in seen:
        seen.remove(_OBJECT)
        seen.append(_OBJECT)
    return tuple(seen)


def _is_subtype(supertypes: Mapping[str, frozenset[str]], t: str | None,
                ancestor: str | None) -> bool:
    """Return whether ``t`` is ``ancestor`` (or a member of it) or a subtype of it."""
    if ancestor is None or ancestor == _OBJECT or t == ancestor:
        return True
    if ancestor.startswith("(either "):
        return any(_is_subtype(supertypes, t, member) for member in _members(ancestor))
    return ancestor in supertypes.get(t, ())


class _Types:
    """Resolve written type names against the declared types of a domain."""

    def __init__(self, path: str | None, types: Mapping[str, tuple[str, ...]]) -> None:
        self.path = path
        self.types = types
        #: The type of a name written without one: "object" when typed, else None.
        self.default: str | None = _OBJECT if types else None

    def check(self, name: str, line: int | None, where: str) -> str | None:
        """Return the type ``name`` as stored, raising PDDLError if it is not declared."""
        if not self.types:
            if name == _OBJECT:
                return None
            raise PDDLError(
                self.path,
                line,
                f"undefined type '{name}' in {where}: the domain declares no :types",
            )
        if name not in self.types:
            raise PDDLError(self.path, line, _unknown("type", name, self.types, where))
        return name

    def term(self, term: Any, line: int, where: str, either: bool = False) -> str | None:
        """Return the type written as ``term``: a name, or with ``either`` an (either ...)."""
        if isinstance(term, str):
            return self.check(term, line, where)
        if not (either and len(term) > 1 and term[0] == "either"
                and all(isinstance(member, str) for member in term[1:])):
            allowed = "a type name or (either NAME ...)" if either else "a type name"
            raise PDDLError(self.path, term.line, f"syntax error: type {_show(term)} in {where}: "
                            f"a type here is {allowed}")
        members = list(dict.fromkeys(self.check(member, term.line, where)
                                     for member in term[1:]))
        if self.default in members or len(members) == 1:
            return self.default if self.default in members else members[0]
        return "(either " + " ".join(members) + ")"  # type: ignore[arg-type]


# -- messages ------------------------------------------------------------------------------------


def _atom_text(predicate: str, args: Iterable[str]) -> str:
    """Return the PDDL text of an atom, e.g. ``(on salt table)``."""
    return "(" + " ".join([predicate, *args]) + ")"


def _listing(names: Iterable[str]) -> str:
    """Return a short, sorted, comma-separated listing of ``names``."""
    names = sorted(names)
    if not names:
        return "(none)"
    shown = ", ".join(names[:_MAX_LISTED])
    return shown + (f", ... ({len(names) - _MAX_LISTED} more)" if len(names) > _MAX_LISTED else "")


def _unknown(kind: str, name: str, declared: Iterable[str], where: str = "") -> str:
    """Return the message for an undeclared ``kind`` called ``name``."""
    import difflib  # only for messages: reading a valid file does not pay for it

    declared = list(declared)
    message = f"undefined {kind} '{name}'" + (f" in {where}" if where else "")
    close = difflib.get_close_matches(name, declared, n=1)
    if close:
        message += f" (did you mean '{close[0]}'?)"
    return f"{message}; declared {kind}s: {_listing(declared)}"


# -- formulas and effects ------------------------------------------------------------------------


class _Checker:
    """Check atoms, formulas and effects against a domain's declarations and build them."""

    def __init__(self, path: str | None, domain: Domain, objects: Mapping[str, str | None],
                 kind: str, limits: Limits) -> None:
        self.path = path
        self.limits = limits
        self.stage = f"reading {path}"
        self.domain = domain
        self.predicates = domain.predicates
        self.functions = domain.functions
        self.objects = objects
        self.types = _Types(path, domain.types)
        #: What the names in atoms are called: "constant" in a domain, "object" in a problem.
        self.kind = kind

    def check(self, predicate: str, args: tuple[str, ...], line: int | None,
              scope: Mapping[str, str | None], where: str) -> None:
        """Check one atom: its predicate, arity, variables, objects and their types."""
        self.limits.tick(self.stage)
        atom = _atom_text(predicate, args)
        if predicate not in self.predicates:
            raise PDDLError(self.path, line,
                            _unknown("predicate", predicate, self.predicates, where))
        self._arguments("predicate", predicate, self.predicates[predicate], args, line, scope,
                        where, atom)

    def _arguments(self, kind: str, name: str, expected: tuple[str | None, ...],
                   args: tuple[str, ...], line: int | None, scope: Mapping[str, str | None],
                   where: str, atom: str) -> None:
        """Check the arguments of a predicate's or function's atom."""
        if len(args) != len(expected):
            raise PDDLError(self.path, line, f"wrong arity in {where}: {kind} '{name}' takes "
                            f"{len(expected)} argument(s), but {atom} gives {len(args)}")
        for index, (arg, ptype) in enumerate(zip(args, expected, strict=True), start=1):
            if arg.startswith("?"):
                self._variable(arg, line, scope, f"{atom} in {where}")
                continue
            if arg not in self.objects:
                raise PDDLError(self.path, line,
                                _unknown(self.kind, arg, self.objects, f"atom {atom} in {where}"))
            otype = self.objects[arg]
            if not self.domain.is_subtype(otype, ptype):
                raise PDDLError(self.path, line, f"type mismatch in atom {atom} in {where}: "
                                f"{self.kind} '{arg}' has type '{otype}', but argument {index} "
                                f"of {kind} '{name}' must be of type '{ptype}'")

    def _variable(self, name: str, line: int | None, scope: Mapping[str, str | None],
                  where: str) -> None:
        """Refuse a variable that no parameter or enclosing quantifier declares."""
        if name not in scope:
            raise PDDLError(self.path, line, f"undeclared variable '{name}' in {where}: it is "
                            "neither a parameter nor bound by an enclosing forall/exists (in "
                            f"scope: {_listing(scope)})")

    def _atom(self, node: Any, line: int, scope: Mapping[str, str | None],
              where: str) -> tuple[str, ...]:
        """Check an atom ``(predicate term ...)`` and return it as a tuple."""
        if not (isinstance(node, SList) and node and all(isinstance(t, str) for t in node)):
            raise PDDLError(self.path, getattr(node, "line", line), f"syntax error in {where}: "
                            f"expected an atom such as (on ?a ?b), got {_show(node)}")
        atom = tuple(node)
        self.check(atom[0], atom[1:], node.line, scope, where)
        return atom

    def ground_atom(self, node: Any, line: int, where: str) -> tuple[str, ...]:
        """Check a ground atom of ``:init`` and return it as a tuple."""
        return self._atom(node, line, {}, where)

    def term(self, name: Any, line: int, scope: Mapping[str, str | None], where: str) -> str:
        """Check a term: a variable in scope or a declared name."""
        if not isinstance(name, str):
            raise PDDLError(self.path, line, f"syntax error in {where}: expected a name or a "
                            f"variable, got {_show(name)}")
        if name.startswith("?"):
            self._variable(name, line, scope, where)
        elif name not in self.objects:
            raise PDDLError(self.path, line, _unknown(self.kind, name, self.objects, where))
        return name

    def condition(self, node: Any, line: int, scope: Mapping[str, str | None],
                  where: str) -> Any:
        """Check a formula and return its pddlpy condition tree."""
        if not (isinstance(node, SList) and node and isinstance(node[0], str)):
            raise PDDLError(self.path, getattr(node, "line", line), f"syntax error in {where}: "
                            f"expected a formula such as (on ?a ?b), got {_show(node)}")
        head, line = node[0], node.line
        if head in ("and", "or"):
            children = [self.condition(child, at, scope, where)
                        for child, at in zip(node[1:], node.lines[1:], strict=True)]
            return And(children) if head == "and" else Or(children)
        if head in ("not", "imply", "exists", "forall", "="):
            return self._connective(node, scope, where)
        if head in _COMPARISONS:
            raise _unsupported(self.path, line, f"numeric condition {_show(node)} in {where}")
        if head.startswith(":"):
            raise PDDLError(self.path, line, f"syntax error in {where}: unexpected {head!r}; "
                            "expected a formula such as (on ?a ?b)")
        return Lit(Atom(list(self._atom(node, line, scope, where))))

    def _connective(self, node: SList, scope: Mapping[str, str | None], where: str) -> Any:
        """Check and build ``not``, ``imply``, ``exists``, ``forall`` and ``=``."""
        head, line = node[0], node.line
        arity = {"not": 1}.get(head, 2)
        if len(node) != arity + 1:
            raise PDDLError(self.path, line, f"syntax error in {where}: ({head} ...) takes "
                            f"{arity} argument(s), got {len(node) - 1}: {_show(node)}")
        if head == "=":
            if any(isinstance(term, SList) for term in node[1:]):
                raise _unsupported(self.path, line, f"numeric condition {_show(node)} in {where}")
            left, right = (self.term(t, at, scope, where) for t, at in zip(node[1:], node.lines[1:],
                                                                           strict=True))
            return Equality(left, right)
        if head == "not":
            return Not(self.condition(node[1], node.lines[1], scope, where))
        if head == "imply":
            return Or([Not(self.condition(node[1], node.lines[1], scope, where)),
                       self.condition(node[2], node.lines[2], scope, where)])
        variables = node[1]
        if not isinstance(variables, SList):
            raise PDDLError(self.path, line, f"syntax error in {where}: ({head} ...) needs a "
                            f"variable list such as (?x - block), got {_show(variables)}")
        bound = _scope(self.path, variables, self.types, f"({head} ...) in {where}")
        body = self.condition(node[2], node.lines[2], {**scope, **bound}, where)
        return (Exists if head == "exists" else Forall)(bound, body)

    def effect(self, node: Any, line: int, scope: Mapping[str, str | None], where: str,
               costs: list[tuple[Cost, int]], guarded: bool = False) -> Any:
        """Check an effect and return its pddlpy tree; record cost effects in ``costs``."""
        if isinstance(node, SList) and not node:
            return EffAnd([])
        if not (isinstance(node, SList) and isinstance(node[0], str)):
            raise PDDLError(self.path, getattr(node, "line", line), f"syntax error in {where}: "
                            f"expected an effect such as (on ?a ?b), got {_show(node)}")
        head, line = node[0], node.line
        if head == "and":
            return EffAnd([self.effect(child, at, scope, where, costs, guarded)
                           for child, at in zip(node[1:], node.lines[1:], strict=True)])
        if head in ("forall", "when"):
            if len(node) != 3:
                raise PDDLError(self.path, line, f"syntax error in {where}: ({head} ...) takes 2 "
                                f"arguments, got {len(node) - 1}: {_show(node)}")
            if head == "when":
                condition = self.condition(node[1], node.lines[1], scope, where)
                return When(condition, self.effect(node[2], node.lines[2], scope, where, costs,
                                                   True))
            if not isinstance(node[1], SList):
                raise PDDLError(self.path, line, f"syntax error in {where}: (forall ...) needs "
                                f"a variable list such as (?x - block), got {_show(node[1])}")
            bound = _scope(self.path, node[1], self.types, f"(forall ...) in {where}")
            return Universal(bound, self.effect(node[2], node.lines[2], {**scope, **bound},
                                                where, costs, True))
        if head in _NUMERIC_EFFECTS:
            return self._cost_effect(node, scope, where, costs, guarded)
        if head == "not":
            if len(node) != 2:
                raise PDDLError(self.path, line, f"syntax error in {where}: (not ...) takes 1 "
                                f"argument, got {len(node) - 1}: {_show(node)}")
            return AddDel(Atom(list(self._atom(node[1], line, scope, where))), False)
        return AddDel(Atom(list(self._atom(node, line, scope, where))), True)

    def _cost_effect(self, node: SList, scope: Mapping[str, str | None], where: str,
                     costs: list[tuple[Cost, int]], guarded: bool) -> Any:
        """Check ``(increase (total-cost) N)`` and return it as a pddlpy ``NumEff``."""
        line = node.line
        if not (node[0] == "increase" and len(node) == 3 and node[1] == [TOTAL_COST]):
            raise _unsupported(self.path, line, f"numeric effect {_show(node)} in {where}: the "
                               "numeric effect supported is the action cost, (increase "
                               "(total-cost) N)")
        if TOTAL_COST not in self.functions:
            raise PDDLError(self.path, line, f"{_show(node)} in {where}: the domain declares no "
                            "(:functions (total-cost) - number)")
        if guarded:
            raise _unsupported(self.path, line, f"the cost {_show(node)} under a when or forall "
                               f"in {where}: give an action's cost in its top-level effect")
        amount = node[2]
        if isinstance(amount, str):
            if not _INTEGER.match(amount):
                raise _unsupported(self.path, line, f"the cost {_show(amount)} in {where}: an "
                                   "action cost is a non-negative integer or a function")
            cost: Cost = int(amount)
            expression: Any = Num(amount)
        else:
            cost = self._function_term(amount, scope, where)
            expression = Fluent(cost)
        costs.append((cost, line))
        return NumEff(NumericEffect("increase", Fluent((TOTAL_COST,)), expression))

    def _function_term(self, node: SList, scope: Mapping[str, str | None],
                       where: str) -> tuple[str, ...]:
        """Check a function term ``(f term ...)`` and return it as a tuple."""
        if not (node and all(isinstance(t, str) for t in node)):
            raise _unsupported(self.path, node.line, f"the numeric expression {_show(node)} in "
                               f"{where}: a cost is a number or a function such as (length ?a)")
        name = node[0]
        if name not in self.functions or name == TOTAL_COST:
            declared = [f for f in self.functions if f != TOTAL_COST]
            raise PDDLError(self.path, node.line, _unknown("function", name, declared, where))
        args = tuple(node[1:])
        self._arguments("function", name, self.functions[name], args, node.line, scope, where,
                        _atom_text(name, args))
        return (name, *args)

    def function_value(self, node: SList, where: str) -> tuple[tuple[str, ...], int]:
        """Check ``(= (f object ...) N)`` of ``:init``; return the term and its value."""
        if not (len(node) == 3 and isinstance(node[1], SList) and node[1]
                and isinstance(node[2], str)):
            raise PDDLError(self.path, node.line, f"syntax error in {where}: a function value "
                            f"is (= (function object ...) number), not {_show(node)}")
        head = node[1]
        name = head[0] if isinstance(head[0], str) else ""
        if name not in self.functions:
            raise PDDLError(self.path, node.line, _unknown("function", name, self.functions,
                                                           where))
        if not all(isinstance(t, str) for t in head):
            raise PDDLError(self.path, node.line, f"syntax error in {where}: expected a "
                            f"function of objects, got {_show(head)}")
        args = tuple(head[1:])
        self._arguments("function", name, self.functions[name], args, node.line, {}, where,
                        _atom_text(name, args))
        if not _INTEGER.match(node[2]):
            raise _unsupported(self.path, node.line, f"the value {node[2]} of "
                               f"{_atom_text(name, args)} in {where}: function values are "
                               "action costs, non-negative integers")
        return (name, *args), int(node[2])
