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
from atr_tamp.sim.objects import bbox_pose
from atr_tamp.sim.primitives import (
    PULL_END_RADIUS,
    TABLE_REFERENCE,
    reference_point,
    target_problem,
)
from atr_tamp.sim.world import World

#: How far below an object's top the fingertips grip it, m.
GRIP_DEPTH = 0.025
#: Drop height above the support when releasing, m.
RELEASE_CLEARANCE = 0.012
#: Gap left between objects placed next to each other, m.
NEXTTO_GAP = 0.015
#: Height of the fingertips above the table while pushing, m.
PUSH_HEIGHT = 0.04
#: Distance of the fingertips from the plate's edge where a push ends, m.
PUSH_END_GAP = 0.03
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
#: How far the fingertips reach below the grasp point, m (measured on the Panda hand).
FINGERTIP_DROP = 0.012
#: Gap kept between the fingertips and the table when gripping the hook, m.
FINGERTIP_TABLE_GAP = 0.005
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
    """Grip i and release it on the table beside j, on the side with the most room.

    The sides are j's own (a turned object's world bounding box overstates its reach),
    and i keeps its heading while carried, so its reach toward j is that of its box.
    Beside a rack, i goes next to one of its legs: beside the middle of a side it would
    be farther from the raised plate than ``NEXTTO_DISTANCE``.
    """
    p_i = _pick_offset(world, i)
    reference = reference_point(world, j)
    _, rotation_j = bbox_pose(world, j)
    half_j = np.asarray(world.objects[j].size) / 2
    leg = world.objects[j].properties.get("leg_width") if world.objects[j].type == "rack" else None
    best, best_room = None, -math.inf
    for (axis, sign), along in itertools.product(
            ((1, 1.0), (1, -1.0), (0, -1.0), (0, 1.0)), (-1.0, 1.0) if leg else (0.0,)):
        direction = sign * rotation_j[:, axis]
        offset = direction * (half_j[axis] + _reach(world, i, direction) + NEXTTO_GAP)
        if leg:
            side = rotation_j[:, 1 - axis]
            offset = offset + along * side * (half_j[1 - axis] - leg / 2)
        spot = reference + offset
        if not layout.WORKSPACE.contains(spot[0], spot[1]):
            continue
        room = _clearance(world, spot, ignore={i, j})
        if room > best_room:
            best, best_room = offset, room
    if best is None:
        best = rotation_j[:, 1] * (half_j[1] + _reach(world, i, rotation_j[:, 1]) + NEXTTO_GAP)
    best[2] = _release_height(world, i) - reference[2]
    return np.concatenate([p_i, best])


def _reach(world: World, name: str, direction: np.ndarray) -> float:
    """Return how far an object's box reaches from its centre along a horizontal direction."""
    _, rotation = bbox_pose(world, name)
    half = np.asarray(world.objects[name].size) / 2
    return float(np.abs(rotation[:2, :2].T @ direction[:2]) @ half[:2])


def push_under(world: World, i: str, j: str) -> np.ndarray:
    """Push i from behind along the line to the rack's centre until it is just under the plate.

    The hand is taller than the gap under the plate, so the push ends with the fingertips
    at the plate's near edge: i, ahead of them, is then under the rack.
    """
    start_ref, rack_ref = reference_point(world, i), reference_point(world, j)
    direction = rack_ref[:2] - start_ref[:2]
    direction /= max(np.linalg.norm(direction), 1e-6)
    behind = float(np.max(_half_extents(world, i)[:2])) + 0.03
    plate_reach = _plate_reach(world, j, direction)
    p_i = np.array([*(-direction * behind), PUSH_HEIGHT - start_ref[2]])
    p_j = np.array([*(-direction * (plate_reach + PUSH_END_GAP)), PUSH_HEIGHT - rack_ref[2]])
    return np.concatenate([p_i, p_j])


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
        return short + max(HOOK_GRIP_ROOM - _clearance(world, grip, ignore={j}), 0.0)

    nearest = max(HOOK_GRIP_MIN, 2 * reach + HOOK_GRIP_CLEARANCE)
    farthest = max(handle - thickness - HOOK_GRIP_END, nearest)
    options = [float(d) for d in np.linspace(nearest, farthest, 12)]
    # The first option without shortfall, i.e. nearest the face; else the least short.
    from_face = min(options, key=lambda d: (shortfall(d), d))
    grip = grip_at(from_face)
    # Grip high enough on the thin handle that the fingertips clear the table.
    grip[2] = max(grip[2], FINGERTIP_DROP + FINGERTIP_TABLE_GAP)
    return np.concatenate([p_i, grip - reference_point(world, j)])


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
