"""What a skill's PDDL action says about the skill, for training, evaluation and execution.

A skill is its PDDL action (see ``atr_tamp.skill``): the built-in skills' actions are in
the tabletop domain, a plugin's in the fragment it ships. Read off the action schema:

* **target types**: the scene's object types that fit each parameter (``?j - rack``:
  only racks; ``?j - object``: any object, the table included);
* **goal**: the effect on the targets themselves, the unconditional, unquantified
  literals over the parameters: ``(on ?i ?j)`` gives ``("on", i, j)``, a deleted
  ``(nextto ?i ?j)`` gives ``("not", ("nextto", i, j))``;
* **expected effect** in a scene: every atom the grounded action adds (universal
  effects expanded over the scene's objects, conditional ones where their condition
  holds), and the goal's negated atoms; the success check asks perception for these;
* **applicability** in a scene: the groundings whose precondition holds, cached per
  scene structure;
* what a random scene must hold for the action to apply at all: objects of the
  parameters' concrete types, and the unary facts its precondition asks of target i.

A skill's action is read from the tabletop domain extended with the skill's own
fragment (:func:`skill_action`); :func:`skills_domain` extends it with every registered
skill's.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from atr_tamp.grounding import (
    applicable_groundings,
    effect_leaves,
    ground_effect,
    precondition_formula,
)
from atr_tamp.pddl import Domain, extend_domain, make_problem
from atr_tamp.scene_graph import SceneGraph
from atr_tamp.vocabulary import OBJECT_TYPES, SYMMETRIC_RELATIONS, default_domain_path

if TYPE_CHECKING:
    from atr_tamp.skill import Skill

Atom = tuple[str, ...]
#: A goal literal: an atom, or ``("not", atom)``.
Literal = tuple
#: Scene structures (typed objects and facts, canonically renamed) whose applicable
#: actions ``applicable_actions`` remembers, per skill.
APPLICABLE_CACHE_SIZE = 1 << 15


@dataclass(frozen=True, eq=False)
class SkillAction:
    """A skill's action schema and what follows from it (see the module docstring)."""

    name: str
    """The action's (and the skill's) name."""
    domain: Domain
    """The domain the action was read from."""
    target_types: tuple[frozenset[str] | None, frozenset[str] | None]
    """The object types that fit i and j; None where every type fits."""
    goal_template: tuple[tuple[bool, str, tuple[int | str, ...]], ...]
    """The goal literals as (positive, predicate, arguments), each argument a parameter
    index or a constant."""
    required_types: frozenset[str]
    """Object types a scene must hold for the action to apply (concrete parameter types)."""
    target_facts: frozenset[str]
    """Unary predicates the precondition asks to hold of target i (``beyondworkspace``)."""

    def goal(self, i: str, j: str) -> tuple[Literal, ...]:
        """Return the goal literals of the skill acting on ``(i, j)``."""
        targets = (i, j)
        literals = []
        for positive, predicate, args in self.goal_template:
            atom = (predicate, *(targets[a] if isinstance(a, int) else a for a in args))
            literals.append(atom if positive else ("not", atom))
        return tuple(literals)

    def target_problem(self, types: Mapping[str, str], i: str, j: str) -> str:
        """Return why the skill cannot act on ``(i, j)`` at all, or ''.

        Args:
            types: Each object's type (the table's is ``"table"``).
            i: The first target.
            j: The second target.
        """
        if i == j:
            return f"{self.name} needs two different targets, got {i!r} twice"
        for role, name, allowed in (("i", i, self.target_types[0]),
                                    ("j", j, self.target_types[1])):
            kind = types.get(name)
            if kind is None:
                return f"{self.name}: target {role}={name!r} is not in the world"
            if allowed is not None and kind not in allowed:
                return f"{self.name} cannot use the {kind} {name!r} as target {role}"
        return ""

    def expected(self, scene: SceneGraph, i: str, j: str) -> tuple[frozenset[Atom],
                                                                    frozenset[Atom]]:
        """Return the atoms that must hold and must not hold once the skill succeeded.

        Those that must hold are every atom the action grounded in ``scene`` adds; those
        that must not, the goal's negated atoms.
        """
        objects = tuple(sorted(scene.objects().items()))
        facts = scene.to_propositions() if self._conditional else frozenset()
        return _expected(self, objects, facts, i, j)

    @functools.cached_property
    def _conditional(self) -> bool:
        return any(leaf[1] is not None
                   for leaf in effect_leaves(self.domain.actions[self.name]))

    def applicable_actions(self, graph: SceneGraph) -> list[tuple[str, str]]:
        """Return, sorted, every ``(i, j)`` for which the action applies in ``graph``.

        Applicability depends on the objects' types and the facts alone, not on names or
        sizes, so answers are cached per scene structure: the scene is renamed canonically
        (:func:`canonical_renaming`) before the cache is asked, and the answer renamed
        back. Random scenes repeat their structure far more often than their names (of
        4000 place-onto scenes, 276 structures against 2644 named scenes), and a
        place-onto draw took 0.10 ms against 0.45 when the cache was keyed by names.
        """
        return self.applicable_pairs(graph.objects(), graph.to_propositions())

    def applicable_pairs(self, objects: Mapping[str, str],
                         facts: frozenset[tuple[str, ...]]) -> list[tuple[str, str]]:
        """Return :meth:`applicable_actions` of a scene given as its types and facts.

        Args:
            objects: Each object's type.
            facts: The scene's propositions.
        """
        if not self.may_apply(objects, facts):
            return []
        # A domain constant keeps its name (the shipped domain has none).
        renaming = (canonical_renaming(objects, facts) if not self.domain.constants
                    else {name: name for name in objects})
        key_objects = tuple(sorted((renaming[name], type_) for name, type_ in objects.items()))
        key_facts = frozenset((fact[0], *(renaming[name] for name in fact[1:]))
                              for fact in facts)
        original = {new: old for old, new in renaming.items()}
        return sorted((original[i], original[j])
                      for i, j in _applicable(self, key_objects, key_facts))

    def may_apply(self, objects: Mapping[str, str], facts: frozenset[tuple[str, ...]]) -> bool:
        """Return False when the action cannot apply to any pair of a scene, cheaply.

        That is when the scene lacks an object of a parameter's concrete type
        (``required_types``) or every object that fits target i lacks a fact the
        precondition asks of it (``target_facts``). True says nothing: the precondition
        may still fail. Of 3000 prior scenes, this rules out 73% of pull-with's and 63%
        of push-under's before the action is grounded.

        Args:
            objects: Each object's type.
            facts: The scene's propositions.
        """
        if not self.required_types <= set(objects.values()):
            return False
        if not self.target_facts:
            return True
        fitting = self.target_types[0]
        return any(all((fact, name) in facts for fact in self.target_facts)
                   for name, type_ in objects.items() if fitting is None or type_ in fitting)

    def goal_held(self, scene: SceneGraph, i: str, j: str) -> bool:
        """Return whether every goal literal already holds in ``scene`` as perceived.

        Perception reads the symmetric relations (``nextto``) both ways, so an atom of
        one counts as held when either direction is in the scene.
        """
        return all(_literal_holds(scene, literal) for literal in self.goal(i, j))


