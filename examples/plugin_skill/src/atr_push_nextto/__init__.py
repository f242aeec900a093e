"""atr-push-nextto: a third-party skill plugin for atr-tamp.

It registers the skill ``push-nextto(i, j)`` through the ``atr_tamp.skills`` entry-point
group (see this package's ``pyproject.toml``): its PDDL action (``push_nextto.pddl``, a
fragment that extends the tabletop domain), its primitive, its action bounds and a
scripted policy. Its success is the action's effect, ``(nextto i j)``, which atr-tamp
checks in the perceived scene (with the checks every skill shares), so it needs no
success predicate of its own. It imports nothing from atr-tamp but ``atr_tamp.plugin``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from atr_tamp.plugin import (
    FINGER_REACH,
    ActionBounds,
    Arm,
    Outcome,
    PrimitiveRun,
    Skill,
    SkillWorld,
    object_reach,
    push_line,
    reference_point,
    require_api,
)

require_api("1.0")

#: Height of the fingertips above the table while pushing, m.
PUSH_HEIGHT = 0.03
#: How far behind the object the push starts, beyond its half extent, m.
BEHIND = 0.03
#: The gap left between the pushed object and its neighbour, m.
GAP = -0.01

BOUNDS = ActionBounds((-0.25, -0.25, -0.10, -0.40, -0.40, -0.15),
                      (0.25, 0.25, 0.10, 0.40, 0.40, 0.10))


def push_nextto(world: SkillWorld, arm: Arm, i: str, j: str, action: np.ndarray) -> Outcome:
    """Push i in a straight line from ``ref_i + p_i`` to ``ref_j + p_j``, fingers closed."""
    run = PrimitiveRun(world, arm, action)
    start = reference_point(world, i) + action[:3]
    end = reference_point(world, j) + action[3:]
    direction = end[:2] - start[:2]
    if np.linalg.norm(direction) < 1e-3:
        return run.outcome(False, "the push has no length")
    arm.close_gripper(wait=False)
    error = push_line(run, i, j, start, end, math.atan2(direction[1], direction[0]))
    return run.outcome(not error, error)


def scripted_policy(world: SkillWorld, i: str, j: str) -> np.ndarray:
    """Start ``BEHIND`` i on the line to j; end where i's side stops ``GAP`` from j's.

    The fingertips, ``FINGER_REACH`` ahead of the grasp point, stay on i's back while
    it is pushed, so the grasp point ends that far and i's reach behind i's final place.
    """
    ref_i, ref_j = reference_point(world, i), reference_point(world, j)
    direction = np.array([*(ref_j[:2] - ref_i[:2]), 0.0])
    direction /= max(float(np.linalg.norm(direction)), 1e-6)
    reach_i = object_reach(world, i, direction)
    reach_j = object_reach(world, j, -direction) if j != "table" else 0.0
    start = ref_i - direction * (reach_i + BEHIND)
    final = ref_j - direction * (reach_i + reach_j + GAP)  # i's centre at the end
    end = final - direction * (reach_i + FINGER_REACH)
    start[2] = end[2] = PUSH_HEIGHT
    return np.concatenate([start - ref_i, end - ref_j])


_CHECKPOINT = Path(__file__).with_name("push_nextto.pt")

#: The skill this plugin registers.
skill = Skill(
    name="push-nextto",
    primitive=push_nextto,
    bounds=BOUNDS,
    scripted_policy=scripted_policy,
    domain=Path(__file__).with_name("push_nextto.pddl"),
    problems=Path(__file__).with_name("problems"),
    checkpoint=_CHECKPOINT if _CHECKPOINT.is_file() else None,
    description="Push object i along the table until it stands next to object j.",
)
