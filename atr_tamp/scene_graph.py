"""Scene graphs: objects, their spatial relations, and three lossless encodings.

A :class:`SceneGraph` holds a tabletop scene over a ``networkx.DiGraph``. Each node
is an object with the attributes ``type`` (one of
:data:`~atr_tamp.vocabulary.OBJECT_TYPES`), ``size`` (``(x, y, z)`` in metres, or
``None`` when unknown) and ``workspace`` (``None``, ``"inworkspace"`` or
``"beyondworkspace"``). Each edge ``a -> b`` carries the set ``relations`` of the
binary relations that hold from ``a`` to ``b`` (``on``, ``under``, ``nextto``).

A scene converts, without loss, to and from

* ground propositions, ``frozenset`` of tuples such as ``("on", "salt", "table")``
  and ``("inworkspace", "hook")`` (:meth:`SceneGraph.to_propositions`,
  :meth:`SceneGraph.from_propositions`; types and sizes travel beside them);
* PDDL problem text (:func:`to_pddl_problem`, :func:`from_pddl_problem`). PDDL has
  no place for sizes, so the writer puts each known size in a comment line
  ``;; size <object> <x> <y> <z>`` that the reader picks up again;
* a fixed-length ``float64`` task vector (:class:`TaskVectorLayout`), together
  with the task's skill contexts ``(skill, i, j)`` and its
  :class:`EnvironmentContext`.

An all-zero size means "unknown": :meth:`SceneGraph.add_object` stores it as
``None``, the task vector writes ``None`` as zeros, and decoding turns zeros back
into ``None``.

Task-vector layout for the default layout (``max_objects=6``,
``max_skill_contexts=1``); in general, with ``N`` object slots and ``S`` skill
contexts, the blocks are ``N, N, 3N, N, N, N, N`` numbers long (``9N`` for the
scene), then ``3S`` for the skill contexts and 7 for the environment:

=======  =====  =================================================================
Indices  Count  Content
=======  =====  =================================================================
0-5      6      presence bit of each slot (1 occupied, 0 empty)
6-11     6      type code of each slot (index in ``OBJECT_TYPES``; 0 when empty)
12-29    18     size x, y, z of each slot in metres, slot after slot (0 unknown)
30-35    6      workspace code (0 none, 1 ``inworkspace``, 2 ``beyondworkspace``)
36-41    6      ``on`` target: its slot + 1, or 0 when on nothing
42-47    6      ``under`` target: its slot + 1, or 0 when under nothing
48-53    6      ``nextto`` targets: the sum of ``2 ** slot`` over the targets
54-56    3      skill context: skill code + 1 (0 = padding), slot of i, slot of j
57-59    3      environment: camera position x, y, z in metres
60-62    3      environment: camera look-at target x, y, z in metres
63       1      environment: point-cloud noise standard deviation in metres
=======  =====  =================================================================

The first 54 numbers are the scene part of the paper's task vector (with its
six-bit presence mask). Slots are filled in :meth:`TaskVectorLayout.slot_order`:
objects sorted by type code, then by name, so the table (type code 0) takes slot
0 and occupied slots always come first. Padding skill contexts are all zeros and
come after the real ones.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import networkx as nx
import numpy as np

from atr_tamp.pddl_text import MAX_DEPTH
from atr_tamp.vocabulary import (
    MAX_OBJECTS,
    OBJECT_TYPES,
    PREDICATE_ARITY,
    RELATIONS,
    WORKSPACE_FACTS,
)

#: A ground atom: the predicate name, then its object names.
Proposition = tuple[str, ...]
#: An object's size (x, y, z) in metres.
Size = tuple[float, float, float]
#: A skill context ``(skill name, object i, object j)``.
SkillContext = tuple[str, str, str]

# Names are written to PDDL, which is case-insensitive, so only lowercase names
# survive the round trip unchanged.
_NAME_PATTERN = re.compile(r"[a-z][a-z0-9_-]*\Z")
# Predicates in the order propositions are written (relations first, as in problems/).
_PREDICATE_ORDER: dict[str, int] = {name: index for index, name in enumerate(PREDICATE_ARITY)}
_SIZE_COMMENT = re.compile(r";;\s*size\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s*\Z", re.IGNORECASE)
_TOKEN = re.compile(r"\(|\)|[^\s()]+")


class SceneGraphError(ValueError):
    """Report a scene, proposition, PDDL text or task vector that cannot be represented."""


# --------------------------------------------------------------------------- checks


#: Words PDDL's grammar reserves: an object of that name writes a problem no reader loads
#: (each measured with ``to_pddl_problem`` and the PDDL reader).
RESERVED_NAMES = frozenset({
    "all", "always", "and", "assign", "decrease", "define", "domain", "either", "end",
    "exists", "forall", "imply", "increase", "maximize", "minimize", "not", "number", "or",
    "preference", "problem", "sometime", "start", "when", "within",
})


def _check_name(name: object, what: str = "object name") -> str:
    if not isinstance(name, str) or not _NAME_PATTERN.match(name):
        raise SceneGraphError(
            f"invalid {what} {name!r}: use a lowercase PDDL name (a letter, then letters, "
            "digits, '-' or '_')"
        )
    if name in RESERVED_NAMES:
        raise SceneGraphError(f"invalid {what} {name!r}: it is a word PDDL reserves "
                              f"({', '.join(sorted(RESERVED_NAMES))}); choose another")
    return name


def _check_type(name: str, type_: object) -> str:
    if type_ not in OBJECT_TYPES:
        raise SceneGraphError(
            f"object {name!r} has unknown type {type_!r}; known types: {', '.join(OBJECT_TYPES)}"
        )
    return str(type_)


def _check_size(name: str, size: Iterable[float] | None) -> Size | None:
    if size is None:
        return None
    if isinstance(size, (str, bytes)):
        raise SceneGraphError(f"object {name!r} has invalid size {size!r}: give three lengths "
                              "(x, y, z) in metres, not a string")
    try:
        # Adding 0.0 turns -0.0 into 0.0, so equal sizes also print the same.
        values = tuple(float(value) + 0.0 for value in size)
    except (TypeError, ValueError):
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in values):
        raise SceneGraphError(
            f"object {name!r} has invalid size {size!r}: give three finite, non-negative "
            "lengths (x, y, z) in metres"
        )
    if values == (0.0, 0.0, 0.0):
        return None
    return (values[0], values[1], values[2])


def _check_workspace(name: str, workspace: object) -> str | None:
    if workspace is not None and workspace not in WORKSPACE_FACTS:
        raise SceneGraphError(
            f"object {name!r} has unknown workspace fact {workspace!r}; use None or one of "
            f"{', '.join(WORKSPACE_FACTS)}"
        )
    return None if workspace is None else str(workspace)


def _check_relation(relation: object) -> str:
    if relation not in RELATIONS:
        raise SceneGraphError(
            f"unknown relation {relation!r}; known relations: {', '.join(RELATIONS)}"
        )
    return str(relation)


def _format_atom(atom: Sequence[str]) -> str:
    return "(" + " ".join(atom) + ")"


def _check_atom(atom: Iterable[str], objects: Mapping[str, str]) -> Proposition:
    """Return ``atom`` as a tuple after checking its predicate, arity and objects."""
    parts = tuple(atom)
    if not parts or parts[0] not in PREDICATE_ARITY:
        predicate = parts[0] if parts else None
        raise SceneGraphError(
            f"unknown predicate {predicate!r} in {parts!r}; known predicates: "
            f"{', '.join(PREDICATE_ARITY)}"
        )
    arity = PREDICATE_ARITY[parts[0]]
    if len(parts) != arity + 1:
        raise SceneGraphError(
            f"{_format_atom(map(str, parts))}: {parts[0]!r} takes {arity} object(s), "
            f"got {len(parts) - 1}"
        )
    for name in parts[1:]:
        if name not in objects:
            raise SceneGraphError(
                f"{_format_atom(map(str, parts))} names unknown object {name!r}; "
                f"objects: {', '.join(objects) or '(none)'}"
            )
    return parts


def _sorted_atoms(atoms: Iterable[Proposition]) -> list[Proposition]:
    return sorted(atoms, key=lambda atom: (_PREDICATE_ORDER[atom[0]], atom[1:]))


# ---------------------------------------------------------------------- scene graph


class SceneGraph:
    """A tabletop scene: typed objects with sizes, workspace facts and binary relations.

    Relations are stored as directed edges ``a -> b`` whose ``relations`` attribute is
    the set of relation names holding from ``a`` to ``b``. The graph itself allows
    any number of relations per object (a goal may state anything); the task vector
    additionally requires at most one ``on`` and one ``under`` target per object.
    Object names are lowercase PDDL names, since PDDL ignores case. Equality compares
    objects (types, sizes, workspace facts) and relations, not insertion order.
    """

    def __init__(self) -> None:
        self._graph = nx.DiGraph()

    # -- building ------------------------------------------------------------------

    def add_object(
        self,
        name: str,
        type: str,
        size: Iterable[float] | None = None,
        workspace: str | None = None,
    ) -> None:
        """Add an object to the scene.

        Args:
            name: A lowercase PDDL name, unique in the scene.
            type: One of ``OBJECT_TYPES``.
            size: ``(x, y, z)`` in metres; ``None`` or all zeros means unknown.
            workspace: ``None``, ``"inworkspace"`` or ``"beyondworkspace"``.

        Raises:
            SceneGraphError: If the name is invalid or taken, or the type, size or
                workspace fact is invalid.
        """
        _check_name(name)
        if name in self._graph:
            raise SceneGraphError(f"object {name!r} is already in the scene")
        node = {
            "type": _check_type(name, type),
            "size": _check_size(name, size),
            "workspace": _check_workspace(name, workspace),
        }
        self._graph.add_node(name, **node)

    def remove_object(self, name: str) -> None:
        """Remove an object and every relation that names it.

        Raises:
            SceneGraphError: If the object is not in the scene.
        """
        self._require(name)
        self._graph.remove_node(name)

    def set_size(self, name: str, size: Iterable[float] | None) -> None:
        """Set an object's size ``(x, y, z)`` in metres (``None`` or zeros: unknown).

        Raises:
            SceneGraphError: If the object is not in the scene or the size is invalid.
        """
        self._require(name)["size"] = _check_size(name, size)

    def set_workspace(self, name: str, workspace: str | None) -> None:
        """Set (or, with ``None``, clear) an object's workspace fact.

        Raises:
            SceneGraphError: If the object is unknown or the fact is invalid.
        """
        self._require(name)
        self._graph.nodes[name]["workspace"] = _check_workspace(name, workspace)

    def add_relation(self, relation: str, a: str, b: str) -> None:
        """State ``(relation a b)``; adding a relation that already holds does nothing.

        Raises:
            SceneGraphError: If the relation is unknown, an object is not in the scene,
                or ``a`` and ``b`` are the same object.
        """
        _check_relation(relation)
        for name in (a, b):
            if name not in self._graph:
                raise SceneGraphError(
                    f"relation ({relation} {a} {b}) names unknown object {name!r}; add it "
                    f"with add_object first (objects: {', '.join(self._graph) or '(none)'})"
                )
        if a == b:
            raise SceneGraphError(f"relation ({relation} {a} {b}) relates {a!r} to itself")
        if self._graph.has_edge(a, b):
            self._graph.edges[a, b]["relations"].add(relation)
        else:
            self._graph.add_edge(a, b, relations={relation})

    def remove_relation(self, relation: str, a: str, b: str) -> None:
        """Retract ``(relation a b)``.

        Raises:
            SceneGraphError: If the relation is unknown or does not hold.
        """
        _check_relation(relation)
        if not self.has(relation, a, b):
            raise SceneGraphError(f"({relation} {a} {b}) does not hold, so it cannot be removed")
        relations = self._graph.edges[a, b]["relations"]
        relations.discard(relation)
        if not relations:
            self._graph.remove_edge(a, b)

    # -- reading ---------------------------------------------------------------------

    def objects(self) -> dict[str, str]:
        """Return a new mapping from object name to type, in insertion order."""
        return {name: data["type"] for name, data in self._graph.nodes(data=True)}

    def object_type(self, name: str) -> str:
        """Return the type of an object.

        Raises:
            SceneGraphError: If the object is not in the scene.
        """
        return self._require(name)["type"]

    def size(self, name: str) -> Size | None:
        """Return the size ``(x, y, z)`` of an object in metres, or ``None`` if unknown.

        Raises:
            SceneGraphError: If the object is not in the scene.
        """
        return self._require(name)["size"]

    def sizes(self) -> dict[str, Size]:
        """Return a new mapping from object name to size, for the objects with known size."""
        return {
            name: data["size"]
            for name, data in self._graph.nodes(data=True)
            if data["size"] is not None
        }

    def workspace(self, name: str) -> str | None:
        """Return the workspace fact of an object, or ``None`` if it has none.

        Raises:
            SceneGraphError: If the object is not in the scene.
        """
        return self._require(name)["workspace"]

    def relations(self, relation: str | None = None) -> frozenset[tuple[str, str, str]]:
        """Return the binary atoms ``(relation, a, b)``, optionally of one relation only.

        Raises:
            SceneGraphError: If ``relation`` is given and unknown.
        """
        if relation is not None:
            _check_relation(relation)
        return frozenset(
            (name, a, b)
            for a, b, data in self._graph.edges(data=True)
            for name in data["relations"]
            if relation is None or name == relation
        )

    def targets(self, relation: str, name: str) -> tuple[str, ...]:
        """Return, sorted, the objects ``b`` with ``(relation name b)``.

        Raises:
            SceneGraphError: If the relation or the object is unknown.
        """
        _check_relation(relation)
        self._require(name)
        return tuple(
            sorted(b for b, data in self._graph.adj[name].items() if relation in data["relations"])
        )

    def has(self, predicate: str, *args: str) -> bool:
        """Return whether the ground atom ``(predicate *args)`` holds.

        An atom that names an object not in the scene does not hold.

        Raises:
            SceneGraphError: If the predicate is unknown or given the wrong number of
                objects.
        """
        if predicate not in PREDICATE_ARITY:
            raise SceneGraphError(
                f"unknown predicate {predicate!r}; known predicates: {', '.join(PREDICATE_ARITY)}"
            )
        if len(args) != PREDICATE_ARITY[predicate]:
            raise SceneGraphError(
                f"{predicate!r} takes {PREDICATE_ARITY[predicate]} object(s), got {len(args)}"
            )
        if any(name not in self._graph for name in args):
            return False
        if predicate in WORKSPACE_FACTS:
            return self._graph.nodes[args[0]]["workspace"] == predicate
        a, b = args
        return self._graph.has_edge(a, b) and predicate in self._graph.edges[a, b]["relations"]

    def __contains__(self, name: object) -> bool:
        return name in self._graph

    def __len__(self) -> int:
        return self._graph.number_of_nodes()

    def __iter__(self) -> Iterator[str]:
        return iter(self._graph)

    # -- conversions -------------------------------------------------------------------

    def to_propositions(self) -> frozenset[Proposition]:
        """Return every fact the scene states as ground atoms.

        Types and sizes are not atoms; pass :meth:`objects` and :meth:`sizes` to
        :meth:`from_propositions` alongside the atoms to rebuild the scene.
        """
        facts: set[Proposition] = set(self.relations())
        facts.update(
            (data["workspace"], name)
            for name, data in self._graph.nodes(data=True)
            if data["workspace"] is not None
        )
        return frozenset(facts)

    @classmethod
    def from_propositions(
        cls,
        objects: Mapping[str, str],
        propositions: Iterable[Sequence[str]],
        sizes: Mapping[str, Iterable[float]] | None = None,
    ) -> SceneGraph:
        """Build a scene from typed objects, ground atoms and, optionally, sizes.

        Args:
            objects: Object name to type.
            propositions: Ground atoms such as ``("on", "salt", "table")``.
            sizes: Object name to ``(x, y, z)`` in metres; missing objects have
                unknown size.

        Raises:
            SceneGraphError: If an object, type, size or atom is invalid, or one object
                is both ``inworkspace`` and ``beyondworkspace``.
        """
        sizes = sizes or {}
        for name in sizes:
            if name not in objects:
                raise SceneGraphError(f"size given for unknown object {name!r}")
        graph = cls()
        for name, type_ in objects.items():
            graph.add_object(name, type_, sizes.get(name))
        for atom in propositions:
            predicate, *args = _check_atom(atom, objects)
            if predicate in WORKSPACE_FACTS:
                current = graph.workspace(args[0])
                if current is not None and current != predicate:
                    raise SceneGraphError(
                        f"object {args[0]!r} is both {current} and {predicate}; give it one "
                        "workspace fact"
                    )
                graph.set_workspace(args[0], predicate)
            else:
                graph.add_relation(predicate, args[0], args[1])
        return graph

    def to_networkx(self) -> nx.DiGraph:
        """Return an independent copy of the underlying ``networkx.DiGraph``."""
        graph = nx.DiGraph()
        graph.add_nodes_from((name, dict(data)) for name, data in self._graph.nodes(data=True))
        graph.add_edges_from(
            (a, b, {"relations": set(data["relations"])})
            for a, b, data in self._graph.edges(data=True)
        )
        return graph

    def copy(self) -> SceneGraph:
        """Return an independent copy of the scene."""
        other = SceneGraph()
        other._graph = self.to_networkx()
        return other

    # -- comparison and display ----------------------------------------------------

    def _nodes(self) -> dict[str, tuple[str, Size | None, str | None]]:
        return {
            name: (data["type"], data["size"], data["workspace"])
            for name, data in self._graph.nodes(data=True)
        }

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SceneGraph):
            return NotImplemented
        return self._nodes() == other._nodes() and self.relations() == other.relations()

    __hash__ = None  # type: ignore[assignment]  # mutable, so unhashable

    def __repr__(self) -> str:
        objects = []
        for name, (type_, size, _) in self._nodes().items():
            text = f"{name} - {type_}"
            if size is not None:
                text += " [" + " x ".join(f"{v:g}" for v in size) + "]"
            objects.append(text)
        facts = " ".join(_format_atom(atom) for atom in _sorted_atoms(self.to_propositions()))
        return f"SceneGraph({', '.join(objects)}{'; ' + facts if facts else ''})"

    def _require(self, name: str) -> dict:
        if name not in self._graph:
            raise SceneGraphError(
                f"unknown object {name!r}; objects: {', '.join(self._graph) or '(none)'}"
            )
        return self._graph.nodes[name]


# ----------------------------------------------------------------------------- PDDL


class GoalAtoms(frozenset):
    """A goal read from PDDL: the set of its positive atoms, with the rest beside it.

    As a set it holds the atoms the goal requires true, so a caller that wants only
    positive goal atoms (``atom in goal``, ``for atom in goal``) gets them. The goal's
    other conjuncts travel as attributes:

    * ``negated``: the atoms the goal requires false, its ``(not (on a b))`` conjuncts;
    * ``conditions``: every other conjunct (``(or ...)``, ``(imply ...)``,
      ``(exists ...)``, ``(forall ...)``, ``(= ...)``, a negated formula), as canonical
      PDDL text in the order written.

    It compares, hashes and combines as the plain ``frozenset`` of its positive atoms;
    compare :attr:`negated` and :attr:`conditions` too where they matter.
    """

    negated: frozenset[Proposition]
    conditions: tuple[str, ...]

    def __new__(cls, atoms: Iterable[Proposition] = (), negated: Iterable[Proposition] = (),
                conditions: Iterable[str] = ()) -> GoalAtoms:
        """Return the goal of positive ``atoms``, ``negated`` atoms and other ``conditions``."""
        goal = super().__new__(cls, (tuple(atom) for atom in atoms))
        goal.negated = frozenset(tuple(atom) for atom in negated)
        goal.conditions = tuple(conditions)
        return goal

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (tuple(self), tuple(self.negated), self.conditions))

    @property
    def literals(self) -> tuple[Any, ...]:
        """Return the literals in the executor's form: atoms, then ``("not", atom)``."""
        return (*_sorted_atoms(self), *(("not", atom) for atom in _sorted_atoms(self.negated)))

    @property
    def is_conjunction_of_literals(self) -> bool:
        """Return whether the goal is only atoms and negated atoms (no other conditions)."""
        return not self.conditions

    def __repr__(self) -> str:
        parts = [_format_atom(atom) for atom in _sorted_atoms(self)]
        parts += [f"(not {_format_atom(atom)})" for atom in _sorted_atoms(self.negated)]
        return f"GoalAtoms({' '.join(parts + list(self.conditions))})"


