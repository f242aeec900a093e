"""Where a scripted policy grips an object and where an object lands when let go.

Heuristics for the scripted policies of skills that pick and place (they read the
objects' true sizes: oracles, for bootstrapping and tests): the grasp offset just below
an object's top (a container by a wall's rim), the height at which a held object
touches its support, the top surface of a support, and the free spots of the workspace.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

import numpy as np

from atr_tamp.sim import layout
from atr_tamp.sim.motions import HAND_ROOM, TABLE_REFERENCE, clearance, grasp_yaw, hand_room
from atr_tamp.sim.objects import bbox_pose

if TYPE_CHECKING:
    from atr_tamp.sim.handles import SkillWorld
    from atr_tamp.skill import ActionBounds

#: How far below an object's top the fingertips grip it, m.
GRIP_DEPTH = 0.025
#: Drop height above the support when releasing, m.
RELEASE_CLEARANCE = 0.012
#: How far the fingertips reach below the grasp point, m.
FINGERTIP_DEPTH = 0.008


def half_extents(world: SkillWorld, name: str) -> np.ndarray:
    """Return the half extents (x, y, z) of an object's world axis-aligned bounding box."""
    low, high = world.aabb(name)
    return (high - low) / 2


def support_top(world: SkillWorld, name: str) -> float:
    """Return the world height of the surface that holds objects placed on ``name``."""
    if name == "table":
        return 0.0
    obj = world.objects[name]
    centre, _ = bbox_pose(world, name)
    if obj.type == "container":
        return centre[2] - obj.size[2] / 2 + obj.properties.get("floor_thickness", 0.012)
    return centre[2] + obj.size[2] / 2


def grip_height(world: SkillWorld, name: str) -> float:
    """Return the height below the object's top at which to grip it.

    A container is gripped by a wall, its inner finger above the floor.
    """
    obj = world.objects[name]
    if obj.type == "container":
        return min(GRIP_DEPTH, (obj.size[2] - obj.properties["floor_thickness"]) / 2)
    return min(GRIP_DEPTH, obj.size[2] / 2)


def pick_offset(world: SkillWorld, name: str, bounds: ActionBounds) -> np.ndarray:
    """Return p for grasping an object just below its top, at its centre.

    A container, wider than the open gripper, is gripped at the middle of a wall's rim:
    a wall within reach of the skill's action ``bounds``, then the one where the hand has the
    most room (up to ``HAND_ROOM``), then the one deepest in the workspace (the wall
    nearest the base can be too near for the arm to reach down).
    """
    obj = world.objects[name]
    height = obj.size[2] / 2 - grip_height(world, name)
    if obj.type != "container":
        return np.array([0.0, 0.0, height])
    centre, rotation = bbox_pose(world, name)
    inset = np.asarray(obj.size[:2]) / 2 - obj.properties["wall_thickness"] / 2
    best, best_key = None, None
    for axis, side in itertools.product((0, 1), (-1.0, 1.0)):
        local = np.zeros(3)
        local[axis] = side * inset[axis]
        offset = rotation @ local
        offset[2] = height
        point = centre + offset
        room = min(hand_room(world, name, point, grasp_yaw(world, name, point)), HAND_ROOM)
        within = bool(np.all(offset >= bounds.low[:3]) and np.all(offset <= bounds.high[:3]))
        key = (within, room, workspace_depth(point))
        if best_key is None or key > best_key:
            best, best_key = offset, key
    return best


def release_height(world: SkillWorld, held: str) -> float:
    """Return how far above the support the grasp point is when the held object touches it."""
    return world.objects[held].size[2] - grip_height(world, held) + RELEASE_CLEARANCE


def free_table_spot(world: SkillWorld, held: str) -> np.ndarray:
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


def workspace_depth(point: np.ndarray) -> float:
    """Return how far the table point lies inside the workspace's boundary, m."""
    ws = layout.WORKSPACE
    radius = math.hypot(point[0], point[1])
    return min(radius - ws.min_radius, ws.max_radius - radius, point[0] - ws.min_x,
               ws.max_abs_y - abs(point[1]))
