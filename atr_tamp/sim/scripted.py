"""Scripted policies: heuristics that read poses and sizes and pick each skill's action.

They prove the primitives work, bootstrap data and serve as oracles in tests. Each one
returns the 6-D action ``(p_i, p_j)`` of ``atr_tamp.sim.primitives`` for the current
state of the world; they see the simulator's ground truth, not the point cloud.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet

from atr_tamp.sim import layout
from atr_tamp.sim.objects import bbox_pose
from atr_tamp.sim.primitives import TABLE_REFERENCE, reference_point
from atr_tamp.sim.world import World

#: How far below an object's top the fingertips grip it, m.
GRIP_DEPTH = 0.025
#: Drop height above the support when releasing, m.
RELEASE_CLEARANCE = 0.012
#: Gap left between objects placed next to each other, m.
NEXTTO_GAP = 0.015
#: Lowest height of the grasp point above the table while pushing, m (fingertips 1 cm lower).
PUSH_HEIGHT = 0.03
#: Highest the rack's plate may reach above the grasp point while pushing, m: above it the
#: wrist, which reaches farther ahead than the hand, would meet the plate's edge.
WRIST_CLEARANCE = 0.10
#: How far the closed gripper reaches ahead of the grasp point along a push (its fingers
#: pushing with their flat side), by height above the grasp point, m: the fingers up to
#: 3.5 cm, then the hand's sloping front, then the wrist. Measured on the Panda's meshes.
HAND_PROFILE = ((0.0, 0.011), (0.03, 0.012), (0.04, 0.018), (0.06, 0.023), (0.08, 0.028),
                (0.10, 0.033), (0.11, 0.041), (0.12, 0.045), (1.0, 0.045))
#: Half the hand's width across a push, m.
HAND_HALF_WIDTH = 0.108
#: Gap left between the hand and the plate's edge where a push ends, m.
PLATE_CLEARANCE = 0.003
#: Gap between the hand's front and the object when the push starts, m.
PUSH_BEHIND = 0.05
#: How far inside the plate's edge a pushed object aims its centre, m.
PUSH_INSET = 0.04
#: Room kept between a pushed object and the rack's legs, m.
PUSH_SIDE_MARGIN = 0.01
#: Where along its handle the hook is gripped, from the handle's near end, m.
HOOK_GRIP = 0.06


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
    """Return the height below the object's top at which to grip it."""
    return min(GRIP_DEPTH, world.objects[name].size[2] / 2)


def _pick_offset(world: World, name: str) -> np.ndarray:
    """Return p for grasping an object just below its top, at its centre."""
    return np.array([0.0, 0.0, world.objects[name].size[2] / 2 - _grip_height(world, name)])


def _release_height(world: World, held: str) -> float:
    """Return how far above the support the grasp point is when the held object touches it."""
    return world.objects[held].size[2] - _grip_height(world, held) + RELEASE_CLEARANCE


def place_onto(world: World, i: str, j: str) -> np.ndarray:
    """Grip i at the top of its centre and release it centred on j."""
    p_i = _pick_offset(world, i)
    reference = reference_point(world, j)
    if j == "table":
        spot = _free_table_spot(world, i)
        p_j = np.array([spot[0] - reference[0], spot[1] - reference[1], 0.0])
    else:
        p_j = np.zeros(3)
    p_j[2] = _support_top(world, j) + _release_height(world, i) - reference[2]
    return np.concatenate([p_i, p_j])


def place_nextto(world: World, i: str, j: str) -> np.ndarray:
    """Grip i and release it on the table beside j, on the side with the most room."""
    p_i = _pick_offset(world, i)
    reference = reference_point(world, j)
    reach_j = _half_extents(world, j)
    reach_i = _half_extents(world, i)
    best, best_room = None, -math.inf
    for axis, sign in ((1, 1.0), (1, -1.0), (0, -1.0), (0, 1.0)):
        offset = np.zeros(3)
        offset[axis] = sign * (reach_j[axis] + reach_i[axis] + NEXTTO_GAP)
        spot = reference + offset
        if not layout.WORKSPACE.contains(spot[0], spot[1]):
            continue
        room = _clearance(world, spot, ignore={i, j})
        if room > best_room:
            best, best_room = offset, room
    if best is None:
        best = np.array([0.0, reach_j[1] + reach_i[1] + NEXTTO_GAP, 0.0])
    best[2] = _release_height(world, i) - reference[2]
    return np.concatenate([p_i, best])


