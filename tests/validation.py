"""An independent plan validator for tests: unified-planning, else pyperplan's grounder.

Neither shares code with atr_tamp's planner, so a plan they accept is a real plan.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import pytest


def _validate_with_unified_planning(domain: Path, problem: Path, plan) -> bool:
    from unified_planning.engines import SequentialPlanValidator
    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import get_environment

    environment = get_environment()
    environment.error_used_name = False  # the tabletop domain names objects after types
    environment.credits_stream = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        task = PDDLReader(environment).parse_problem(str(domain), str(problem))
    steps = [
        ActionInstance(task.action(name), tuple(task.object(arg) for arg in args))
        for name, *args in plan
    ]
    result = SequentialPlanValidator(environment=environment).validate(task,
                                                                       SequentialPlan(steps))
    return result.status.name == "VALID"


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
    """Return whether ``plan`` reaches the goal of ``problem``; skip if no validator."""
    try:
        return _validate_with_unified_planning(domain, problem, plan)
    except ImportError:
        pass
    except Exception:  # noqa: BLE001 - unified-planning cannot read some IPC files
        pass
    try:
        return _validate_with_pyperplan(domain, problem, plan)
    except ImportError:
        pytest.skip("no plan validator installed (unified-planning or pyperplan)")