class ParsedProblem(NamedTuple):
    """A problem read by :func:`from_pddl_problem`; unpacks as ``(start, goal, name)``."""

    start: SceneGraph
    """The initial scene, with sizes from ``;; size`` comments."""
    goal: GoalAtoms
    """The goal: as a set its positive atoms; its negated atoms and other conditions in
    ``goal.negated`` and ``goal.conditions``."""
    name: str
    """The problem name."""


def to_pddl_problem(
    start: SceneGraph,
    goal: SceneGraph | GoalAtoms | Iterable[Sequence[Any]],
    name: str = "task",
    domain: str = "tabletop",
) -> str:
    """Write a PDDL problem whose init is ``start`` and whose goal is ``goal``.

    Objects are listed by type, init and goal atoms in a fixed order, and every known
    size as a comment line ``;; size <object> <x> <y> <z>`` that
    :func:`from_pddl_problem` reads back.

    Args:
        start: The initial scene.
        goal: A scene whose atoms (relations and workspace facts; not its types or
            sizes) form the goal, or the goal atoms themselves, where ``("not", atom)``
            asks for ``atom`` to be false; a :class:`GoalAtoms` (as
            :func:`from_pddl_problem` returns) also writes its negated atoms and its
            other conditions.
        name: The problem name.
        domain: The domain name.

    Returns:
        The problem text, ending in a newline.

    Raises:
        SceneGraphError: If a name is invalid, or the goal names an object that is not
            in ``start`` (or, for a goal scene, gives it another type).
    """
    _check_name(name, "problem name")
    _check_name(domain, "domain name")
    objects = start.objects()
    if isinstance(goal, SceneGraph):
        for obj, type_ in goal.objects().items():
            if obj not in objects:
                raise SceneGraphError(f"goal object {obj!r} is not in the start scene")
            if objects[obj] != type_:
                raise SceneGraphError(
                    f"goal object {obj!r} has type {type_!r} but {objects[obj]!r} in the "
                    "start scene"
                )
        goal_atoms = goal.to_propositions()
        negated: frozenset[Proposition] = frozenset()
        conditions: tuple[str, ...] = ()
    else:
        positive, negative = set(), set()
        for item in goal:
            if len(item) == 2 and item[0] == "not" and not isinstance(item[1], str):
                negative.add(_check_atom(item[1], objects))
            else:
                positive.add(_check_atom(item, objects))
        goal_atoms, negated = frozenset(positive), frozenset(negative)
        conditions = goal.conditions if isinstance(goal, GoalAtoms) else ()
        if isinstance(goal, GoalAtoms):
            negated |= frozenset(_check_atom(atom, objects) for atom in goal.negated)
        for condition in conditions:
            # Written as read: check that it is one formula over the scene's objects.
            root, _ = _read_sexpressions(condition, "goal condition")
            if len(root) != 1 or not isinstance(root[0], _SList):
                raise SceneGraphError(f"goal condition {condition!r} is not one formula")
            _check_formula(root[0], objects, "goal condition", frozenset())

    lines: list[str] = []
    sizes = start.sizes()
    if sizes:
        lines.append(";; Object sizes x y z in metres, read by atr_tamp.scene_graph:")
        lines.extend(
            f";; size {obj} {size[0]!r} {size[1]!r} {size[2]!r}"
            for obj, size in sorted(sizes.items())
        )
    lines += [f"(define (problem {name})", f"  (:domain {domain})", "  (:objects"]
    for type_ in OBJECT_TYPES:
        names = sorted(obj for obj, t in objects.items() if t == type_)
        if names:
            lines.append(f"    {' '.join(names)} - {type_}")
    lines[-1] += ")"
    lines.append("  (:init")
    lines.extend(f"    {_format_atom(atom)}" for atom in _sorted_atoms(start.to_propositions()))
    lines[-1] += ")"
    lines.append("  (:goal (and")
    lines.extend(f"    {_format_atom(atom)}" for atom in _sorted_atoms(goal_atoms))
    lines.extend(f"    (not {_format_atom(atom)})" for atom in _sorted_atoms(negated))
    lines.extend(f"    {condition}" for condition in conditions)
    lines[-1] += ")))"
    return "\n".join(lines) + "\n"


