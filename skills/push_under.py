"""The built-in ``push-under`` skill: push object i from behind until it stands under rack j.

Its PDDL action is ``push-under`` of the tabletop domain (``?j - rack``; effect
``(under i j)``). The primitive closes the gripper, lowers it at ``ref_i + p_i`` (behind
i) and pushes in one straight line to ``ref_j + p_j`` (relative to rack j): where the
push starts and ends is the action's. What the action cannot say follows one rule from
the perceived geometry: the hand leads with its thin side, square to the side of the
rack the push enters when it enters within ``SQUARE_ANGLE`` of square (the hand's front
then gets nearest the plate's edge), else along the push.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from atr_tamp.plugin import (
    FINGER_HOLD,
    FINGER_REACH,
    FINGERTIP_DEPTH,
    HAND_HALF_EXTENTS,
    MIN_PUSH_HEIGHT,
    TIP_RATIO,
    ActionBounds,
    Arm,
    Outcome,
    PrimitiveRun,
    Skill,
    SkillWorld,
    clearance,
    footprint_distance,
    half_extents,
    heading,
    object_reach,
    push_line,
    reference_point,
    within_reach,
)

#: Bounds of the action (p_i xyz, p_j xyz), m.
BOUNDS = ActionBounds((-0.25, -0.25, -0.05, -0.35, -0.35, -0.15),
                      (0.25, 0.25, 0.08, 0.35, 0.35, 0.05))
#: Largest angle from a rack side's normal at which the hand turns square to the side, rad.
SQUARE_ANGLE = math.radians(12.0)


def entry_side(world: SkillWorld, rack: str, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the inward normal and the lateral axis of the rack side ``end`` lies before.

    That is the side whose edge ``end`` (x, y) is farthest out from.
    """
    centre, rotation = world.frame(rack)
    local = rotation[:2, :2].T @ (np.asarray(end[:2]) - centre[:2])
    beyond = np.abs(local) - np.asarray(world.objects[rack].size[:2]) / 2
    axis = int(np.argmax(beyond))
    inward = -math.copysign(1.0, float(local[axis])) * rotation[:2, axis]
    return inward, np.array([-inward[1], inward[0]])


def push_yaw(world: SkillWorld, rack: str, start: np.ndarray, end: np.ndarray) -> float:
    """Return the gripper yaw of a push from ``start`` to ``end`` into ``rack``.

    The hand leads with its thin side: square to the rack side ``end`` lies before when
    the push enters it within ``SQUARE_ANGLE`` of square, else along the push.
    """
    direction = np.asarray(end[:2]) - np.asarray(start[:2])
    inward, lateral = entry_side(world, rack, end)
    if math.atan2(abs(float(direction @ lateral)), float(direction @ inward)) <= SQUARE_ANGLE:
        return heading(inward)
    return heading(direction)


def push_under(world: SkillWorld, arm: Arm, i: str, j: str, action: np.ndarray) -> Outcome:
    """Push object i in one straight line from ``ref_i + p_i`` to ``ref_j + p_j``.

    The grasp point keeps at least ``MIN_PUSH_HEIGHT`` above the table; both ends must
    be within the arm's reach to lower the gripper (``within_reach``).
    """
    run = PrimitiveRun(world, arm, action)
    start = reference_point(world, i) + action[:3]
    end = reference_point(world, j) + action[3:]
    start[2] = max(start[2], MIN_PUSH_HEIGHT)
    end[2] = max(end[2], MIN_PUSH_HEIGHT)
    if np.linalg.norm(end[:2] - start[:2]) < 1e-3:
        return run.outcome(False, "the push has no length")
    if not (within_reach(start) and within_reach(end)):
        return run.outcome(False, f"the push of {i} toward {j} is out of the arm's reach")
    # Close the fingers during the move to the push's start, not before it.
    arm.close_gripper(wait=False)
    error = push_line(run, i, j, start, end, push_yaw(world, j, start, end))
    # The gripper stays closed: the next grasp opens it first.
    return run.outcome(not error, error)


