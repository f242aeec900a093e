"""Scripted policies: heuristics that read poses and sizes and pick each skill's action.

They prove the primitives work, bootstrap data and serve as oracles in tests. Each one
returns the 6-D action ``(p_i, p_j)`` of ``atr_tamp.sim.primitives`` for the current
state of the world; they see the simulator's ground truth, not the point cloud.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pybullet

from atr_tamp.sim import layout
from atr_tamp.sim.objects import bbox_pose, footprint_distance
from atr_tamp.sim.primitives import (
    ACTION_BOUNDS,
    FINGER_REACH,
    HAND_ROOM,
    MIN_PUSH_HEIGHT,
    PULL_END_RADIUS,
    TABLE_REFERENCE,
    clearance,
    footprint_room,
    grasp_yaw,
    hand_room,
    object_reach,
    push_stages,
    reference_point,
    target_problem,
    within_reach,
)
from atr_tamp.sim.world import HAND_HALF_EXTENTS, World

#: How far below an object's top the fingertips grip it, m.
GRIP_DEPTH = 0.025
#: Drop height above the support when releasing, m.
RELEASE_CLEARANCE = 0.012
#: Gap left between objects placed next to each other, m.
NEXTTO_GAP = 0.015
#: Room around a spot beside an object beyond which more room does not matter, m.
NEXTTO_ROOM = 0.06
#: Depth of a spot beside an object in the workspace beyond which more does not matter, m.
NEXTTO_DEPTH = 0.05
#: Highest the fingertips push an object, in its half depths: an object pushed higher than
#: about 1/mu (mu = 0.36, the box's and the table's friction of 0.6 multiplied) tips over.
TIP_RATIO = 2.2
#: How far below a pushed object's top the fingertips at least go, m.
FINGER_HOLD = 0.015
#: How far the fingertips reach below the grasp point, m.
FINGERTIP_DEPTH = 0.008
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
#: Least distance along the handle from the head's inner face to the grip, m.
HOOK_GRIP_MIN = 0.12
#: Room between the pulled object's near side and the grip, m.
HOOK_GRIP_CLEARANCE = 0.05
#: Least distance of the grip from the handle's near end, m.
HOOK_GRIP_END = 0.03
#: Farthest the grasp point reaches down to the table, m from the base (measured: 0.75).
HOOK_REACH_RADIUS = 0.72
#: Nearest to the base the grasp point goes down to the table, m (measured: 0.30).
HOOK_NEAR_RADIUS = 0.31
#: Gap kept between the fingertips and the table when gripping the hook, m.
FINGERTIP_TABLE_GAP = 0.008
#: Least horizontal room between the hook's grip and any other object, m (the fingers').
HOOK_GRIP_ROOM = 0.04


def _half_extents(world: World, name: str) -> np.ndarray:
    """Return the half extents (x, y, z) of an object's world axis-aligned bounding box."""
    low, high = world.aabb(name)
    return (high - low) / 2


def _support_top(world: World, name: str) -> float:
    """Return the world height of the surface that holds objects placed on ``name``."""
    if name == "table":
        return 0.0
    obj = world.objects[name]
    centre, _ = bbox_pose(world, name)
    if obj.type == "container":
        return centre[2] - obj.size[2] / 2 + obj.properties.get("floor_thickness", 0.012)
    return centre[2] + obj.size[2] / 2


def _grip_height(world: World, name: str) -> float:
    """Return the height below the object's top at which to grip it.

    A container is gripped by a wall, its inner finger above the floor.
    """
    obj = world.objects[name]
    if obj.type == "container":
        return min(GRIP_DEPTH, (obj.size[2] - obj.properties["floor_thickness"]) / 2)
    return min(GRIP_DEPTH, obj.size[2] / 2)


def _pick_offset(world: World, name: str, skill: str) -> np.ndarray:
    """Return p for grasping an object just below its top, at its centre.

    A container, wider than the open gripper, is gripped at the middle of a wall's rim:
    a wall within reach of the skill's action bounds, then the one where the hand has the
    most room (up to ``HAND_ROOM``), then the one deepest in the workspace (the wall
    nearest the base can be too near for the arm to reach down).
    """
    obj = world.objects[name]
    height = obj.size[2] / 2 - _grip_height(world, name)
    if obj.type != "container":
        return np.array([0.0, 0.0, height])
    centre, rotation = bbox_pose(world, name)
    inset = np.asarray(obj.size[:2]) / 2 - obj.properties["wall_thickness"] / 2
    bounds = ACTION_BOUNDS[skill]
    best, best_key = None, None
    for axis, side in itertools.product((0, 1), (-1.0, 1.0)):
        local = np.zeros(3)
        local[axis] = side * inset[axis]
        offset = rotation @ local
        offset[2] = height
        point = centre + offset
        room = min(hand_room(world, name, point, grasp_yaw(world, name, point)), HAND_ROOM)
        within = bool(np.all(offset >= bounds.low[:3]) and np.all(offset <= bounds.high[:3]))
        key = (within, room, _workspace_depth(point))
        if best_key is None or key > best_key:
            best, best_key = offset, key
    return best