class _Sym(str):
    """A lowercased symbol that remembers its line."""

    line: int

    def __new__(cls, value: str, line: int) -> _Sym:
        symbol = super().__new__(cls, value)
        symbol.line = line
        return symbol


class _SList(list):
    """A parenthesised list that remembers the line of its opening parenthesis."""

    def __init__(self, line: int) -> None:
        super().__init__()
        self.line = line


def _read_sexpressions(
    text: str, source: str
) -> tuple[_SList, list[tuple[str, tuple[str, str, str], int]]]:
    """Return the top-level s-expressions of ``text`` and its ``;; size`` comments."""
    root = _SList(1)
    stack = [root]
    size_comments = []
    for number, line in enumerate(text.splitlines(), start=1):
        code, semicolon, comment = line.partition(";")
        if semicolon:
            match = _SIZE_COMMENT.match(";" + comment.rstrip())
            if match:
                obj, x, y, z = match.groups()
                size_comments.append((obj.lower(), (x, y, z), number))
        for token in _TOKEN.findall(code):
            if token == "(":
                if len(stack) > MAX_DEPTH:  # the checks below recurse this deep
                    raise SceneGraphError(f"{source}:{number}: the parentheses nest more than "
                                          f"{MAX_DEPTH} levels deep, deeper than atr-tamp reads")
                node = _SList(number)
                stack[-1].append(node)
                stack.append(node)
            elif token == ")":
                if len(stack) == 1:
                    raise SceneGraphError(f"{source}:{number}: unexpected ')'")
                stack.pop()
            else:
                stack[-1].append(_Sym(token.lower(), number))
    if len(stack) > 1:
        raise SceneGraphError(f"{source}:{stack[-1].line}: '(' is never closed")
    return root, size_comments