def _literal_holds(scene: SceneGraph, literal: Literal) -> bool:
    negated = literal[0] == "not"
    atom = literal[1] if negated else literal
    held = scene.has(*atom) or (atom[0] in SYMMETRIC_RELATIONS and len(atom) == 3
                                and scene.has(atom[0], atom[2], atom[1]))
    return held != negated


@functools.lru_cache(maxsize=4096)
def _expected(action: SkillAction, objects: tuple[tuple[str, str], ...], facts: frozenset,
              i: str, j: str) -> tuple[frozenset[Atom], frozenset[Atom]]:
    init = facts if facts else frozenset()
    problem = make_problem(action.domain, dict(objects), init, [])
    adds, _ = ground_effect(action.domain, problem, action.name, (i, j))
    absent = frozenset(literal[1] for literal in action.goal(i, j) if literal[0] == "not")
    return adds, absent


@functools.lru_cache(maxsize=APPLICABLE_CACHE_SIZE)
def _applicable(action: SkillAction, objects: tuple[tuple[str, str], ...],
                facts: frozenset[tuple[str, ...]]) -> tuple[tuple[str, str], ...]:
    # The goal does not matter for applicability; any atom of the scene will do.
    problem = make_problem(action.domain, dict(objects), facts, sorted(facts)[:1])
    return tuple((args[0], args[1])
                 for args in applicable_groundings(action.domain, problem, action.name))