# -- the scripted policy (an oracle: it reads true sizes and poses) ----------------

#: How much higher than the fingertips' rule (``TIP_RATIO``, ``FINGER_HOLD``) a push goes,
#: m. The rule was tuned while the arm ran 1-2 mm above the push line; tracking it exactly
#: (closed-form kinematics), scripted push-under won 330 of 400 episodes (seeds 500-699,
#: 700-899), pushing 8, 10, 12 and 15 mm higher 353, 358, 359 and 355, and 18 mm higher 179:
#: the fingertips then pass over short objects.
PUSH_RAISE = 0.01
#: The Panda hand's profile across its thin side, from the gripper pointing down: how far it
#: reaches ahead of the grasp point (second row) at each height above it (first row), m.
#: The closed fingers reach least; the hand above them widens toward the wrist.
HAND_PROFILE = ((-0.008, 0.035, 0.040, 0.095, 0.105, 0.110, 0.115, 0.300),
                (FINGER_REACH, FINGER_REACH, 0.0184, 0.0326, 0.0326, 0.0385, 0.045, 0.045))
#: How far the plate's band may reach up into the hand: above the fingers, it widens, m.
FINGER_BAND = 0.035
#: Half the width of the Panda hand along the fingers' closing axis, with a margin, m.
HAND_HALF_WIDTH = HAND_HALF_EXTENTS[1] + 0.014
#: Least distance from where the gripper is lowered for a push to any other object, m.
LOWERING_CLEARANCE = 0.04
#: Gap between the fingers and the object where a push starts, m.
PUSH_START_GAP = 0.02
#: Gap between the hand's front and the plate's edge where a push ends, m.
PUSH_END_GAP = 0.002
#: Distance of the grasp point from the plate's edge where a push toward the centre ends, m.
CENTRE_PUSH_END = 0.03
#: Room kept between a pushed object and the rack's legs as it passes between them, m.
LEG_CLEARANCE = 0.01
#: How far inside the room between the legs a box or a can is aimed, m (at most half the
#: room): a slanted push aimed at the room's edge jams i on a leg or the hand's corner on
#: the plate. Measured against aiming at the room's nearest point, on 800 generated tasks
#: (`atr-eval --skill push-under --episodes 400 --seed 3000|5000`): 621 successes against
#: 599; in closed loop (100 seeds) unstack_and_store 90% against 75%, salt_in_container
#: 99% either way. A container, whose room is a few centimetres, is still aimed at the
#: nearest point: aimed inside, salt_in_container fell to 94%.
AIM_MARGIN = 0.05


def scripted_action(world: SkillWorld, i: str, j: str) -> np.ndarray:
    """Push i into the rack in one straight line through the opening of one of its sides.

    The hand is taller than the gap under the plate, so the push ends with the hand's
    front at the plate's edge: i, ahead of the fingers, is then under the plate. The push
    goes as high as keeps i upright: the hand is narrowest just above the fingers, so the
    lower on it the plate meets it, the farther i gets under. Of the pushes aimed at each
    side's opening (:func:`_pushes`' first), the push takes one the arm can reach whose
    path is clear of the other objects, then the squarest (a slanted push slides i along
    the fingers), then the shortest.
    """
    height = _push_height(world, i, j)
    plate_top = world.aabb(j)[1][2]
    plate_bottom = plate_top - world.objects[j].properties["plate_thickness"]
    hand = _hand_reach(plate_bottom - height, plate_top - height)
    pushes = []
    for side in _SIDES:
        push = _aimed_push(world, i, j, side, hand, height)
        if push is None or not _feasible(world, i, j, *push):
            continue
        start, end = push
        inward, _ = entry_side(world, j, end)
        blocked = not _path_clear(world, i, j, [(start, end, _unit(end - start))])
        pushes.append((blocked, _skew(end - start, inward), float(np.linalg.norm(end - start)),
                       start, end))
    if pushes:
        start, end = min(pushes, key=lambda push: push[:3])[3:]
    else:
        start, end = (np.array([*point, height]) for point in _toward_centre(world, i, j))
    return np.concatenate([start - reference_point(world, i), end - reference_point(world, j)])