def _release_height(world: World, held: str) -> float:
    """Return how far above the support the grasp point is when the held object touches it."""
    return world.objects[held].size[2] - _grip_height(world, held) + RELEASE_CLEARANCE


def place_onto(world: World, i: str, j: str) -> np.ndarray:
    """Grip i at the top of its centre (a container by a wall) and release it centred on j.

    i is carried without turning, so the grasp point lets go where i's centre lands plus
    the grasp's offset from that centre.
    """
    p_i = _pick_offset(world, i, "place-onto")
    reference = reference_point(world, j)
    if j == "table":
        spot = _free_table_spot(world, i)
        p_j = np.array([spot[0] - reference[0], spot[1] - reference[1], 0.0])
    else:
        p_j = np.zeros(3)
    p_j[:2] += p_i[:2]
    p_j[2] = _support_top(world, j) + _release_height(world, i) - reference[2]
    return np.concatenate([p_i, p_j])


def place_nextto(world: World, i: str, j: str) -> np.ndarray:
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
    p_i = _pick_offset(world, i, "place-nextto")
    grasp = reference_point(world, i) + p_i
    release_height = _release_height(world, i)
    reference = reference_point(world, j)
    _, rotation_j = bbox_pose(world, j)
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
        if not layout.WORKSPACE.contains(spot[0], spot[1]):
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
        release = np.array([spot[0] + p_i[0], spot[1] + p_i[1], release_height])
        yaw = grasp_yaw(world, i, grasp, release)
        room = (hand_room(world, i, release, yaw) > 0.0, _landing_room(world, i, j, spot) > 0.0,
                min(clearance(world, spot, ignore={i, j}), NEXTTO_ROOM),
                min(_workspace_depth(spot), NEXTTO_DEPTH), float(direction[:2] @ toward),
                along * float(side[:2] @ toward))
        if room > best_room:
            best, best_room = offset, room
    if best is None:
        side = rotation_j[:, 1]
        best = side * (half_j[1] + object_reach(world, i, side) + NEXTTO_GAP)
    best[:2] += p_i[:2]  # i's centre lands at the spot: the grasp point is off it by p_i
    best[2] = _release_height(world, i) - reference[2]
    return np.concatenate([p_i, best])


def _landing_room(world: World, i: str, j: str, spot: np.ndarray) -> float:
    """Return the room between i's footprint, moved to ``spot`` with its heading, and the rest.

    The footprint is sampled on a 7 x 7 grid; every object but i and j counts.
    """
    _, rotation = bbox_pose(world, i)
    half = np.asarray(world.objects[i].size[:2]) / 2
    grid = np.array([(a, b) for a in np.linspace(-1, 1, 7) for b in np.linspace(-1, 1, 7)])
    points = np.asarray(spot)[:2] + (grid * half) @ rotation[:2, :2].T
    return footprint_room(world, points, {i, j})


def _workspace_depth(point: np.ndarray) -> float:
    """Return how far the table point lies inside the workspace's boundary, m."""
    ws = layout.WORKSPACE
    radius = math.hypot(point[0], point[1])
    return min(radius - ws.min_radius, ws.max_radius - radius, point[0] - ws.min_x,
               ws.max_abs_y - abs(point[1]))


def push_under(world: World, i: str, j: str) -> np.ndarray:
    """Push i into the rack square through a side whose opening it can be lined up with.

    The hand is taller than the gap under the plate, so the push ends with the hand's
    front at the plate's edge: i, ahead of the fingers, is then under the plate. The push
    goes as high as keeps i upright: the hand is narrowest just above the fingers, so the
    lower on it the plate meets it, the farther i gets under. Of the sides and the points
    in front of them that i can be lined up on first (see ``primitives.push_stages``), the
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


def _feasible(world: World, i: str, rack: str,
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
        ahead = bbox_pose(world, i)[0][:2] - first[:2]
        return float(ahead @ (last[:2] - first[:2])) > 0.0
    (first, last, _), (square_start, _, inward) = stages
    centre = bbox_pose(world, i)[0]
    lined = square_start[:2] + inward * float(np.linalg.norm(first[:2] - centre[:2]))
    return (footprint_distance(world, rack, first, last) >= HAND_HALF_WIDTH
            and footprint_distance(world, rack, centre, lined)
            >= min(world.objects[i].size[:2]) / 2 + STAGING_STANDOFFS[0])


def _path_clear(world: World, i: str, rack: str,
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


def _pushes(world: World, i: str, rack: str, side: tuple[int, float], hand: float,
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
    centre, rotation = bbox_pose(world, rack)
    size = world.objects[rack].size
    outward, lateral = sign * rotation[:2, axis], rotation[:2, 1 - axis]
    depth = size[axis] / 2
    position = bbox_pose(world, i)[0][:2]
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


def _push_height(world: World, i: str, rack: str) -> float:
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


def _toward_centre(world: World, i: str, j: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (start, end) of a push of i toward the rack's centre, ending at the plate's edge."""
    start_ref, rack_ref = reference_point(world, i), reference_point(world, j)
    direction = rack_ref[:2] - start_ref[:2]
    direction /= max(np.linalg.norm(direction), 1e-6)
    behind = float(np.max(_half_extents(world, i)[:2])) + PUSH_START_GAP + FINGER_REACH
    stop = _plate_reach(world, j, direction) + CENTRE_PUSH_END
    return start_ref[:2] - direction * behind, rack_ref[:2] - direction * stop


