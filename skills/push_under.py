"""The built-in ``push-under`` skill: push object i from behind until it stands under rack j.

Its PDDL action is ``push-under`` of the tabletop domain (``?j - rack``; effect
``(under i j)``). The primitive closes the gripper, lowers it at ``ref_i + p_i`` (behind
i) and pushes in a straight line to ``ref_j + p_j`` (relative to rack j); a push that
would enter the rack steeply first lines i up in front of the rack's side
(:func:`push_stages`), and a push that leaves i's centre short of the plate is finished
square to the side (``_finish_under``).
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
    footprint_excess,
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
#: Largest angle from a rack side's normal at which a push enters it in one go, rad.
SQUARE_ANGLE = math.radians(12.0)
#: Least share of a lining-up push that goes along the rack's side, toward the line.
LINE_UP_SLANT = 0.3
#: How far inside the plate's footprint i's centre must be for no finishing push, m.
FINISH_MARGIN = 0.01
#: Room between the fingers and i where a finishing push starts, m.
FINISH_START_GAP = 0.02
#: Least horizontal room around the hand where it is lowered for a finishing push, m.
FINISH_LOWERING_CLEARANCE = 0.04


def _entry_side(world: SkillWorld, rack: str, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the inward normal and the lateral axis of the rack side ``end`` lies before.

    That is the side whose edge ``end`` (x, y) is farthest out from.
    """
    centre, rotation = world.frame(rack)
    local = rotation[:2, :2].T @ (np.asarray(end[:2]) - centre[:2])
    beyond = np.abs(local) - np.asarray(world.objects[rack].size[:2]) / 2
    axis = int(np.argmax(beyond))
    inward = -math.copysign(1.0, float(local[axis])) * rotation[:2, axis]
    return inward, np.array([-inward[1], inward[0]])


