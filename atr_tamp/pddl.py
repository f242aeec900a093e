"""Load PDDL domains and problems into plain, validated data.

This is the one module that touches pddlpy. Each file is lexed and parsed once with pddlpy's
ANTLR grammar. A domain's parse tree is walked once with pddlpy's ``DomainListener``, from
which we keep the requirements and the lifted precondition and effect tree of each action
(``And``/``Or``/``Not``/``Lit``/``Equality``/``Exists``/``Forall`` conditions,
``AddDel``/``EffAnd``/``When``/``Universal`` effects). A problem's goal tree is built with
pddlpy's ``_build_condition``.

pddlpy does not give the rest, so we read it from the same parse tree:

* syntax errors: ANTLR recovers from them and prints to stderr, so a broken file would load as
  a silently different model; here the first one raises :class:`PDDLError` with its line;
* the domain name of ``(define (domain NAME))`` and the problem's ``(:domain NAME)``;
* the parameter types and arity of each predicate, and parameters in their written order
  (pddlpy lists untyped variables first);
* the whole problem: ``ProblemListener`` flattens the goal to a set of positive atoms, adds
  negative ``:init`` literals as positive ones and invents objects when ``:objects`` is
  missing, so none of its results is usable and problems are not walked with it;
* the source line of every atom, and every check against the declarations: predicates, arity,
  types, objects, variables, duplicate actions and the domain a problem is written for.

``pddlpy.DomainProblem`` is not used: it parses both files without reporting errors.

PDDL is case-insensitive, so every name in a :class:`Domain` or :class:`Problem` is lowercase.
In a typed domain (one with ``:types`` or ``:typing``) every type is a declared type name, and
an untyped parameter, constant or object has type ``"object"``; in an untyped domain every type
is None.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from antlr4 import CommonTokenStream, InputStream, ParseTreeWalker, Token
from antlr4.atn.PredictionMode import PredictionMode
from antlr4.error.ErrorListener import ErrorListener
from antlr4.error.Errors import ParseCancellationException
from antlr4.error.ErrorStrategy import BailErrorStrategy
from pddlpy.pddl import (
    And,
    Atom,
    DomainListener,
    EffAnd,
    Lit,
    Not,
    _build_condition,
)
from pddlpy.pddlLexer import pddlLexer
from pddlpy.pddlParser import pddlParser

__all__ = [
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

_K = TypeVar("_K")
_V = TypeVar("_V")
_StrPath = str | os.PathLike
_MAX_LISTED = 12


class PDDLError(ValueError):
    """A PDDL input error, located by file and line.

    ``str(error)`` is ``"path:line: message"``; parts that are not known are left out.

    Attributes:
        path: The file that holds the error, or None for a problem built in memory.
        line: The 1-based line of the offending text, or None when it is not known.
        message: What is wrong, naming the offending predicate, object, type or action.
    """

    def __init__(self, path: _StrPath | None, line: int | None, message: str) -> None:
        path = None if path is None else os.fspath(path)
        super().__init__(path, line, message)
        self.path: str | None = path
        self.line: int | None = line
        self.message: str = message

    def __str__(self) -> str:
        if self.path is not None and self.line is not None:
            return f"{self.path}:{self.line}: {self.message}"
        if self.path is not None:
            return f"{self.path}: {self.message}"
        if self.line is not None:
            return f"line {self.line}: {self.message}"
        return self.message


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
        effect: The lifted pddlpy effect tree (an empty ``EffAnd`` when the action has none).
    """

    name: str
    parameters: tuple[tuple[str, str | None], ...]
    precondition: Any
    effect: Any


