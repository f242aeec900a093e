"""Independent plan validators for tests: unified-planning's, else pyperplan's grounder.

Neither shares code with atr_tamp's planner, so a plan they accept is a real plan.
unified-planning's ``SequentialPlanValidator`` also applies conditional effects and sums
action costs, so :func:`validated_cost` checks a plan's cost as well.
"""

from __future__ import annotations

import re
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path

import pytest


def _up_readable(domain: Path) -> Path:
    """Return ``domain``, or a copy written as unified-planning reads it.

    unified-planning reads neither ``(either ...)`` types, nor a type declared under two
    parents, nor a name written directly before a variable (``(at?t ?p)``). In a copy, a
    space goes before each such variable (Fast Downward's reading), each ``either`` type
    becomes ``object`` (it only widens what a predicate's argument may be: no plan that was
    valid becomes invalid, and actions keep their types) and a type's second declaration is
    dropped, which changes nothing where no action parameter has the second parent's type
    (true of the courier domain in ``ipc-features/syntax``, the one domain here that
    declares a type twice).
    """
    text = domain.read_text()
    if "either" not in text.lower():
        return domain
    text = re.sub(r"(?<=[\w-])\?", " ?", text)
    text = re.sub(r"\(either[^)]*\)", "object", text, flags=re.IGNORECASE)
    head, types, tail = re.split(r"\(:types(.*?)\)", text, maxsplit=1, flags=re.S)
    words, groups, declared = types.split(), [], set()
    while words:
        at = words.index("-") if "-" in words else len(words)
        names = [name for name in words[:at] if name.lower() not in declared]
        declared.update(name.lower() for name in words[:at])
        parent = words[at + 1:at + 2]
        if names:
            groups.append(" ".join([*names, *(["-", *parent] if parent else [])]))
        words = words[at + 2:]
    text = head + "(:types " + "\n  ".join(groups) + ")" + tail
    folder = Path(tempfile.mkdtemp(prefix="up-domain-"))
    copy = folder / domain.name
    copy.write_text(text)
    return copy


class _Unreadable(Exception):
    """unified-planning cannot read the files."""


def _unified_planning_cost(domain: Path, problem: Path, plan):
    """Return the plan's cost as unified-planning validates it, or None if it is invalid."""
    from unified_planning.engines import SequentialPlanValidator
    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import get_environment

    environment = get_environment()
    environment.error_used_name = False  # the tabletop domain names objects after types
    environment.credits_stream = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            task = PDDLReader(environment).parse_problem(str(_up_readable(domain)),
                                                         str(problem))
    except Exception as error:  # noqa: BLE001 - its reader refuses logistics' (in ?obj ?obj)
        raise _Unreadable(str(error)) from error
    steps = [
        ActionInstance(task.action(name), tuple(task.object(arg) for arg in args))
        for name, *args in plan
    ]
    validator = SequentialPlanValidator(environment=environment)
    # Some IPC problems leave function values that no plan uses undefined (data-network's
    # costs of impossible transfers); the validator reads the ones a plan uses.
    missing = task.kind.features - validator.supported_kind().features
    assert missing <= {"UNDEFINED_INITIAL_NUMERIC"}, missing
    validator.skip_checks = True
    result = validator.validate(task, SequentialPlan(steps))
    if result.status.name != "VALID":
        return None
    if result.metric_evaluations:
        [cost] = result.metric_evaluations.values()
        return cost
    return len(steps)


def validated_cost(domain: Path, problem: Path, plan: Sequence[Sequence[str]]):
    """Return the cost of ``plan`` (its length without a cost metric) if unified-planning
    validates it, else None; skip the test if unified-planning is not installed."""
    try:
        import unified_planning  # noqa: F401
    except ImportError:
        pytest.skip("unified-planning is not installed")
    return _unified_planning_cost(domain, problem, plan)


def _validate_with_pyperplan(domain: Path, problem: Path, plan) -> bool:
    from pyperplan import grounding
    from pyperplan.pddl.parser import Parser

    parser = Parser(str(domain), str(problem))
    task = grounding.ground(parser.parse_problem(parser.parse_domain()))
    operators = {op.name: op for op in task.operators}
    state = task.initial_state
    for step in plan:
        op = operators.get("(" + " ".join(step) + ")")
        if op is None or not op.applicable(state):
            return False
        state = op.apply(state)
    return task.goal_reached(state)


def validate(domain: Path, problem: Path, plan: Sequence[Sequence[str]]) -> bool:
    """Return whether ``plan`` reaches the goal of ``problem``; skip if no validator.

    pyperplan validates what unified-planning cannot read (STRIPS files only).
    """
    try:
        return _unified_planning_cost(domain, problem, plan) is not None
    except (ImportError, _Unreadable):
        pass
    try:
        return _validate_with_pyperplan(domain, problem, plan)
    except ImportError:
        pytest.skip("no plan validator installed (unified-planning or pyperplan)")