def _symbols(node: _SList, source: str, what: str) -> list[_Sym]:
    for item in node:
        if not isinstance(item, _Sym):
            raise SceneGraphError(f"{source}:{item.line}: unexpected list in {what}")
    return list(node)


#: The connectives and quantifiers of a goal formula, with their number of arguments
#: (``None``: any number).
_CONNECTIVES: dict[str, int | None] = {
    "and": None, "or": None, "not": 1, "imply": 2, "exists": 2, "forall": 2, "=": 2,
}


def _atom(node: object, objects: Mapping[str, str], source: str, line: int,
          section: str = ":init") -> Proposition:
    if not isinstance(node, _SList):
        raise SceneGraphError(f"{source}:{line}: expected an atom such as (on a b), got {node!r}")
    if node and node[0] in _CONNECTIVES:
        raise SceneGraphError(
            f"{source}:{node.line}: ({node[0]} ...) in {section}: an initial state is a list "
            "of ground atoms, such as (on a b) or (not (on a b))"
        )
    parts = _symbols(node, source, "an atom")
    try:
        return _check_atom((str(part) for part in parts), objects)
    except SceneGraphError as error:
        raise SceneGraphError(f"{source}:{node.line}: {error}") from None


def _unparse(node: object) -> str:
    """Return an s-expression as canonical PDDL text: lowercase, single spaces."""
    if isinstance(node, _SList):
        return "(" + " ".join(_unparse(item) for item in node) + ")"
    return str(node)


