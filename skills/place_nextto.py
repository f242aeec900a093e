"""The built-in ``place-nextto`` skill: pick object i and put it on the table next to object j.

Its PDDL action is ``place-nextto`` of the tabletop domain, whose effect is
``(nextto i j)`` and ``(on i table)``. The primitive is the shared pick-carry-release
(:func:`atr_tamp.plugin.place`), with the release point ``ref_j + p_j`` beside j.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from atr_tamp.plugin import (
    WORKSPACE,
    ActionBounds,
    Skill,
    SkillWorld,
    clearance,
    footprint_room,
    grasp_yaw,
    hand_room,
    object_reach,
    pick_offset,
    place,
    reference_point,
    release_height,
    workspace_depth,
)

#: Bounds of the action (p_i xyz, p_j xyz), m.
BOUNDS = ActionBounds((-0.10, -0.10, -0.06, -0.35, -0.35, 0.0),
                      (0.10, 0.10, 0.12, 0.35, 0.35, 0.25))
#: Gap left between objects placed next to each other, m.
NEXTTO_GAP = 0.015
#: Room around a spot beside an object beyond which more room does not matter, m.
NEXTTO_ROOM = 0.06
#: Depth of a spot beside an object in the workspace beyond which more does not matter, m.
NEXTTO_DEPTH = 0.05


def scripted_action(world: SkillWorld, i: str, j: str) -> np.ndarray:
    """Grip i and release it on the table beside j, where the hand is lowered clear of the rest.

    The spots are at the ends of j's sides, i's footprint ending where j's does, and
    beside a rack i's centre in front of a leg: clear of the opening that a push under the
    rack goes through (beside the middle of a side, the learned place-nextto blocked the
    push of unstack_and_store; with i flush with the rack's end instead of on its leg, the
    scripted closed loop reached that goal on 81 of 100 seeds, on the leg 91). Of them,
    the one where the lowered hand touches nothing, then one where i's footprint lands
    clear of every other object (only a large i, a container, misses that where its
    centre has room), then the one with the most room (up to ``NEXTTO_ROOM``), then the
    one deepest in the workspace (up to ``NEXTTO_DEPTH``), then the one on the side of
    j that faces i, at its end nearer i: near where a learned
    policy's ``"corner"`` frame puts i, so that the successes it learns from are mostly
    one constant there.

    The sides are j's own (a turned object's world bounding box overstates its reach),
    and i keeps its heading while carried, so its reach toward j is that of its box.
    """
    p_i = pick_offset(world, i, BOUNDS)
    grasp = reference_point(world, i) + p_i
    release_z = release_height(world, i)
    reference = reference_point(world, j)
    _, rotation_j = world.frame(j)
    half_j = np.asarray(world.objects[j].size) / 2
    leg = world.objects[j].properties["leg_width"] if world.objects[j].type == "rack" else None
    toward = reference_point(world, i)[:2] - reference[:2]
    toward = toward / max(float(np.linalg.norm(toward)), 1e-9)
    best, best_room = None, (False, False, -math.inf, -math.inf, -math.inf, -math.inf)
    for (axis, sign), along in itertools.product(
            ((1, 1.0), (1, -1.0), (0, -1.0), (0, 1.0)), (-1.0, 1.0)):
        direction = sign * rotation_j[:, axis]
        offset = direction * (half_j[axis] + object_reach(world, i, direction) + NEXTTO_GAP)
        side = rotation_j[:, 1 - axis]
        # At the end of the side (a rack's: on its leg); i longer than it is centred on it.
        inset = leg / 2 if leg is not None else object_reach(world, i, side)
        offset = offset + along * side * max(half_j[1 - axis] - inset, 0.0)
        spot = reference + offset
        if not WORKSPACE.contains(spot[0], spot[1]):
            continue
        # First a spot where the hand, long along its closing axis, is not lowered onto j
        # or another object (beside a rack's leg it came down on the plate); room beyond
        # ``NEXTTO_ROOM`` does not matter; then the spot deepest in the workspace: at its
        # edge the arm reaches worst, and an object released a little off the spot lands
        # outside, where no skill picks it up again. Deeper than ``NEXTTO_DEPTH`` that
        # does not matter either (it made the pick of a side arbitrary), and the side
        # facing i wins: measured on 100 generated tasks (the spots then by the middle of
        # a side, by the leg nearer i beside a rack), that side took 0.71 of the
        # successes, at the same success rate.
        release = np.array([spot[0] + p_i[0], spot[1] + p_i[1], release_z])
        yaw = grasp_yaw(world, i, grasp, release)
        room = (hand_room(world, i, release, yaw) > 0.0, _landing_room(world, i, j, spot) > 0.0,
                min(clearance(world, spot, ignore={i, j}), NEXTTO_ROOM),
                min(workspace_depth(spot), NEXTTO_DEPTH), float(direction[:2] @ toward),
                along * float(side[:2] @ toward))
        if room > best_room:
            best, best_room = offset, room
    if best is None:
        side = rotation_j[:, 1]
        best = side * (half_j[1] + object_reach(world, i, side) + NEXTTO_GAP)
    best[:2] += p_i[:2]  # i's centre lands at the spot: the grasp point is off it by p_i
    best[2] = release_height(world, i) - reference[2]
    return np.concatenate([p_i, best])


def _landing_room(world: SkillWorld, i: str, j: str, spot: np.ndarray) -> float:
    """Return the room between i's footprint, moved to ``spot`` with its heading, and the rest.

    The footprint is sampled on a 7 x 7 grid; every object but i and j counts.
    """
    _, rotation = world.frame(i)
    half = np.asarray(world.objects[i].size[:2]) / 2
    grid = np.array([(a, b) for a in np.linspace(-1, 1, 7) for b in np.linspace(-1, 1, 7)])
    points = np.asarray(spot)[:2] + (grid * half) @ rotation[:2, :2].T
    return footprint_room(world, points, {i, j})


_CHECKPOINT = Path(__file__).with_name("place_nextto.pt")

#: The skill this plugin registers.
skill = Skill(
    name="place-nextto",
    primitive=place,
    bounds=BOUNDS,
    scripted_policy=scripted_action,
    checkpoint=_CHECKPOINT if _CHECKPOINT.is_file() else None,
    description="Pick object i and put it on the table next to object j.",
)