def _plate_reach(world: World, rack: str, direction: np.ndarray) -> float:
    """Return the distance from the rack's centre to its plate's edge against ``direction``.

    The plate is a rotated rectangle: its world bounding box overstates the reach of a
    turned rack, and a push that stops at the box's edge leaves the object short.
    """
    _, rotation = bbox_pose(world, rack)
    half = np.asarray(world.objects[rack].size[:2]) / 2
    local = np.abs(rotation[:2, :2].T @ direction[:2])
    return float(min(h / d for h, d in zip(half, local, strict=True) if d > 1e-6))


def pull_with(world: World, i: str, j: str) -> np.ndarray:
    """Grip the hook's handle where the arm reaches it all along the pull; head just beyond i.

    The head's inner face goes down just beyond i. Along the handle, the grip keeps
    ``HOOK_GRIP_MIN`` from the face and room for i, which lies between the face and the
    hand; within that, it is the point nearest the face that the hand reaches on the
    table where the hook lies now, at the pull's start and at its end.
    """
    hook = world.objects[j]
    handle, _, thickness = hook.size
    target = reference_point(world, i)
    bearing = math.atan2(target[1], target[0])
    outward = np.array([math.cos(bearing), math.sin(bearing), 0.0])
    reach = float(np.max(_half_extents(world, i)[:2]))
    p_i = outward * (reach + thickness / 2 + 0.02)
    p_i[2] = thickness / 2 + 0.004 - target[2]
    face_radius = float(np.linalg.norm((target + p_i)[:2]))
    position, orientation = world.pose(j)
    rotation = np.reshape(pybullet.getMatrixFromQuaternion(orientation), (3, 3))

    def grip_at(from_face: float) -> np.ndarray:
        return position + rotation @ np.array([handle / 2 - thickness - from_face, 0.0, 0.0])

    def shortfall(from_face: float) -> float:
        """How far (m) gripping here leaves the hand out of reach or crowded; 0 if not."""
        grip = grip_at(from_face)
        radii = (float(np.linalg.norm(grip[:2])), face_radius - from_face,
                 PULL_END_RADIUS - from_face)
        short = sum(max(HOOK_NEAR_RADIUS - r, r - HOOK_REACH_RADIUS, 0.0) for r in radii)
        return short + max(HOOK_GRIP_ROOM - clearance(world, grip, ignore={j}), 0.0)

    nearest = max(HOOK_GRIP_MIN, 2 * reach + HOOK_GRIP_CLEARANCE)
    farthest = max(handle - thickness - HOOK_GRIP_END, nearest)
    options = [float(d) for d in np.linspace(nearest, farthest, 12)]
    # The first option without shortfall, i.e. nearest the face; else the least short.
    from_face = min(options, key=lambda d: (shortfall(d), d))
    grip = grip_at(from_face)
    # Grip high enough on the thin handle that the fingertips clear the table.
    grip[2] = max(grip[2], FINGERTIP_DEPTH + FINGERTIP_TABLE_GAP)
    return np.concatenate([p_i, grip - reference_point(world, j)])


def _free_table_spot(world: World, held: str) -> np.ndarray:
    """Return a point in the workspace far from every other object."""
    best, best_room = TABLE_REFERENCE[:2], -math.inf
    for radius in np.linspace(layout.WORKSPACE.min_radius + 0.08, layout.WORKSPACE.max_radius
                              - 0.08, 5):
        for angle in np.linspace(-0.8, 0.8, 9):
            spot = np.array([radius * math.cos(angle), radius * math.sin(angle), 0.0])
            if not layout.WORKSPACE.contains(spot[0], spot[1]):
                continue
            room = clearance(world, spot, ignore={held})
            if room > best_room:
                best, best_room = spot[:2], room
    return best


def _guarded(skill: str, policy):
    """Wrap a policy so that impossible targets get the neutral (zero) action."""

    def act(world: World, i: str, j: str) -> np.ndarray:
        if target_problem(world, skill, i, j):
            return np.zeros(6)
        return policy(world, i, j)

    act.__name__ = policy.__name__
    act.__doc__ = policy.__doc__
    return act


#: The scripted policy of each skill: (world, i, j) -> 6-D action.
SCRIPTED_POLICIES = {
    name: _guarded(name, policy) for name, policy in (
        ("place-onto", place_onto),
        ("place-nextto", place_nextto),
        ("push-under", push_under),
        ("pull-with", pull_with),
    )
}
