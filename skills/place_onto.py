"""The built-in ``place-onto`` skill: pick object i and put it on, or into, object j.

Its PDDL action is ``place-onto`` of the tabletop domain. The primitive is the shared
pick-carry-release (:func:`atr_tamp.plugin.place`): grasp i at ``ref_i + p_i``, carry it
clear of the rest and release it with the grasp point at ``ref_j + p_j``. On top of the
action's effect ``(on i j)``, success asks that every object has come to rest: a stack
still swaying is not yet a stack.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from atr_tamp.plugin import (
    ActionBounds,
    Skill,
    SkillWorld,
    Verdict,
    free_table_spot,
    pick_offset,
    place,
    reference_point,
    release_height,
    still_moving,
    support_top,
)

#: Bounds of the action (p_i xyz, p_j xyz), m.
BOUNDS = ActionBounds((-0.10, -0.10, -0.06, -0.30, -0.40, 0.0),
                      (0.10, 0.10, 0.12, 0.30, 0.40, 0.30))


def at_rest(before, world: SkillWorld, i: str, j: str) -> Verdict:
    """Succeed only when no object is still moving (``REST_SPEED``)."""
    moving = still_moving(world)
    return Verdict(not moving, [f"still moving: {', '.join(moving)}"] if moving else [])


def scripted_action(world: SkillWorld, i: str, j: str) -> np.ndarray:
    """Grip i at the top of its centre (a container by a wall) and release it centred on j.

    i is carried without turning, so the grasp point lets go where i's centre lands plus
    the grasp's offset from that centre.
    """
    p_i = pick_offset(world, i, BOUNDS)
    reference = reference_point(world, j)
    if j == "table":
        spot = free_table_spot(world, i)
        p_j = np.array([spot[0] - reference[0], spot[1] - reference[1], 0.0])
    else:
        p_j = np.zeros(3)
    p_j[:2] += p_i[:2]
    p_j[2] = support_top(world, j) + release_height(world, i) - reference[2]
    return np.concatenate([p_i, p_j])


_CHECKPOINT = Path(__file__).with_name("place_onto.pt")

#: The skill this plugin registers.
skill = Skill(
    name="place-onto",
    primitive=place,
    bounds=BOUNDS,
    succeeded=at_rest,
    scripted_policy=scripted_action,
    checkpoint=_CHECKPOINT if _CHECKPOINT.is_file() else None,
    description="Pick object i and put it on, or into, object j.",
)