def _square_push(centre: np.ndarray, inward: np.ndarray, distance: float, end: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the push along ``inward`` from ``distance`` behind ``centre`` to ``end``'s depth."""
    start = np.array([*(centre[:2] - inward * distance), end[2]])
    finish = start.copy()
    finish[:2] += inward * float((end[:2] - start[:2]) @ inward)
    return start, finish, inward


def push_stages(world: SkillWorld, i: str, j: str, start: np.ndarray, end: np.ndarray
                ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Return the straight pushes of a push under rack j: (start, end, lead) of the grasp point.

    ``lead`` is the direction the hand's thin side faces. A push that enters the rack side
    ``end`` lies before within ``SQUARE_ANGLE`` of square is one push, the hand square to
    the side. A steeper one is two: first the hand pushes i from ``start`` straight on,
    away from ``start``, until i's centre is on the side's normal through ``end`` (along
    the side instead when that push would not get it there); then, with as much room
    between the hand and i as the first push started with, straight in along the normal
    to ``end``. The second push is planned for where the first should leave i.
    """
    direction = end[:2] - start[:2]
    inward, lateral = _entry_side(world, j, end)
    if math.atan2(abs(float(direction @ lateral)), float(direction @ inward)) <= SQUARE_ANGLE:
        return [(start, end, inward)]
    centre = reference_point(world, i)
    distance = float(np.linalg.norm(centre[:2] - start[:2]))
    shift = float((end[:2] - centre[:2]) @ lateral)
    lead = (centre[:2] - start[:2]) / max(distance, 1e-6)
    first = start
    if float(lead @ lateral) * math.copysign(1.0, shift) < LINE_UP_SLANT:
        lead = lateral * math.copysign(1.0, shift)
        first = np.array([*(centre[:2] - lead * distance), start[2]])
    # How far i must go to be on the line, and the fingers with it, just behind it.
    travel = shift / float(lead @ lateral)
    reach = float((centre[:2] - first[:2]) @ lead) - object_reach(world, i, -lead) - FINGER_REACH
    lined = centre.copy()
    lined[:2] += lead * travel
    room = distance - object_reach(world, i, -lead)
    return [(first, first + np.array([*(lead * (travel + reach)), 0.0]), lead),
            _square_push(lined, inward, object_reach(world, i, -inward) + room, end)]


def _beside_opening(world: SkillWorld, i: str, rack: str, inward: np.ndarray) -> float:
    """Return how far i's centre, pushed in along ``inward``, passes beside the legs, m.

    That is its distance, across the push, beyond the inner face of the nearer leg of
    the rack side it faces; zero or less when its centre passes between the legs (its
    sides may still brush one: lined up a little off, the push often gets it in).
    """
    centre, rotation = world.frame(rack)
    lateral = np.array([-inward[1], inward[0]])
    half = float(np.abs(rotation[:2, :2].T @ lateral) @ np.asarray(world.objects[rack].size[:2])
                 ) / 2
    opening = half - world.objects[rack].properties["leg_width"]
    return abs(float((reference_point(world, i)[:2] - centre[:2]) @ lateral)) - opening


def push_under(world: SkillWorld, arm: Arm, i: str, j: str, action: np.ndarray) -> Outcome:
    """Push object i from behind it to a point under rack j, the last push square to j.

    The pushes are those of ``push_stages``: i lined up with the end first when the push
    would enter the rack steeply. The hand leads with its thin side, the last push square
    to the rack's side: its front then gets as close to the plate's edge as the hand can,
    which takes i, ahead of the fingers, farthest under the plate. When the lining-up
    push leaves i's centre beside the opening between the side's legs, the skill fails
    there, without the last push: the next try plans from where i is.
    """
    run = PrimitiveRun(world, arm, action)
    start = reference_point(world, i) + action[:3]
    end = reference_point(world, j) + action[3:]
    start[2] = max(start[2], MIN_PUSH_HEIGHT)
    end[2] = max(end[2], MIN_PUSH_HEIGHT)
    if np.linalg.norm(end[:2] - start[:2]) < 1e-3:
        return run.outcome(False, "the push has no length")
    stages = push_stages(world, i, j, start, end)
    if not all(within_reach(point) for first, last, _ in stages for point in (first, last)):
        return run.outcome(False, f"the push of {i} toward {j} is out of the arm's reach")
    # Close the fingers during the move to the first push's start, not before it.
    arm.close_gripper(wait=False)
    # The room between the hand and i where the first push starts; the last push
    # starts with as much room behind i, along its own direction.
    room = float(np.linalg.norm(action[:2])) - object_reach(world, i, -stages[0][2])
    for stage, (first, last, lead) in enumerate(stages):
        if stage:
            # A long lining-up push can lose i off the fingers (it slid 0.2 m aside);
            # pushed in from there, i would hit a leg or the rack's side, topple what it
            # carries, and leave the next try a worse scene than the first push did.
            beside = _beside_opening(world, i, j, lead)
            if beside > 0.0:
                return run.outcome(False, f"{i} ended {beside:.3f} m beside the opening "
                                          f"of {j} it was lined up for")
            # Aim the last push from where the first one really left i.
            first, last, lead = _square_push(reference_point(world, i), lead,
                                             object_reach(world, i, -lead) + room, end)
        error = push_line(run, i, j, first, last, heading(lead))
        if error:
            return run.outcome(False, error)
    error = _finish_under(run, i, j, end)
    if error:
        return run.outcome(False, error)
    # The gripper stays closed: the next grasp opens it first.
    return run.outcome(True)


def _finish_under(run: PrimitiveRun, i: str, j: str, end: np.ndarray) -> str:
    """Push i the rest of the way under rack j when the pushes left its centre outside.

    A long or slanted push lets i slide along the fingers, and its centre can end a few
    centimetres short of the plate's edge (measured: 1-5 cm on 5 of 18 failed episodes).
    When i's centre is then in front of the opening between a side's legs, one more push,
    square to that side, from just behind i to the depth of ``end`` (where the hand's front
    meets the plate), takes it in. Return an error, or '' when i is under, was not in front
    of an opening, or the finishing push arrived.
    """
    world = run.world
    centre = reference_point(world, i)
    if np.all(footprint_excess(world, j, centre) <= -FINISH_MARGIN):
        return ""
    inward, _ = _entry_side(world, j, centre)
    if _beside_opening(world, i, j, inward) > 0.0:
        return ""
    start, finish, _ = _square_push(
        centre, inward, object_reach(world, i, -inward) + FINGER_REACH + FINISH_START_GAP, end)
    travel = float((finish[:2] - start[:2]) @ inward)
    if (travel <= FINISH_START_GAP or not (within_reach(start) and within_reach(finish))
            or clearance(world, start, {i, j}) < FINISH_LOWERING_CLEARANCE):
        return ""
    return push_line(run, i, j, start, finish, heading(inward))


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
#: How far in front of a rack's side (beyond the object's reach) a push may line the object
#: up before pushing it in square, m.
STAGING_STANDOFFS = (0.03, 0.06, 0.10, 0.15, 0.20, 0.30)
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


def scripted_action(world: SkillWorld, i: str, j: str) -> np.ndarray:
    """Push i into the rack square through a side whose opening it can be lined up with.

    The hand is taller than the gap under the plate, so the push ends with the hand's
    front at the plate's edge: i, ahead of the fingers, is then under the plate. The push
    goes as high as keeps i upright: the hand is narrowest just above the fingers, so the
    lower on it the plate meets it, the farther i gets under. Of the sides and the points
    in front of them that i can be lined up on first (see :func:`push_stages`), the
    push takes one the arm can reach whose path is clear of the other objects, then the
    one in the fewest pushes, then the squarest (a slanted push slides i along the
    fingers), then the shortest.
    """
    height = _push_height(world, i, j)
    plate_top = world.aabb(j)[1][2]
    plate_bottom = plate_top - world.objects[j].properties["plate_thickness"]
    hand = _hand_reach(plate_bottom - height, plate_top - height)
    pushes = []
    for side in _SIDES:
        for start, end in _pushes(world, i, j, side, hand, height):
            stages = push_stages(world, i, j, start, end)
            if _feasible(world, i, j, stages):
                first, last, inward = stages[-1]
                skew = _skew(last - first, inward)
                length = sum(float(np.linalg.norm(b - a)) for a, b, _ in stages)
                blocked = not _path_clear(world, i, j, stages)
                pushes.append((blocked, len(stages), skew, length, start, end))
    if pushes:
        start, end = min(pushes, key=lambda push: push[:4])[4:]
    else:
        start, end = (np.array([*point, height]) for point in _toward_centre(world, i, j))
    return np.concatenate([start - reference_point(world, i), end - reference_point(world, j)])


def _skew(direction: np.ndarray, inward: np.ndarray) -> float:
    """Return the angle between a push along ``direction`` and a side's inward normal, rad."""
    return math.atan2(abs(float(direction[0] * inward[1] - direction[1] * inward[0])),
                      float(direction[:2] @ inward))


def _feasible(world: SkillWorld, i: str, rack: str,
              stages: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> bool:
    """Return whether the arm can make the pushes ``stages`` of i into ``rack``.

    The arm must reach every push and lower the gripper clear of the other objects; a
    single push must have i ahead of it. While i is lined up in front of the rack, the
    hand's wide side sweeps across the push and must pass the plate, and i itself must
    stay out of the rack's footprint.
    """
    if not all(within_reach(point) for first, last, _ in stages for point in (first, last)):
        return False
    if any(clearance(world, first, ignore={i, rack}) < LOWERING_CLEARANCE
           for first, _, _ in stages):
        return False
    if len(stages) == 1:
        # A lining-up start that turned out square to the side may lie ahead of i.
        first, last, _ = stages[0]
        ahead = world.frame(i)[0][:2] - first[:2]
        return float(ahead @ (last[:2] - first[:2])) > 0.0
    (first, last, _), (square_start, _, inward) = stages
    centre = world.frame(i)[0]
    lined = square_start[:2] + inward * float(np.linalg.norm(first[:2] - centre[:2]))
    return (footprint_distance(world, rack, first, last) >= HAND_HALF_WIDTH
            and footprint_distance(world, rack, centre, lined)
            >= min(world.objects[i].size[:2]) / 2 + STAGING_STANDOFFS[0])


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


def _pushes(world: SkillWorld, i: str, rack: str, side: tuple[int, float], hand: float,
            height: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Return (start, end) of pushes of i into ``rack`` through ``side`` at ``height``.

    Every push ends with the hand's front, ``hand`` ahead of the grasp point, at the side's
    edge. One aims i straight at the opening between the legs: on the side's normal
    through i's centre, or through the opening's nearest point when i stands beside it.
    The others line i up first, for the middle of the opening (a lining-up push leaves i
    off its line by a few centimetres), at ``STAGING_STANDOFFS`` out from the side or
    where it stands now. There are none when i is not in front of the side or does not
    fit between its legs. When i's front is under the plate already (a push left it
    short), there is only the first: lining i up would drag it along the plate's edge.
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
        return []
    middle = centre[:2] + outward * (depth + hand + PUSH_END_GAP)
    ahead = middle + lateral * float(np.clip(across, -room, room))
    # (where the grasp point ends, what i is aimed at); from under the plate's edge, i
    # is aimed straight in (its centre may already be beyond where the grasp point ends).
    targets = [(ahead, position - outward if reaches_in else ahead)]
    if not reaches_in:
        targets.append((middle, middle + outward * (out - depth - hand - PUSH_END_GAP)))
        targets += [(middle, middle + outward * (edge + standoff - depth - hand - PUSH_END_GAP))
                    for standoff in STAGING_STANDOFFS]
    # Lowered behind a tall object, the hand above the fingers, which reaches farther
    # ahead, must clear it too.
    hand_ahead = _hand_reach(-FINGERTIP_DEPTH, world.aabb(i)[1][2] - height)
    pushes = []
    for end, target in targets:
        direction = target - position
        if np.linalg.norm(direction) < 1e-3:
            continue
        direction /= np.linalg.norm(direction)
        behind = object_reach(world, i, -direction) + hand_ahead + PUSH_START_GAP
        pushes.append((np.array([*(position - direction * behind), height]),
                       np.array([*end, height])))
    return pushes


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