def _unit(vector: np.ndarray) -> np.ndarray:
    """Return the horizontal unit vector along ``vector``."""
    return vector[:2] / max(float(np.linalg.norm(vector[:2])), 1e-9)


def _skew(direction: np.ndarray, inward: np.ndarray) -> float:
    """Return the angle between a push along ``direction`` and a side's inward normal, rad."""
    return math.atan2(abs(float(direction[0] * inward[1] - direction[1] * inward[0])),
                      float(direction[:2] @ inward))


def _feasible(world: SkillWorld, i: str, rack: str, start: np.ndarray, end: np.ndarray) -> bool:
    """Return whether the arm can make the push of i from ``start`` to ``end``.

    The arm must reach both ends and lower the gripper clear of the other objects, and
    i must be ahead of the push.
    """
    if not (within_reach(start) and within_reach(end)):
        return False
    if clearance(world, start, ignore={i, rack}) < LOWERING_CLEARANCE:
        return False
    ahead = world.frame(i)[0][:2] - start[:2]
    return float(ahead @ (end[:2] - start[:2])) > 0.0


def _path_clear(world: SkillWorld, i: str, rack: str,
                stages: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> bool:
    """Return whether the pushes ``stages`` sweep the hand and i past every other object.

    Each push sweeps a corridor from where the hand is lowered to where i ends ahead of
    the fingers, as wide as the wider of the hand and i. What stands in it is shoved
    along and tipped (measured: 7 of 15 failed episodes tipped an object, most of them
    one that was not i). Objects on the rack's plate are above the sweep.
    """
    top = world.aabb(i)[1][2]
    others = [name for name in world.objects
              if name not in (i, rack) and world.aabb(name)[0][2] < top]
    for first, last, lead in stages:
        lateral = np.array([-lead[1], lead[0]])
        width = max(object_reach(world, i, lateral), HAND_HALF_WIDTH)
        ahead = last[:2] + lead * (FINGER_REACH + 2 * object_reach(world, i, lead))
        if any(footprint_distance(world, name, first, ahead) < width for name in others):
            return False
    return True


def _aimed_push(world: SkillWorld, i: str, rack: str, side: tuple[int, float], hand: float,
                height: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Return (start, end) of the push of i into ``rack`` through ``side`` at ``height``.

    It ends with the hand's front, ``hand`` ahead of the grasp point, at the side's edge,
    and aims i straight at the opening between the legs: on the side's normal through
    i's centre, or through the opening's nearest point ``AIM_MARGIN`` inside the room
    when i stands beside it (straight in when i's front is under the plate already).
    None when i is not in front of the side or does not fit between its legs.
    """
    axis, sign = side
    centre, rotation = world.frame(rack)
    size = world.objects[rack].size
    outward, lateral = sign * rotation[:2, axis], rotation[:2, 1 - axis]
    depth = size[axis] / 2
    position = world.frame(i)[0][:2]
    out, across = (float((position - centre[:2]) @ axis_) for axis_ in (outward, lateral))
    leg = world.objects[rack].properties["leg_width"]
    room = size[1 - axis] / 2 - leg - object_reach(world, i, lateral) - LEG_CLEARANCE
    edge = depth + object_reach(world, i, outward)
    # i's front can reach in under the plate only between the legs.
    reaches_in = out <= edge and abs(across) <= room
    if room < 0 or out <= depth or (out <= edge and not reaches_in):
        return None
    end = centre[:2] + outward * (depth + hand + PUSH_END_GAP)
    # Aimed from beside the opening, a box or a can goes in AIM_MARGIN clear of the legs.
    inside = (0.0 if reaches_in or world.objects[i].type == "container"
              else min(room / 2, AIM_MARGIN))
    end = end + lateral * float(np.clip(across, inside - room, room - inside))
    # From under the plate's edge, i is aimed straight in (its centre may already be
    # beyond where the grasp point ends).
    direction = -outward if reaches_in else end - position
    if np.linalg.norm(direction) < 1e-3:
        return None
    direction = direction / np.linalg.norm(direction)
    # Lowered behind a tall object, the hand above the fingers, which reaches farther
    # ahead, must clear it too.
    hand_ahead = _hand_reach(-FINGERTIP_DEPTH, world.aabb(i)[1][2] - height)
    behind = object_reach(world, i, -direction) + hand_ahead + PUSH_START_GAP
    return (np.array([*(position - direction * behind), height]),
            np.array([*end, height]))


def _push_height(world: SkillWorld, i: str, rack: str) -> float:
    """Return the grasp point's height for pushing i: as high as is of use and keeps i upright.

    Above the fingers the hand widens, so the push gains nothing from going higher than
    where the plate meets only the fingers; and the fingertips stay low enough on i that
    it slides rather than tips, and far enough below its top to hold it, both raised by
    ``PUSH_RAISE``. A container is pushed as low as the fingertips clear the table.
    """
    obj = world.objects[i]
    half_depth = min(obj.size[:2]) / 2
    top = world.aabb(i)[1][2]
    plate_top = world.aabb(rack)[1][2]
    if obj.type == "container":
        # Pushed near its rim, a container turns about the fingers and they ride over
        # the wall into it (measured); pushed low, the hand's whole front meets the wall.
        return MIN_PUSH_HEIGHT
    fingertips = min(TIP_RATIO * half_depth, top - FINGER_HOLD)
    return max(MIN_PUSH_HEIGHT,
               min(fingertips + FINGERTIP_DEPTH + PUSH_RAISE, plate_top - FINGER_BAND))


def _hand_reach(low: float, high: float) -> float:
    """Return how far the hand reaches ahead of the grasp point between two heights above it."""
    heights = [low, high, *(h for h in HAND_PROFILE[0] if low < h < high)]
    return float(np.max(np.interp(heights, *HAND_PROFILE)))


#: The rack's sides, each as (axis of the rack's frame, sign of its outward normal).
_SIDES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))


def _toward_centre(world: SkillWorld, i: str, j: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (start, end) of a push of i toward the rack's centre, ending at the plate's edge."""
    start_ref, rack_ref = reference_point(world, i), reference_point(world, j)
    direction = rack_ref[:2] - start_ref[:2]
    direction /= max(np.linalg.norm(direction), 1e-6)
    behind = float(np.max(half_extents(world, i)[:2])) + PUSH_START_GAP + FINGER_REACH
    stop = _plate_reach(world, j, direction) + CENTRE_PUSH_END
    return start_ref[:2] - direction * behind, rack_ref[:2] - direction * stop


def _plate_reach(world: SkillWorld, rack: str, direction: np.ndarray) -> float:
    """Return the distance from the rack's centre to its plate's edge against ``direction``.

    The plate is a rotated rectangle: its world bounding box overstates the reach of a
    turned rack, and a push that stops at the box's edge leaves the object short.
    """
    _, rotation = world.frame(rack)
    half = np.asarray(world.objects[rack].size[:2]) / 2
    local = np.abs(rotation[:2, :2].T @ direction[:2])
    return float(min(h / d for h, d in zip(half, local, strict=True) if d > 1e-6))


_CHECKPOINT = Path(__file__).with_name("push_under.pt")

#: The skill this plugin registers.
skill = Skill(
    name="push-under",
    primitive=push_under,
    bounds=BOUNDS,
    scripted_policy=scripted_action,
    checkpoint=_CHECKPOINT if _CHECKPOINT.is_file() else None,
    description="Push object i from behind until it stands under rack j.",
)