# eq=False: the actions and goals hold pddlpy trees, which compare by identity anyway; this
# keeps domains and problems hashable (by identity), e.g. as cache keys for grounding.
@dataclass(frozen=True, eq=False)
class Domain:
    """A validated PDDL domain.

    Attributes:
        name: The domain name from ``(define (domain NAME))``.
        path: The file it was loaded from, or None.
        requirements: The declared requirement keys, e.g. ``":typing"``.
        types: Each type mapped to its parent type; ``"object"`` maps to None. Empty for an
            untyped domain.
        predicates: Each predicate mapped to its parameter types (its arity is their number).
        constants: Each domain constant mapped to its type.
        actions: Each action name mapped to its schema, in the written order.
    """

    name: str
    path: str | None
    requirements: frozenset[str]
    types: Mapping[str, str | None]
    predicates: Mapping[str, tuple[str | None, ...]]
    constants: Mapping[str, str | None]
    actions: Mapping[str, Action]

    def __post_init__(self) -> None:
        object.__setattr__(self, "requirements", frozenset(self.requirements))
        _freeze(
            self,
            types=self.types,
            predicates=self.predicates,
            constants=self.constants,
            actions=self.actions,
        )

    def is_subtype(self, t: str | None, ancestor: str | None) -> bool:
        """Return whether type ``t`` is ``ancestor`` or one of its (transitive) subtypes.

        An ``ancestor`` of None or ``"object"`` accepts every type, so in an untyped domain
        everything matches None.

        Args:
            t: The type to test, or None.
            ancestor: The type it must fit, or None.
        """
        return _is_subtype(self.types, t, ancestor)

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
        chain: list[str] = []
        parent = self.types[t]
        while parent is not None and len(chain) <= len(self.types):
            chain.append(parent)
            parent = self.types.get(parent)
        return tuple(chain)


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
    """

    name: str
    path: str | None
    domain_name: str
    objects: Mapping[str, str | None]
    init: frozenset[tuple[str, ...]]
    goal: Any

    def __post_init__(self) -> None:
        object.__setattr__(self, "init", frozenset(self.init))
        _freeze(self, objects=self.objects)

    def objects_of_type(self, domain: Domain, t: str | None) -> list[str]:
        """Return the sorted names of the objects of type ``t`` or of one of its subtypes.

        Args:
            domain: The domain that declares the types.
            t: A declared type; None or ``"object"`` selects every object.

        Raises:
            PDDLError: If ``t`` is not a type of ``domain``.
        """
        if t is not None and t != _OBJECT and t not in domain.types:
            raise PDDLError(None, None, _unknown("type", t, domain.types))
        return sorted(o for o, ot in self.objects.items() if domain.is_subtype(ot, t))


def load_domain(path: _StrPath) -> Domain:
    """Load and validate a PDDL domain file.

    Args:
        path: The domain file.

    Returns:
        The domain, with every name lowercase.

    Raises:
        PDDLError: If the file cannot be read, does not parse, uses an unsupported feature
            (durative actions, numeric fluents, derived predicates, constraints) or refers to
            an undeclared predicate, type, constant or variable.
    """
    shown = os.fspath(path)
    return _build_domain(shown, _parse(shown, _read(shown), "domain"))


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
    text = _read(base_path)
    closing = text.rstrip().rfind(")")
    if closing < 0:
        raise PDDLError(base_path, None, "the domain has no closing parenthesis")
    head = text[:closing]
    offset = head.count("\n") + 1
    pieces = []
    for fragment in fragments:
        shown = os.fspath(fragment)
        body = _read(shown)
        try:
            _build_domain(base_path, _parse(base_path, _splice(head, [body]), "domain"))
        except PDDLError as error:
            line = error.line - offset if error.line is not None and error.line > offset else None
            raise PDDLError(shown, line, error.message) from error
        pieces.append(body)
    names = " + ".join([base_path, *map(os.fspath, fragments)])
    return _build_domain(names, _parse(names, _splice(head, pieces), "domain"))


def extended_domain_text(base: _StrPath, fragments: Sequence[_StrPath]) -> str:
    """Return the text of ``base`` with the fragments' actions added (see ``extend_domain``).

    Use it to hand an extended domain to an external planner; it does not validate.
    """
    text = _read(os.fspath(base))
    head = text[:text.rstrip().rfind(")")]
    return _splice(head, [_read(os.fspath(fragment)) for fragment in fragments])


def _splice(head: str, bodies: Sequence[str]) -> str:
    """Close a domain's text (``head`` lacks its final parenthesis) after adding bodies."""
    return head + "".join(f"\n{body}" for body in bodies) + "\n)"


def load_problem(path: _StrPath, domain: Domain) -> Problem:
    """Load a PDDL problem file and validate it against ``domain``.

    Args:
        path: The problem file.
        domain: The domain it is written for.

    Returns:
        The problem, with every name lowercase.

    Raises:
        PDDLError: If the file cannot be read or does not parse, if it names another domain,
            or if its objects, initial state or goal do not fit the domain.
    """
    shown = os.fspath(path)
    return _build_problem(shown, _parse(shown, _read(shown), "problem"), domain)