def _is_atom(node: object) -> bool:
    return isinstance(node, _SList) and bool(node) and all(isinstance(i, _Sym) for i in node) \
        and node[0] not in _CONNECTIVES


def _check_formula(node: object, objects: Mapping[str, str], source: str,
                   bound: frozenset[str]) -> None:
    """Check a goal formula: known connectives and predicates, objects or bound variables."""
    line = getattr(node, "line", "?")
    if not (isinstance(node, _SList) and node and isinstance(node[0], _Sym)):
        raise SceneGraphError(f"{source}:{line}: expected a formula such as (on a b), "
                              f"got {_unparse(node)}")
    head, args = str(node[0]), node[1:]
    if head not in _CONNECTIVES:
        terms = _symbols(node, source, "an atom")[1:]
        if head not in PREDICATE_ARITY:
            raise SceneGraphError(f"{source}:{line}: unknown predicate {head!r} in "
                                  f"{_unparse(node)}; known predicates: "
                                  f"{', '.join(PREDICATE_ARITY)}")
        if len(terms) != PREDICATE_ARITY[head]:
            raise SceneGraphError(f"{source}:{line}: {_unparse(node)}: {head!r} takes "
                                  f"{PREDICATE_ARITY[head]} object(s), got {len(terms)}")
        for term in terms:
            _check_term(term, objects, bound, source, node)
        return
    arity = _CONNECTIVES[head]
    if arity is not None and len(args) != arity:
        raise SceneGraphError(f"{source}:{line}: ({head} ...) takes {arity} argument(s), got "
                              f"{len(args)}: {_unparse(node)}")
    if head == "=":
        for term in _symbols(node, source, "(= ...)")[1:]:
            _check_term(term, objects, bound, source, node)
    elif head in ("exists", "forall"):
        variables = args[0]
        if not isinstance(variables, _SList):
            raise SceneGraphError(f"{source}:{line}: ({head} ...) needs a variable list such "
                                  f"as (?x - box), got {_unparse(variables)}")
        names = [v for v in _symbols(variables, source, f"({head} ...)") if v.startswith("?")]
        if not names:
            raise SceneGraphError(f"{source}:{line}: ({head} ...) binds no variable: "
                                  f"{_unparse(node)}")
        _check_formula(args[1], objects, source, bound | frozenset(names))
    else:
        for child in args:
            _check_formula(child, objects, source, bound)


def _check_term(term: str, objects: Mapping[str, str], bound: frozenset[str], source: str,
                node: _SList) -> None:
    if term.startswith("?"):
        if term not in bound:
            raise SceneGraphError(f"{source}:{node.line}: {_unparse(node)} uses variable "
                                  f"{term!r}, which no exists or forall binds")
    elif term not in objects:
        raise SceneGraphError(f"{source}:{node.line}: {_unparse(node)} names unknown object "
                              f"{term!r}; objects: {', '.join(objects) or '(none)'}")


def _goal(formula: object, objects: Mapping[str, str], source: str, line: int) -> GoalAtoms:
    """Split a goal formula into positive atoms, negated atoms and other conditions."""
    conjuncts = [formula]
    flat: list[object] = []
    while conjuncts:
        node = conjuncts.pop(0)
        if isinstance(node, _SList) and node and node[0] == "and":
            conjuncts[:0] = node[1:]
        else:
            flat.append(node)
    positive, negative, conditions = set(), set(), []
    for node in flat:
        if _is_atom(node):
            positive.add(_atom(node, objects, source, line))
        elif (isinstance(node, _SList) and len(node) == 2 and node[0] == "not"
              and _is_atom(node[1])):
            negative.add(_atom(node[1], objects, source, line))
        else:
            _check_formula(node, objects, source, frozenset())
            conditions.append(_unparse(node))
    return GoalAtoms(positive, negative, conditions)


def _parse_objects(node: _SList, source: str) -> dict[str, str]:
    objects: dict[str, str] = {}
    pending: list[_Sym] = []
    items = _symbols(node, source, "(:objects ...)")[1:]
    index = 0
    while index < len(items):
        item = items[index]
        if item == "-":
            if index + 1 >= len(items):
                raise SceneGraphError(f"{source}:{item.line}: '-' without a type")
            if not pending:
                raise SceneGraphError(f"{source}:{item.line}: type without objects")
            type_ = items[index + 1]
            for obj in pending:
                if obj in objects:
                    raise SceneGraphError(f"{source}:{obj.line}: object {obj!r} listed twice")
                try:
                    objects[_check_name(str(obj))] = _check_type(str(obj), str(type_))
                except SceneGraphError as error:
                    raise SceneGraphError(f"{source}:{obj.line}: {error}") from None
            pending = []
            index += 2
        else:
            pending.append(item)
            index += 1
    if pending:
        raise SceneGraphError(
            f"{source}:{pending[0].line}: object(s) {', '.join(pending)} have no type; "
            "write 'name - type'"
        )
    return objects