def push_under(world: World, i: str, j: str) -> np.ndarray:
    """Push i in a straight line through one side of rack j's legs until it is under the plate.

    The hand is taller than the gap under the plate, so it cannot follow i in: the push
    ends with the hand's front just short of the plate's edge, and i, ahead of it, has its
    centre under the plate. Each of the plate's four sides is a candidate entry; i aims
    at a point just inside that side, laterally as close to its own line as the legs
    allow (so the push is square to the side where it can be). The side chosen leaves i's
    centre deepest under the plate, with nothing else standing in the hand's sweep.
    """
    start_ref, rack_ref = reference_point(world, i), reference_point(world, j)
    centre = start_ref[:2]
    height = _push_height(world, i, j)
    best, best_score = None, -math.inf
    for plan in _push_plans(world, i, j, height):
        score = plan.depth - 0.2 * plan.blocked
        if score > best_score:
            best, best_score = plan, score
    if best is None:
        # No side admits i (too wide for every gap): push at the rack's centre anyway.
        direction = rack_ref[:2] - centre
        direction /= max(np.linalg.norm(direction), 1e-6)
        start = centre - direction * (_extent(world, i, direction) + PUSH_BEHIND)
        end = rack_ref[:2] - direction * (_plate_reach(world, j, direction) + _hand_front(1.0))
    else:
        start, end = best.start, best.end
    p_i = np.array([*(start - centre), height - start_ref[2]])
    p_j = np.array([*(end - rack_ref[:2]), height - rack_ref[2]])
    return np.concatenate([p_i, p_j])


@dataclass(frozen=True)
class _PushPlan:
    """A candidate push: where the grasp point starts and ends, and how well it does."""

    start: np.ndarray
    end: np.ndarray
    depth: float
    """How far inside the plate's footprint i's centre ends, m (negative: short of it)."""
    blocked: int
    """How many other objects stand in the way of the hand or of i."""


def _push_height(world: World, i: str, j: str) -> float:
    """Return the grasp point's height for pushing i under j: low, but the wrist above the plate."""
    plate_top = float(world.aabb(j)[1][2])
    object_top = float(world.aabb(i)[1][2])
    # Push no higher than halfway up i, so that it slides rather than tips.
    return max(PUSH_HEIGHT, min(plate_top - WRIST_CLEARANCE, object_top / 2))


def _push_plans(world: World, i: str, j: str, height: float) -> list[_PushPlan]:
    """Return a push plan for every side of rack j's plate that i fits through."""
    rack = world.objects[j]
    rack_centre, rotation = bbox_pose(world, j)
    axes = rotation[:2, :2]
    half = np.asarray(rack.size[:2]) / 2
    leg = float(rack.properties.get("leg_width", 0.02))
    centre = reference_point(world, i)[:2]
    local = axes.T @ (centre - rack_centre[:2])
    plate = _rectangle(rack_centre[:2], axes, half)
    # i's near face ends at the front of the part of the gripper that touches it, which for
    # a tall object is the hand, ahead of the fingers; the hand stops at the plate's edge.
    contact = _hand_front(world.aabb(i)[1][2] - height)
    front = _hand_front(world.aabb(j)[1][2] - height) + PLATE_CLEARANCE
    plans = []
    for axis in (0, 1):
        for sign in (-1.0, 1.0):
            across = 1 - axis
            inward = -sign * axes[:, axis]
            width = _extent(world, i, axes[:, across])
            room = half[across] - leg - width - PUSH_SIDE_MARGIN
            if room < 0.0:
                continue
            aim = np.zeros(2)
            aim[axis] = sign * (half[axis] - PUSH_INSET)
            aim[across] = float(np.clip(local[across], -room, room))
            target = rack_centre[:2] + axes @ aim
            direction = target - centre
            length = float(np.linalg.norm(direction))
            if length < 1e-3 or float(np.dot(direction, inward)) <= 0.0:
                continue
            direction /= length
            reach = _extent(world, i, direction)
            start = centre - direction * (reach + PUSH_BEHIND)
            travel = _hand_travel(start, direction, plate, front, length + reach + PUSH_BEHIND)
            end = start + direction * travel
            final = end + direction * (contact + reach)
            depth = _depth_inside(final, rack_centre[:2], axes, half)
            sweep = _sweep(start, end, direction, HAND_HALF_WIDTH)
            path = _sweep(centre, final, direction, width)
            blocked = sum(1 for name in world.objects if name not in (i, j)
                          and (_overlaps(world, name, sweep) or _overlaps(world, name, path)))
            plans.append(_PushPlan(start, end, depth, blocked))
    return plans


def _extent(world: World, name: str, direction: np.ndarray) -> float:
    """Return how far an object's footprint reaches from its centre along ``direction``."""
    obj = world.objects[name]
    if obj.type == "can":
        return obj.size[0] / 2
    _, rotation = bbox_pose(world, name)
    local = np.abs(rotation[:2, :2].T @ direction[:2])
    return float(local[0] * obj.size[0] / 2 + local[1] * obj.size[1] / 2)


