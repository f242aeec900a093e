"""The tabletop vocabulary shared by the PDDL domain, scene graphs and the simulator.

Object types form a two-level hierarchy: ``table`` and ``rack`` are fixed
furniture, every other type is ``movable``. Relations are the binary predicates
(``(on a b)``: a rests on or in b; ``(under a b)``: a is below rack b;
``(nextto a b)``: a stands beside b); workspace facts are the unary predicates.
"""

from __future__ import annotations

from pathlib import Path

from atr_tamp import resources

#: Object types in the fixed order used by task vectors (index = type code).
OBJECT_TYPES: tuple[str, ...] = ("table", "rack", "container", "hook", "box", "can")
#: Types that never move: the robot does not pick or push them.
FIXED_TYPES: frozenset[str] = frozenset({"table", "rack"})
#: Types the robot may pick, push or pull.
MOVABLE_TYPES: frozenset[str] = frozenset(OBJECT_TYPES) - FIXED_TYPES

#: Binary scene-graph relations, in the order used by task vectors.
RELATIONS: tuple[str, ...] = ("on", "under", "nextto")
#: Relations that perception reads both ways: ``(nextto a b)`` holds iff ``(nextto b a)``.
SYMMETRIC_RELATIONS: frozenset[str] = frozenset({"nextto"})
#: Unary facts; every movable object has exactly one of them.
WORKSPACE_FACTS: tuple[str, ...] = ("inworkspace", "beyondworkspace")
#: All predicates of the tabletop domain with their arity.
PREDICATE_ARITY: dict[str, int] = {
    **{relation: 2 for relation in RELATIONS},
    **{fact: 1 for fact in WORKSPACE_FACTS},
}

#: Maximum number of objects in one scene, the table included (the paper's limit).
MAX_OBJECTS = 6


def default_domain_path() -> Path:
    """Return the path of the tabletop domain.

    ``domains/tabletop.pddl`` in the working directory wins; otherwise the domain installed
    with the package (:func:`atr_tamp.resources.domain_path`).
    """
    local = Path("domains/tabletop.pddl")
    if local.is_file():
        return local
    return resources.domain_path()