def from_pddl_problem(text: str, source: str = "<pddl>") -> ParsedProblem:
    """Read a problem written by :func:`to_pddl_problem` (or in the same simple form).

    The reader accepts ``;`` comments, any letter case (names are lowercased),
    ``(:requirements ...)``, typed object lists, an init of ground atoms (a negated one,
    ``(not (on a b))``, states what the closed world assumes and is dropped), and any
    goal formula over the vocabulary's predicates: atoms, ``not``, ``and``, ``or``,
    ``imply``, ``exists``, ``forall`` and ``=``. The goal comes back as a
    :class:`GoalAtoms`: the set of the atoms its conjunction requires, with the
    negated atoms in ``negated`` and every other conjunct in ``conditions``. Comment
    lines ``;; size <object> <x> <y> <z>`` give object sizes in metres.

    Args:
        text: The problem text.
        source: The name used in error messages, such as the file path.

    Returns:
        The initial scene, the goal atoms and the problem name.

    Raises:
        SceneGraphError: If the text is not such a problem; the message gives the
            source and line.
    """
    root, size_comments = _read_sexpressions(text, source)
    if len(root) != 1 or not isinstance(root[0], _SList):
        raise SceneGraphError(f"{source}: expected exactly one (define (problem ...) ...) form")
    define = root[0]
    if len(define) < 2 or define[0] != "define":
        raise SceneGraphError(f"{source}:{define.line}: expected (define (problem ...) ...)")
    header = define[1]
    if not (isinstance(header, _SList) and len(header) == 2 and header[0] == "problem"):
        raise SceneGraphError(f"{source}:{define.line}: expected (problem <name>) after define")
    name = str(header[1])

    sections: dict[str, _SList] = {}
    for section in define[2:]:
        if not (isinstance(section, _SList) and section and isinstance(section[0], _Sym)):
            line = section.line if isinstance(section, (_Sym, _SList)) else define.line
            raise SceneGraphError(f"{source}:{line}: expected a section such as (:init ...)")
        key = str(section[0])
        if key not in (":domain", ":requirements", ":objects", ":init", ":goal"):
            raise SceneGraphError(
                f"{source}:{section.line}: unsupported section {key!r}; expected :domain, "
                ":requirements, :objects, :init or :goal"
            )
        if key in sections:
            raise SceneGraphError(f"{source}:{section.line}: section {key!r} given twice")
        sections[key] = section
    for key in (":domain", ":init", ":goal"):
        if key not in sections:
            raise SceneGraphError(f"{source}:{define.line}: missing ({key} ...) section")

    objects = _parse_objects(sections[":objects"], source) if ":objects" in sections else {}
    init = []
    for node in sections[":init"][1:]:
        if isinstance(node, _SList) and len(node) == 2 and node[0] == "not":
            # A negative initial literal states what the closed world assumes anyway (as
            # atr_tamp.pddl reads it): check it, then drop it.
            _atom(node[1], objects, source, node.line)
            continue
        init.append(_atom(node, objects, source, getattr(node, "line", sections[":init"].line)))

    goal_section = sections[":goal"]
    if len(goal_section) != 2:
        raise SceneGraphError(f"{source}:{goal_section.line}: (:goal ...) takes one formula")
    goal = _goal(goal_section[1], objects, source, goal_section.line)

    sizes: dict[str, Size] = {}
    for obj, values, line in size_comments:
        if obj not in objects:
            raise SceneGraphError(f"{source}:{line}: size comment for unknown object {obj!r}")
        try:
            size = tuple(float(value) for value in values)
        except ValueError:
            raise SceneGraphError(
                f"{source}:{line}: size of {obj!r} must be three numbers, got {' '.join(values)}"
            ) from None
        sizes[obj] = (size[0], size[1], size[2])
    try:
        start = SceneGraph.from_propositions(objects, init, sizes)
    except SceneGraphError as error:
        raise SceneGraphError(f"{source}: {error}") from None
    return ParsedProblem(start, goal, name)


# ---------------------------------------------------------------------- task vector


def _triple(values: Iterable[float], what: str) -> tuple[float, float, float]:
    try:
        floats = tuple(float(value) for value in values)
    except (TypeError, ValueError):
        floats = ()
    if len(floats) != 3 or not all(math.isfinite(value) for value in floats):
        raise SceneGraphError(f"{what} must be three finite numbers, got {values!r}")
    return (floats[0], floats[1], floats[2])


@dataclass(frozen=True)
class EnvironmentContext:
    """The environment part of a task: the camera pose and the point-cloud noise.

    Coordinates are in the world frame (the robot's base frame, see
    ``atr_tamp.sim.layout``), in metres. The defaults put the camera across the table,
    looking back at the robot's workspace.
    """

    camera_position: tuple[float, float, float] = (1.35, 0.0, 0.85)
    """Position of the camera."""
    camera_target: tuple[float, float, float] = (0.45, 0.0, 0.0)
    """Point the camera looks at."""
    point_noise: float = 0.0
    """Standard deviation of the Gaussian noise added to each point, in metres."""

    LENGTH: ClassVar[int] = 7
    """Number of task-vector entries: position (3), target (3), noise (1)."""

    def __post_init__(self) -> None:
        position = _triple(self.camera_position, "camera_position")
        target = _triple(self.camera_target, "camera_target")
        if position == target:
            raise SceneGraphError("camera_position and camera_target must differ")
        try:
            noise = float(self.point_noise)
        except (TypeError, ValueError):
            noise = math.nan
        if not (math.isfinite(noise) and noise >= 0.0):
            raise SceneGraphError(f"point_noise must be finite and >= 0, got {self.point_noise!r}")
        object.__setattr__(self, "camera_position", position)
        object.__setattr__(self, "camera_target", target)
        object.__setattr__(self, "point_noise", noise)

    def to_vector(self) -> np.ndarray:
        """Return the 7 task-vector entries as a ``float64`` array."""
        return np.array(
            [*self.camera_position, *self.camera_target, self.point_noise], dtype=np.float64
        )

    @classmethod
    def from_vector(cls, values: Sequence[float] | np.ndarray) -> EnvironmentContext:
        """Build a context from the 7 entries written by :meth:`to_vector`.

        Raises:
            SceneGraphError: If there are not 7 entries or they form no valid context.
        """
        values = [float(value) for value in values]
        if len(values) != cls.LENGTH:
            raise SceneGraphError(
                f"an environment context has {cls.LENGTH} entries, got {len(values)}"
            )
        return cls(tuple(values[0:3]), tuple(values[3:6]), values[6])  # type: ignore[arg-type]