def load(domain_path: _StrPath, problem_path: _StrPath) -> tuple[Domain, Problem]:
    """Load a domain file and a problem file written for it.

    Args:
        domain_path: The domain file.
        problem_path: The problem file.

    Returns:
        The domain and the problem.

    Raises:
        PDDLError: As :func:`load_domain` and :func:`load_problem` do.
    """
    domain = load_domain(domain_path)
    return domain, load_problem(problem_path, domain)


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
    atoms = _Atoms(None, domain.predicates, checker.objects, domain.types, "object")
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


# -- reading and parsing -----------------------------------------------------------------------


def _read(path: str) -> str:
    """Return the text of ``path``, raising PDDLError when it cannot be read."""
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise PDDLError(path, None, f"cannot read PDDL file: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise PDDLError(path, None, f"cannot read PDDL file: it is not UTF-8 ({exc})") from exc


class _ErrorCollector(ErrorListener):
    """Collect ANTLR lexer and parser errors as ``(line, message)`` instead of printing them."""

    def __init__(self) -> None:
        self.errors: list[tuple[int, str]] = []

    def syntaxError(
        self, recognizer: Any, offendingSymbol: Any, line: int, column: int, msg: str, e: Any
    ) -> None:
        """Record one syntax error."""
        if isinstance(offendingSymbol, Token) and offendingSymbol.type == Token.EOF:
            msg = "unexpected end of file (is a ')' missing?)"
        elif isinstance(offendingSymbol, Token) and msg.startswith("no viable alternative"):
            msg = f"unexpected {offendingSymbol.text!r}"
        elif msg.startswith("token recognition error at: "):
            msg = "unexpected characters " + msg.removeprefix("token recognition error at: ")
        self.errors.append((line, f"syntax error at column {column + 1}: {msg}"))


def _parse(path: str, text: str, rule: str) -> Any:
    """Parse ``text`` with the grammar rule ``rule`` (``"domain"`` or ``"problem"``).

    Raises:
        PDDLError: On the first lexer or parser error, for an empty file, for a file of the
            other kind, and for text after the end of the definition.
    """
    collector = _ErrorCollector()
    # PDDL is case-insensitive: lowercasing the input once makes every name, and every
    # pddlpy tree built from it, canonical.
    lexer = pddlLexer(InputStream(text.lower()))
    lexer.removeErrorListeners()
    lexer.addErrorListener(collector)
    tokens = CommonTokenStream(lexer)
    tokens.fill()
    if collector.errors:
        raise PDDLError(path, *collector.errors[0])
    significant = [t for t in tokens.tokens if t.channel == Token.DEFAULT_CHANNEL]
    if significant[0].type == Token.EOF:
        raise PDDLError(path, None, "file is empty: it holds no PDDL, only blanks or comments")
    _check_kind(path, significant, rule)

    # Two-stage parsing, the standard ANTLR speed-up (several times faster here): try the
    # cheap SLL prediction, which bails at the first error; only if it fails, rerun the full
    # LL prediction on the same tokens, either to parse what SLL cannot or to report errors.
    parser = pddlParser(tokens)
    parser.removeErrorListeners()
    parser._interp.predictionMode = PredictionMode.SLL
    parser._errHandler = BailErrorStrategy()
    try:
        tree = getattr(parser, rule)()
    except ParseCancellationException:
        tokens.seek(0)
        parser = pddlParser(tokens)
        parser.removeErrorListeners()
        parser.addErrorListener(collector)
        tree = getattr(parser, rule)()
        if collector.errors:
            # Later errors are mostly ANTLR's recovery tripping over the first one.
            raise PDDLError(path, *collector.errors[0]) from None
    after = tokens.LT(1)
    if after.type != Token.EOF:
        raise PDDLError(
            path,
            after.line,
            f"syntax error: unexpected {after.text!r} after the end of the {rule} "
            "(is there an extra ')' before it?)",
        )
    return tree


def _check_kind(path: str, tokens: list[Any], rule: str) -> None:
    """Raise PDDLError if the file opens as the other kind of definition."""
    head = [t.text for t in tokens[:4]]
    other = "problem" if rule == "domain" else "domain"
    if head[:3] == ["(", "define", "("] and len(head) == 4 and head[3] == other:
        loader = "load_problem" if other == "problem" else "load_domain"
        raise PDDLError(
            path,
            tokens[3].line,
            f"this is a {other} file, not a {rule} file: load it with {loader}()",
        )


def _unsupported(path: str | None, ctx: Any, what: str) -> PDDLError:
    """Return the error for a PDDL feature the planner does not support."""
    return PDDLError(
        path,
        ctx.start.line,
        f"not supported: {what} (atr_tamp plans with instantaneous STRIPS/ADL actions only)",
    )


# -- validation --------------------------------------------------------------------------------


def _text(ctx: Any) -> str:
    """Return the source text of ``ctx`` with tokens separated by single spaces."""
    stream = ctx.parser.getTokenStream() if ctx.parser is not None else None
    if stream is None:
        return ctx.getText()
    tokens = stream.getTokens(ctx.start.tokenIndex, ctx.stop.tokenIndex + 1) or []
    words = [t.text for t in tokens if t.channel == Token.DEFAULT_CHANNEL]
    return " ".join(words).replace("( ", "(").replace(" )", ")")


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
    declared = list(declared)
    message = f"undefined {kind} '{name}'" + (f" in {where}" if where else "")
    close = difflib.get_close_matches(name, declared, n=1)
    if close:
        message += f" (did you mean '{close[0]}'?)"
    return f"{message}; declared {kind}s: {_listing(declared)}"


def _is_subtype(types: Mapping[str, str | None], t: str | None, ancestor: str | None) -> bool:
    """Return whether ``t`` is ``ancestor`` or a transitive subtype of it in ``types``."""
    if ancestor is None or ancestor == _OBJECT or t == ancestor:
        return True
    # Bounded by the number of types, so even a hand-built cyclic hierarchy terminates.
    for _ in range(len(types)):
        t = types.get(t) if t is not None else None
        if t is None:
            return False
        if t == ancestor:
            return True
    return False


class _Types:
    """Resolve written type names against the declared types of a domain."""

    def __init__(self, path: str | None, types: Mapping[str, str | None]) -> None:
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

    def resolve(self, r_type: Any, where: str) -> str | None:
        """Return the type of an ``r_type`` context, raising PDDLError if it is not declared."""
        return self.check(_type_name(self.path, r_type, where), r_type.start.line, where)


def _type_name(path: str | None, r_type: Any, where: str) -> str:
    """Return the name written in an ``r_type`` context; ``either`` types are not supported."""
    prims = r_type.primType()
    if len(prims) != 1 or r_type.getChildCount() != 1:
        raise PDDLError(
            path,
            r_type.start.line,
            f"type {_text(r_type)} in {where}: 'either' types are not supported",
        )
    return prims[0].getText()


def _typed_list(groups: Iterable[Any], untyped: Iterable[Any], items: str) -> list[Any]:
    """Return ``(node, r_type or None)`` of a typed name/variable list, in written order."""
    pairs = [(item, group.r_type()) for group in groups for item in getattr(group, items)()]
    pairs += [(item, None) for item in untyped]
    return sorted(pairs, key=lambda pair: _token(pair[0]).tokenIndex)


def _token(node: Any) -> Any:
    """Return the first token of a terminal node or a rule context."""
    return node.symbol if hasattr(node, "symbol") else node.start


def _variables(tvl: Any, types: _Types, where: str) -> list[tuple[str, str | None, int]]:
    """Return ``(variable, type, line)`` of a typedVariableList context, in written order."""
    if tvl is None:
        return []
    return [
        (
            var.getText(),
            types.default if r_type is None else types.resolve(r_type, where),
            var.symbol.line,
        )
        for var, r_type in _typed_list(tvl.singleTypeVarList(), tvl.VARIABLE(), "VARIABLE")
    ]


def _scope(tvl: Any, types: _Types, where: str) -> dict[str, str | None]:
    """Return ``{variable: type}`` of a typedVariableList context, refusing duplicates."""
    out: dict[str, str | None] = {}
    for name, t, line in _variables(tvl, types, where):
        if name in out:
            raise PDDLError(types.path, line, f"variable '{name}' is declared twice in {where}")
        out[name] = t
    return out


def _names(tnl: Any) -> Iterator[tuple[str, int, Any]]:
    """Yield ``(name, line, r_type or None)`` of a typedNameList context, in written order."""
    for name, r_type in _typed_list(tnl.singleTypeNameList(), tnl.name(), "name"):
        yield name.getText(), name.start.line, r_type


class _Atoms:
    """Check atoms, conditions and effects against declared predicates, objects and types."""

    def __init__(
        self,
        path: str | None,
        predicates: Mapping[str, tuple[str | None, ...]],
        objects: Mapping[str, str | None],
        types: Mapping[str, str | None],
        kind: str,
    ) -> None:
        self.path = path
        self.predicates = predicates
        self.objects = objects
        self.types = _Types(path, types)
        #: What the names in atoms are called: "constant" in a domain, "object" in a problem.
        self.kind = kind

    def check(
        self,
        predicate: str,
        args: tuple[str, ...],
        line: int | None,
        scope: Mapping[str, str | None],
        where: str,
    ) -> None:
        """Check one atom: its predicate, arity, variables, objects and their types."""
        atom = _atom_text(predicate, args)
        if predicate not in self.predicates:
            raise PDDLError(
                self.path, line, _unknown("predicate", predicate, self.predicates, where)
            )
        expected = self.predicates[predicate]
        if len(args) != len(expected):
            raise PDDLError(
                self.path,
                line,
                f"wrong arity in {where}: predicate '{predicate}' takes {len(expected)} "
                f"argument(s), but {atom} gives {len(args)}",
            )
        for index, (arg, ptype) in enumerate(zip(args, expected, strict=True), start=1):
            if arg.startswith("?"):
                if arg not in scope:
                    raise PDDLError(
                        self.path,
                        line,
                        f"undeclared variable '{arg}' in {atom} in {where}: it is neither a "
                        f"parameter nor bound by an enclosing forall/exists "
                        f"(in scope: {_listing(scope)})",
                    )
                continue
            if arg not in self.objects:
                raise PDDLError(
                    self.path,
                    line,
                    _unknown(self.kind, arg, self.objects, f"atom {atom} in {where}"),
                )
            otype = self.objects[arg]
            if not _is_subtype(self.types.types, otype, ptype):
                raise PDDLError(
                    self.path,
                    line,
                    f"type mismatch in atom {atom} in {where}: {self.kind} '{arg}' has type "
                    f"'{otype}', but argument {index} of predicate '{predicate}' must be of "
                    f"type '{ptype}'",
                )

    def term(self, term: Any, scope: Mapping[str, str | None], where: str) -> None:
        """Check a term context: a variable in scope or a declared name."""
        name = term.getText()
        line = term.start.line
        if name.startswith("?"):
            if name not in scope:
                raise PDDLError(
                    self.path,
                    line,
                    f"undeclared variable '{name}' in {where}: it is neither a parameter nor "
                    f"bound by an enclosing forall/exists (in scope: {_listing(scope)})",
                )
        elif name not in self.objects:
            raise PDDLError(self.path, line, _unknown(self.kind, name, self.objects, where))

    def formula(self, ctx: Any, scope: Mapping[str, str | None], where: str) -> None:
        """Check an atomicTermFormula context."""
        args = tuple(t.getText() for t in ctx.term())
        self.check(ctx.predicate().getText(), args, ctx.start.line, scope, where)

    def condition(self, gd: Any, scope: Mapping[str, str | None], where: str) -> None:
        """Check a goalDesc context and everything under it."""
        if gd is None:
            return
        if gd.atomicTermFormula() is not None:
            self.formula(gd.atomicTermFormula(), scope, where)
            return
        if gd.fComp() is not None:
            raise _unsupported(self.path, gd, f"numeric condition {_text(gd)} in {where}")
        keyword = gd.getChild(1).getText()
        if keyword == "=":
            for term in gd.term():
                self.term(term, scope, where)
        elif keyword in ("exists", "forall"):
            bound = _scope(gd.typedVariableList(), self.types, f"({keyword} ...) in {where}")
            for sub in gd.goalDesc():
                self.condition(sub, {**scope, **bound}, where)
        else:  # and, or, not, imply
            for sub in gd.goalDesc():
                self.condition(sub, scope, where)

    def effect(self, ctx: Any, scope: Mapping[str, str | None], where: str) -> None:
        """Check an effect context and everything under it."""
        for ce in ctx.cEffect():
            if ce.pEffect() is not None:
                self.p_effect(ce.pEffect(), scope, where)
            elif ce.getChild(1).getText() == "forall":
                bound = _scope(ce.typedVariableList(), self.types, f"(forall ...) in {where}")
                self.effect(ce.effect(), {**scope, **bound}, where)
            else:  # when
                self.condition(ce.goalDesc(), scope, where)
                for pe in ce.condEffect().pEffect():
                    self.p_effect(pe, scope, where)

    def p_effect(self, pe: Any, scope: Mapping[str, str | None], where: str) -> None:
        """Check a pEffect context: an add or a delete; numeric effects are not supported."""
        if pe.assignOp() is not None:
            raise _unsupported(self.path, pe, f"numeric effect {_text(pe)} in {where}")
        self.formula(pe.atomicTermFormula(), scope, where)


def _build_types(path: str, ctx: Any, typed: bool) -> dict[str, str | None]:
    """Return the type hierarchy of a typesDef context (or None) as ``{child: parent}``."""
    if ctx is None:
        return {_OBJECT: None} if typed else {}
    parents: dict[str, str] = {}
    lines: dict[str, int] = {}
    for name, line, r_type in _names(ctx.typedNameList()):
        where = f"the :types declaration of '{name}'"
        parent = _OBJECT if r_type is None else _type_name(path, r_type, where)
        if name == _OBJECT:
            if parent != _OBJECT:
                raise PDDLError(path, line, f"'object' is the root type; it cannot be a '{parent}'")
            continue
        if parents.get(name, parent) != parent:
            raise PDDLError(
                path,
                line,
                f"type '{name}' is declared with two parents, '{parents[name]}' (line "
                f"{lines[name]}) and '{parent}'",
            )
        parents[name] = parent
        lines.setdefault(name, line)
    for name, parent in parents.items():
        if parent != _OBJECT and parent not in parents:
            raise PDDLError(
                path,
                lines[name],
                _unknown(
                    "type", parent, [_OBJECT, *parents], f"the :types declaration of '{name}'"
                ),
            )
    for name in parents:
        chain = [name]
        while chain[-1] != _OBJECT:
            chain.append(parents[chain[-1]])
            if chain[-1] == name:
                raise PDDLError(
                    path, lines[name], f"the type hierarchy has a cycle: {' - '.join(chain)}"
                )
    return {_OBJECT: None, **parents}


def _build_domain(path: str, tree: Any) -> Domain:
    """Validate the parsed domain ``tree`` and return it as a Domain."""
    # Reject unsupported sections before pddlpy's listener walks into them.
    if tree.functionsDef() is not None:
        raise _unsupported(path, tree.functionsDef(), "numeric fluents (:functions)")
    if tree.constraints() is not None:
        raise _unsupported(path, tree.constraints(), "constraints (:constraints)")
    for structure in tree.structureDef():
        if structure.durativeActionDef() is not None:
            name = structure.durativeActionDef().actionSymbol().getText()
            raise _unsupported(path, structure, f"durative action '{name}'")
        if structure.derivedDef() is not None:
            raise _unsupported(path, structure, "derived predicates (:derived)")
    listener = DomainListener()
    ParseTreeWalker().walk(listener, tree)

    requirements = frozenset(listener.requirements)
    typed = tree.typesDef() is not None or ":typing" in requirements
    types = _build_types(path, tree.typesDef(), typed)
    resolver = _Types(path, types)

    constants: dict[str, str | None] = {}
    if tree.constantsDef() is not None:
        _add_names(path, resolver, tree.constantsDef().typedNameList(), constants, "constant")

    predicates: dict[str, tuple[str | None, ...]] = {}
    lines: dict[str, int] = {}
    if tree.predicatesDef() is not None:
        for skeleton in tree.predicatesDef().atomicFormulaSkeleton():
            name, line = skeleton.predicate().getText(), skeleton.start.line
            if name in predicates:
                first = lines[name]
                raise PDDLError(
                    path, line, f"predicate '{name}' is declared twice (first at line {first})"
                )
            params = _variables(skeleton.typedVariableList(), resolver, f"predicate '{name}'")
            # Variable names in a declaration do not matter; logistics declares (in ?obj ?obj).
            predicates[name] = tuple(t for _, t, _ in params)
            lines[name] = line

    atoms = _Atoms(path, predicates, constants, types, "constant")
    actions: dict[str, Action] = {}
    action_lines: dict[str, int] = {}
    for ctx in (structure.actionDef() for structure in tree.structureDef()):
        name, line = ctx.actionSymbol().getText(), ctx.start.line
        if name in actions:
            raise PDDLError(
                path,
                line,
                f"action '{name}' is defined twice (first at line {action_lines[name]})",
            )
        where = f"action '{name}'"
        params = _scope(ctx.typedVariableList(), resolver, f"the parameters of {where}")
        body = ctx.actionDefBody()
        if body.precondition() is not None:
            atoms.condition(body.precondition().goalDesc(), params, where)
        if body.effect() is not None:
            atoms.effect(body.effect(), params, where)
        operator = listener.operators[name]
        actions[name] = Action(
            name=name,
            parameters=tuple(params.items()),
            precondition=operator.precondition_tree,
            effect=operator.effect_tree if operator.effect_tree is not None else EffAnd([]),
        )
        action_lines[name] = line

    return Domain(
        name=tree.domainName().name().getText(),
        path=path,
        requirements=requirements,
        types=types,
        predicates=predicates,
        constants=constants,
        actions=actions,
    )


def _add_names(
    path: str | None, resolver: _Types, tnl: Any, out: dict[str, str | None], kind: str
) -> None:
    """Add the names of a typedNameList context to ``out``, checking their types."""
    for name, line, r_type in _names(tnl):
        t = resolver.default if r_type is None else resolver.resolve(r_type, f"{kind} '{name}'")
        _add_name(path, out, name, t, line, kind)


def _add_name(
    path: str | None,
    out: dict[str, str | None],
    name: str,
    t: str | None,
    line: int | None,
    kind: str,
) -> None:
    """Add ``name: t`` to ``out``, refusing one already there with another type."""
    if out.get(name, t) != t:
        raise PDDLError(
            path, line, f"{kind} '{name}' is declared with two types, '{out[name]}' and '{t}'"
        )
    out[name] = t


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


def _build_problem(path: str, tree: Any, domain: Domain) -> Problem:
    """Validate the parsed problem ``tree`` against ``domain`` and return it as a Problem."""
    if tree.metricSpec() is not None:
        raise _unsupported(path, tree.metricSpec(), "(:metric ...)")
    if tree.probConstraints() is not None:
        raise _unsupported(path, tree.probConstraints(), "constraints (:constraints)")
    domain_ctx = tree.problemDomain()
    domain_name = domain_ctx.name().getText()
    if domain_name != domain.name:
        shown = domain.path if domain.path is not None else "the domain"
        raise PDDLError(
            path,
            domain_ctx.start.line,
            f"problem {path} is for domain '{domain_name}' but the domain file {shown} "
            f"defines '{domain.name}'",
        )
    checker = _ProblemChecker(path, domain)
    if tree.objectDecl() is not None:
        for name, line, r_type in _names(tree.objectDecl().typedNameList()):
            t = None if r_type is None else checker.types.resolve(r_type, f"object '{name}'")
            checker.add_object(name, t, line)
    atoms = _Atoms(path, domain.predicates, checker.objects, domain.types, "object")

    state: set[tuple[str, ...]] = set()
    for element in tree.init().initEl():
        if element.fHead() is not None:
            raise _unsupported(path, element, f"numeric fluent {_text(element)} in :init")
        if element.NUMBER() is not None:
            raise _unsupported(path, element, f"timed initial literal {_text(element)} in :init")
        literal = element.nameLiteral()
        formula = literal.atomicNameFormula()
        atom = (formula.predicate().getText(), *(n.getText() for n in formula.name()))
        atoms.check(atom[0], atom[1:], formula.start.line, {}, ":init")
        # A negative initial literal states what the closed world assumes anyway.
        if not (literal.getChildCount() > 1 and literal.getChild(1).getText() == "not"):
            state.add(atom)

    goal_desc = tree.goal().goalDesc()
    atoms.condition(goal_desc, {}, ":goal")
    return Problem(
        name=tree.problemDecl().name().getText(),
        path=path,
        domain_name=domain_name,
        objects=checker.objects,
        init=frozenset(state),
        goal=_build_condition(goal_desc),
    )