def _rectangle(centre: np.ndarray, axes: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Return the four corners (4, 2) of a rectangle with the given centre, axes and half sizes."""
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    return centre + (signs * half) @ axes.T


def _separated(a: np.ndarray, b: np.ndarray) -> bool:
    """Return whether two convex polygons (corners in order) do not overlap."""
    for polygon in (a, b):
        for k in range(len(polygon)):
            edge = polygon[(k + 1) % len(polygon)] - polygon[k]
            normal = np.array([-edge[1], edge[0]])
            pa, pb = a @ normal, b @ normal
            if pa.max() < pb.min() or pb.max() < pa.min():
                return True
    return False


def _hand_front(height: float) -> float:
    """Return how far the gripper reaches ahead of the grasp point up to ``height`` above it."""
    heights, fronts = zip(*HAND_PROFILE, strict=True)
    return float(np.interp(max(height, 0.0), heights, fronts))


def _hand_travel(start: np.ndarray, direction: np.ndarray, plate: np.ndarray, front: float,
                 limit: float) -> float:
    """Return how far the grasp point can push along ``direction`` before the hand meets the plate.

    The hand's footprint is a rectangle reaching ``front`` ahead of the grasp point and
    ``HAND_HALF_WIDTH`` to either side.
    """
    axes = np.column_stack([direction, [-direction[1], direction[0]]])
    travel, step = 0.0, 0.002
    while travel + step <= limit:
        point = start + direction * (travel + step)
        hand = _rectangle(point + direction * (front - 0.05) / 2, axes,
                          np.array([(front + 0.05) / 2, HAND_HALF_WIDTH]))
        if not _separated(hand, plate):
            break
        travel += step
    return travel


def _depth_inside(point: np.ndarray, centre: np.ndarray, axes: np.ndarray,
                  half: np.ndarray) -> float:
    """Return how far ``point`` lies inside a rectangle's boundary (negative outside)."""
    local = np.abs(axes.T @ (point - centre))
    return float(np.min(half - local))


def _sweep(start: np.ndarray, end: np.ndarray, direction: np.ndarray,
           half_width: float) -> np.ndarray:
    """Return the rectangle a footprint of ``half_width`` sweeps from ``start`` to ``end``."""
    length = float(np.linalg.norm(end - start))
    axes = np.column_stack([direction, [-direction[1], direction[0]]])
    return _rectangle((start + end) / 2, axes, np.array([length / 2 + 0.02, half_width]))


def _overlaps(world: World, name: str, polygon: np.ndarray) -> bool:
    """Return whether an object's world bounding box (on the table) overlaps ``polygon``."""
    low, high = world.aabb(name)
    if low[2] > 0.2:
        return False
    box = np.array([[low[0], low[1]], [high[0], low[1]], [high[0], high[1]], [low[0], high[1]]])
    return not _separated(box, polygon)


def pull_with(world: World, i: str, j: str) -> np.ndarray:
    """Grip the hook near the end of its handle; put the head's inner face just beyond i."""
    hook = world.objects[j]
    handle, head, thickness = hook.size
    position, orientation = world.pose(j)
    rotation = np.reshape(pybullet.getMatrixFromQuaternion(orientation), (3, 3))
    grip_local = np.array([-handle / 2 + HOOK_GRIP, 0.0, 0.0])
    grip = position + rotation @ grip_local
    p_j = grip - reference_point(world, j)
    target = reference_point(world, i)
    bearing = math.atan2(target[1], target[0])
    outward = np.array([math.cos(bearing), math.sin(bearing), 0.0])
    reach = float(np.max(_half_extents(world, i)[:2]))
    p_i = outward * (reach + thickness / 2 + 0.02)
    p_i[2] = thickness / 2 + 0.004 - target[2]
    return np.concatenate([p_i, p_j])


def _clearance(world: World, point: np.ndarray, ignore: set[str]) -> float:
    """Return the horizontal distance from ``point`` to the nearest other object's box."""
    nearest = math.inf
    for name in world.objects:
        if name in ignore:
            continue
        low, high = world.aabb(name)
        dx = max(low[0] - point[0], 0.0, point[0] - high[0])
        dy = max(low[1] - point[1], 0.0, point[1] - high[1])
        nearest = min(nearest, math.hypot(dx, dy))
    return nearest


def _free_table_spot(world: World, held: str) -> np.ndarray:
    """Return a point in the workspace far from every other object."""
    best, best_room = TABLE_REFERENCE[:2], -math.inf
    for radius in np.linspace(layout.WORKSPACE.min_radius + 0.08, layout.WORKSPACE.max_radius
                              - 0.08, 5):
        for angle in np.linspace(-0.8, 0.8, 9):
            spot = np.array([radius * math.cos(angle), radius * math.sin(angle), 0.0])
            if not layout.WORKSPACE.contains(spot[0], spot[1]):
                continue
            room = _clearance(world, spot, ignore={held})
            if room > best_room:
                best, best_room = spot[:2], room
    return best


#: The scripted policy of each skill: (world, i, j) -> 6-D action.
SCRIPTED_POLICIES = {
    "place-onto": place_onto,
    "place-nextto": place_nextto,
    "push-under": push_under,
    "pull-with": pull_with,
}