def _as_int(value: float, what: str) -> int:
    if not float(value).is_integer():
        raise SceneGraphError(f"{what} must be a whole number, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class TaskVectorLayout:
    """The layout of the fixed-length task vector; see the module docstring for the table.

    Record a layout with every checkpoint that depends on it: vectors of different
    layouts are not comparable.
    """

    max_objects: int = MAX_OBJECTS
    """Number of object slots, the table included."""
    max_skill_contexts: int = 1
    """Number of skill contexts; shorter sequences are padded with zeros."""
    skills: tuple[str, ...] | None = None
    """Skill names; a skill's code is its index plus one (0 pads). None takes the skill
    registry's names (sorted), so a layout built today and one built after installing
    another plugin may differ: record the layout with whatever depends on it."""

    def __post_init__(self) -> None:
        if self.skills is None:
            from atr_tamp.skill import REGISTRY

            object.__setattr__(self, "skills", tuple(REGISTRY.names()))
        if not (isinstance(self.max_objects, int) and 1 <= self.max_objects <= 52):
            # 52 keeps the nextto bitmask exact in a float64.
            raise SceneGraphError(f"max_objects must be in 1..52, got {self.max_objects!r}")
        if not (isinstance(self.max_skill_contexts, int) and self.max_skill_contexts >= 0):
            raise SceneGraphError(
                f"max_skill_contexts must be >= 0, got {self.max_skill_contexts!r}"
            )
        if isinstance(self.skills, str) or not isinstance(self.skills, (tuple, list)):
            raise SceneGraphError(f"skills must be a sequence of skill names, got "
                                  f"{self.skills!r}")
        skills = tuple(self.skills)
        if len(set(skills)) != len(skills) or not all(isinstance(s, str) and s for s in skills):
            raise SceneGraphError(f"skills must be distinct non-empty names, got {skills!r}")
        object.__setattr__(self, "skills", skills)

    def to_dict(self) -> dict[str, Any]:
        """Return the layout as plain data (for checkpoints)."""
        return {"max_objects": self.max_objects,
                "max_skill_contexts": self.max_skill_contexts, "skills": list(self.skills)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TaskVectorLayout:
        """Return the layout of :meth:`to_dict`'s plain data.

        Raises:
            SceneGraphError: If a field is missing, unknown or out of range.
        """
        if not isinstance(data, dict) or set(data) != {"max_objects", "max_skill_contexts",
                                                        "skills"}:
            raise SceneGraphError(f"not a task-vector layout: {data!r}")
        return cls(data["max_objects"], data["max_skill_contexts"], tuple(data["skills"]))

    # -- sizes and index ranges ------------------------------------------------------

    @property
    def scene_length(self) -> int:
        """Number of scene entries: ``9 * max_objects``."""
        return 9 * self.max_objects

    @property
    def skill_contexts_length(self) -> int:
        """Number of skill-context entries: ``3 * max_skill_contexts``."""
        return 3 * self.max_skill_contexts

    @property
    def length(self) -> int:
        """Total vector length: scene, skill contexts, then environment."""
        return self.scene_length + self.skill_contexts_length + EnvironmentContext.LENGTH

    def ranges(self) -> dict[str, slice]:
        """Return the index range of each block, in vector order."""
        n = self.max_objects
        skills_end = self.scene_length + self.skill_contexts_length
        return {
            "presence": slice(0, n),
            "type": slice(n, 2 * n),
            "size": slice(2 * n, 5 * n),
            "workspace": slice(5 * n, 6 * n),
            "on": slice(6 * n, 7 * n),
            "under": slice(7 * n, 8 * n),
            "nextto": slice(8 * n, 9 * n),
            "skill_contexts": slice(self.scene_length, skills_end),
            "environment": slice(skills_end, self.length),
        }

    # -- encoding ----------------------------------------------------------------------

    def slot_order(self, graph: SceneGraph) -> list[str]:
        """Return the object names in slot order: by type code, then by name.

        The table (type code 0) comes first, so it takes slot 0.
        """
        objects = graph.objects()
        return sorted(objects, key=lambda name: (OBJECT_TYPES.index(objects[name]), name))

    def encode(
        self,
        graph: SceneGraph,
        skill_contexts: Sequence[Sequence[str]] = (),
        env_context: EnvironmentContext | None = None,
    ) -> np.ndarray:
        """Return the task vector of a scene, its skill contexts and its environment.

        Args:
            graph: The scene; it needs a table and at most ``max_objects`` objects,
                each ``on`` at most one object and ``under`` at most one object.
            skill_contexts: At most ``max_skill_contexts`` triples
                ``(skill, i, j)`` naming objects of the scene.
            env_context: The environment; ``None`` means ``EnvironmentContext()``.

        Returns:
            A ``float64`` array of :attr:`length` entries.

        Raises:
            SceneGraphError: If the scene or a skill context does not fit the layout.
        """
        n = self.max_objects
        objects = graph.objects()
        if len(objects) > n:
            raise SceneGraphError(
                f"the scene has {len(objects)} objects but the task vector holds at most {n} "
                "(the table included); remove objects or use a larger max_objects"
            )
        order = self.slot_order(graph)
        if not order or objects[order[0]] != "table":
            raise SceneGraphError(
                "the scene has no table; add an object of type 'table' (it takes slot 0)"
            )
        slot = {name: index for index, name in enumerate(order)}
        ranges = self.ranges()
        vector = np.zeros(self.length, dtype=np.float64)
        for name, index in slot.items():
            vector[index] = 1.0
            vector[n + index] = OBJECT_TYPES.index(objects[name])
            size = graph.size(name) or (0.0, 0.0, 0.0)
            vector[2 * n + 3 * index : 2 * n + 3 * index + 3] = size
            workspace = graph.workspace(name)
            vector[5 * n + index] = 0 if workspace is None else WORKSPACE_FACTS.index(workspace) + 1
            for relation in ("on", "under"):
                targets = graph.targets(relation, name)
                if len(targets) > 1:
                    raise SceneGraphError(
                        f"object {name!r} is {relation} {len(targets)} objects "
                        f"({', '.join(targets)}); the task vector holds one {relation!r} "
                        "target per object"
                    )
                if targets:
                    vector[ranges[relation].start + index] = slot[targets[0]] + 1
            vector[8 * n + index] = sum(1 << slot[t] for t in graph.targets("nextto", name))

        contexts = list(skill_contexts)
        if len(contexts) > self.max_skill_contexts:
            raise SceneGraphError(
                f"{len(contexts)} skill contexts given but the task vector holds at most "
                f"{self.max_skill_contexts}"
            )
        start = ranges["skill_contexts"].start
        for number, context in enumerate(contexts):
            if len(context) != 3:
                raise SceneGraphError(f"skill context {context!r} must be a triple (skill, i, j)")
            skill, i, j = context
            if skill not in self.skills:
                raise SceneGraphError(
                    f"unknown skill {skill!r} in skill context {tuple(context)!r}; known "
                    f"skills: {', '.join(self.skills)}"
                )
            for obj in (i, j):
                if obj not in slot:
                    raise SceneGraphError(
                        f"skill context {tuple(context)!r} names {obj!r}, which is not in the scene"
                    )
            offset = start + 3 * number
            vector[offset : offset + 3] = (self.skills.index(skill) + 1, slot[i], slot[j])

        if env_context is None:
            env_context = EnvironmentContext()
        vector[ranges["environment"]] = env_context.to_vector()
        return vector

    # -- decoding ------------------------------------------------------------------------

    def canonical_names(self, types: Sequence[str]) -> list[str]:
        """Return the names :meth:`decode` gives to objects of ``types`` in slot order.

        Slot 0 is ``"table"``; slot ``s > 0`` of type ``t`` is ``f"{t}_{s}"``. These
        names sort in slot order, so decoding and encoding again gives the same vector.
        """
        width = len(str(self.max_objects - 1))
        return [
            "table" if index == 0 and type_ == "table" else f"{type_}_{index:0{width}d}"
            for index, type_ in enumerate(types)
        ]

    def decode(
        self,
        vector: Sequence[float] | np.ndarray,
        names: Sequence[str] | None = None,
    ) -> tuple[SceneGraph, tuple[SkillContext, ...], EnvironmentContext]:
        """Rebuild the scene, skill contexts and environment from a task vector.

        Args:
            vector: A vector of :attr:`length` entries, as written by :meth:`encode`.
            names: One name per occupied slot, in slot order; ``None`` means
                :meth:`canonical_names`. Pass ``slot_order(graph)`` to get ``graph``
                back exactly.

        Returns:
            The scene, the skill contexts (padding dropped) and the environment.

        Raises:
            SceneGraphError: If the vector is not one that :meth:`encode` could write.
        """
        values = np.asarray(vector, dtype=np.float64)
        if values.shape != (self.length,):
            raise SceneGraphError(
                f"task vector has shape {values.shape}; this layout needs ({self.length},)"
            )
        count = self._occupied_slots(values)
        types = self._slot_types(values, count)
        if names is None:
            names = self.canonical_names(types)
        names = list(names)
        if len(names) != count:
            raise SceneGraphError(f"{len(names)} names given for {count} occupied slots")

        graph = self._decoded_scene(values, names, types)
        contexts = self._decoded_contexts(values, names)
        env_context = EnvironmentContext.from_vector(values[self.ranges()["environment"]])
        return graph, tuple(contexts), env_context

    def _occupied_slots(self, values: np.ndarray) -> int:
        """Return how many slots a vector occupies, checking its presence bits and padding."""
        n = self.max_objects
        presence = [_as_int(v, f"presence bit {s}") for s, v in enumerate(values[:n])]
        if any(bit not in (0, 1) for bit in presence):
            raise SceneGraphError(f"presence bits must be 0 or 1, got {presence}")
        count = sum(presence)
        if presence != [1] * count + [0] * (n - count):
            raise SceneGraphError(f"occupied slots must come first, got presence {presence}")
        for s in range(count, n):
            columns = [s, n + s, *range(2 * n + 3 * s, 2 * n + 3 * s + 3)]
            columns += [k * n + s for k in range(5, 9)]
            if np.any(values[columns] != 0.0):
                raise SceneGraphError(f"slot {s} is empty but has non-zero entries")
        return count

    def _slot_types(self, values: np.ndarray, count: int) -> list[str]:
        """Return the types of the occupied slots; slot 0 must hold the table."""
        n = self.max_objects
        types = []
        for s in range(count):
            code = _as_int(values[n + s], f"type code of slot {s}")
            if not 0 <= code < len(OBJECT_TYPES):
                raise SceneGraphError(
                    f"slot {s} has type code {code}; known codes are 0..{len(OBJECT_TYPES) - 1} "
                    f"({', '.join(OBJECT_TYPES)})"
                )
            types.append(OBJECT_TYPES[code])
        if not types or types[0] != "table":
            raise SceneGraphError("slot 0 must hold the table")
        return types

    def _decoded_scene(self, values: np.ndarray, names: list[str],
                       types: list[str]) -> SceneGraph:
        """Return the scene a vector's slots describe, its objects called ``names``."""
        n, count = self.max_objects, len(names)
        ranges = self.ranges()
        graph = SceneGraph()
        for s, (name, type_) in enumerate(zip(names, types, strict=True)):
            workspace_code = _as_int(values[5 * n + s], f"workspace code of slot {s}")
            if workspace_code not in (0, 1, 2):
                raise SceneGraphError(
                    f"slot {s} has workspace code {workspace_code}; use 0, 1 or 2"
                )
            workspace = None if workspace_code == 0 else WORKSPACE_FACTS[workspace_code - 1]
            size = values[2 * n + 3 * s : 2 * n + 3 * s + 3].tolist()
            graph.add_object(name, type_, size, workspace)
        for s, name in enumerate(names):
            for relation in ("on", "under"):
                target = _as_int(values[ranges[relation].start + s], f"{relation} of slot {s}")
                if not 0 <= target <= count:
                    raise SceneGraphError(
                        f"slot {s} is {relation} slot {target - 1}, which is not occupied"
                    )
                if target:
                    graph.add_relation(relation, name, names[target - 1])
            mask = _as_int(values[8 * n + s], f"nextto mask of slot {s}")
            if not 0 <= mask < 1 << count:
                raise SceneGraphError(f"slot {s} has nextto mask {mask} beyond the {count} slots")
            for t in range(count):
                if mask >> t & 1:
                    graph.add_relation("nextto", name, names[t])
        return graph

    def _decoded_contexts(self, values: np.ndarray, names: list[str]
                          ) -> list[SkillContext]:
        """Return a vector's skill contexts, padding dropped."""
        count = len(names)
        ranges = self.ranges()
        contexts: list[SkillContext] = []
        start = ranges["skill_contexts"].start
        padding = False
        for number in range(self.max_skill_contexts):
            offset = start + 3 * number
            code, i, j = (
                _as_int(v, f"skill context {number}") for v in values[offset : offset + 3]
            )
            if code == 0:
                if i or j:
                    raise SceneGraphError(f"padding skill context {number} must be all zeros")
                padding = True
                continue
            if padding:
                raise SceneGraphError(f"skill context {number} follows padding")
            if not 1 <= code <= len(self.skills):
                raise SceneGraphError(
                    f"skill context {number} has skill code {code}; known codes are "
                    f"1..{len(self.skills)} ({', '.join(self.skills)})"
                )
            if not (0 <= i < count and 0 <= j < count):
                raise SceneGraphError(
                    f"skill context {number} names slots {i} and {j}; occupied are 0..{count - 1}"
                )
            contexts.append((self.skills[code - 1], names[i], names[j]))
        return contexts