def canonical_renaming(objects: dict[str, str],
                       facts: frozenset[tuple[str, ...]]) -> dict[str, str]:
    """Return a renaming of the objects to ``o0, o1, ...`` that follows the scene's structure.

    Objects are ordered by their type and, twice refined, by the facts that mention them
    (each fact's predicate, the object's place in it and its objects' labels), ties by
    name. The renaming keeps types, so an action applies in the renamed scene exactly
    where it applies in the scene; two scenes that differ only in which names their
    objects carry are mostly renamed to one and the same scene.
    """
    label: dict[str, tuple] = {name: (type_,) for name, type_ in objects.items()}
    for _ in range(2):
        mentions: dict[str, list[tuple]] = {name: [] for name in objects}
        for fact in facts:
            labels = tuple(label[name] for name in fact[1:])
            for place, name in enumerate(fact[1:]):
                mentions[name].append((fact[0], place, labels))
        label = {name: (label[name], tuple(sorted(mentions[name]))) for name in objects}
    order = sorted(objects, key=lambda name: (label[name], name))
    return {name: f"o{index}" for index, name in enumerate(order)}


def _fitting_types(domain: Domain, parameter_type: str | None) -> frozenset[str] | None:
    fitting = frozenset(t for t in OBJECT_TYPES if domain.is_subtype(t, parameter_type))
    return None if fitting == frozenset(OBJECT_TYPES) else fitting


def read_action(domain: Domain, name: str) -> SkillAction:
    """Return what the action ``name`` of ``domain`` says about its skill.

    Raises:
        KeyError: If the domain has no such action.
        ValueError: If the action does not take two parameters (i, j).
    """
    if name not in domain.actions:
        raise KeyError(f"the domain {domain.path or domain.name} has no action {name!r}")
    action = domain.actions[name]
    if len(action.parameters) != 2:
        raise ValueError(f"action {name!r} takes {len(action.parameters)} parameters; a "
                         f"skill acts on two targets (i, j)")
    variables = [variable.lower() for variable, _ in action.parameters]
    types = [t.lower() if t else None for _, t in action.parameters]
    template = []
    added = set()
    leaves = [leaf for leaf in effect_leaves(action) if not leaf[0] and leaf[1] is None
              and all(a in variables or not a.startswith("?") for a in leaf[4])]
    for _, _, is_add, predicate, args in sorted(leaves, key=lambda leaf: not leaf[2]):
        slots = tuple(variables.index(a) if a in variables else a for a in args)
        if is_add:
            added.add((predicate, slots))
        elif (predicate, slots) in added:
            continue  # added as well: it holds after the action
        template.append((is_add, predicate, slots))
    precondition = precondition_formula(action)
    conjuncts = precondition[1] if precondition[0] == "and" else (precondition,)
    target_facts = frozenset(f[1] for f in conjuncts
                             if f[0] == "atom" and f[2] == (variables[0],))
    return SkillAction(
        name=name,
        domain=domain,
        target_types=(_fitting_types(domain, types[0]), _fitting_types(domain, types[1])),
        goal_template=tuple(template),
        required_types=frozenset(t for t in types if t in OBJECT_TYPES),
        target_facts=target_facts,
    )


@functools.lru_cache(maxsize=16)
def _domain(base: Path, fragments: tuple[Path, ...]) -> Domain:
    if fragments:
        return extend_domain(base, fragments)
    from atr_tamp.pddl import load_domain

    return load_domain(base)


def skills_domain(registry=None) -> Domain:
    """Return the tabletop domain with the actions of every registered skill's fragment.

    Args:
        registry: The skill registry (``atr_tamp.skill.REGISTRY`` when None).

    Raises:
        PDDLError: If the domain or a fragment is invalid.
    """
    from atr_tamp.skill import domain_fragments

    fragments = tuple(Path(f).resolve() for f in domain_fragments(registry))
    return _domain(Path(default_domain_path()).resolve(), fragments)


@functools.lru_cache(maxsize=64)
def _read_cached(domain: Domain, name: str) -> SkillAction:
    return read_action(domain, name)


def skill_action(skill: Skill | str) -> SkillAction:
    """Return what a skill's PDDL action says (see :func:`read_action`).

    The action is read from the tabletop domain, extended with the skill's own fragment
    when it brings one (``Skill.domain``).

    Args:
        skill: The skill, or the name of a registered one.

    Raises:
        SkillError: If no skill of that name is registered.
        KeyError: If the skill's domain has no action of its name.
        PDDLError: If the domain or the skill's fragment is invalid.
    """
    if isinstance(skill, str):
        from atr_tamp.skill import REGISTRY

        skill = REGISTRY.get(skill)
    fragments = (Path(skill.domain).resolve(),) if skill.domain is not None else ()
    return _read_cached(_domain(Path(default_domain_path()).resolve(), fragments), skill.name)


__all__ = ["SkillAction", "canonical_renaming", "read_action", "skill_action",
           "skills_domain"]
