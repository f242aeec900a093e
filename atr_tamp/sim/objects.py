"""The paper's objects, built procedurally from PyBullet primitive shapes.

Every object is described by its type and its size, the bounding box ``(x, y, z)`` in
metres in the object's own frame (x and y horizontal, z up):

* ``rack``: a top plate of ``x`` by ``y`` on four corner legs; ``z`` is the height of
  the plate's top surface. Fixed (mass 0): the robot never moves it.
* ``container``: an open box, a floor and four walls; ``z`` is the rim height.
* ``hook``: an L of two square bars of width and height ``z``, a handle along x of
  length ``x`` and a head along y of length ``y`` at the handle's +x end.
* ``box``: a grocery box (sugar, yogurt, cream, milk, icecream, pasta).
* ``can``: an upright cylinder of diameter ``x`` (``x == y``) and height ``z``.

Object frames. ``create_object`` takes the *bounding-box centre* as the object's
position. For every type but the hook the PyBullet base frame is that centre; the
hook's base is its handle (so that its base carries the handle's mass), and
``SimObject.properties["bbox_center"]`` holds the bounding-box centre in the base
frame. :func:`bbox_pose` returns the bounding-box frame of any object.

Sizes are task parameters. :data:`SIZE_RANGES` spans sizes wide enough for a prior
to propose infeasible tasks (a box too tall to pass under the rack, a hook too short
to reach beyond the workspace); :func:`default_size` gives real-world sizes.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Sequence

import numpy as np

from atr_tamp.scene_graph import Size
from atr_tamp.sim import layout
from atr_tamp.sim._bullet import pybullet
from atr_tamp.sim.world import SimObject, World
from atr_tamp.vocabulary import OBJECT_TYPES

#: Thickness of the rack's top plate and width of its square legs, metres.
RACK_PLATE_THICKNESS = 0.02
RACK_LEG_WIDTH = 0.02
#: Wall and floor thickness of the container, metres.
CONTAINER_WALL = 0.01
CONTAINER_FLOOR = 0.012

#: The fixed table's size (x, y, z): its top extent and thickness.
TABLE_SIZE: Size = (
    layout.TABLE_X[1] - layout.TABLE_X[0],
    layout.TABLE_Y[1] - layout.TABLE_Y[0],
    layout.TABLE_THICKNESS,
)

#: Size ranges ``(low, high)`` per type, in metres. The table is fixed, so its range
#: is its one size; a can's x and y (its diameter) are drawn together.
SIZE_RANGES: dict[str, tuple[Size, Size]] = {
    "table": (TABLE_SIZE, TABLE_SIZE),
    "rack": ((0.14, 0.24, 0.06), (0.32, 0.50, 0.22)),
    "container": ((0.10, 0.10, 0.03), (0.34, 0.40, 0.14)),
    "hook": ((0.10, 0.05, 0.015), (0.45, 0.24, 0.04)),
    "box": ((0.03, 0.03, 0.03), (0.14, 0.14, 0.22)),
    "can": ((0.03, 0.03, 0.04), (0.10, 0.10, 0.20)),
}

#: Physical bounds ``(low, high)`` on each type's size (x, y, z), metres: what fits on
#: the table and the robot can see and act on. A scene with a size outside them is refused
#: before anything is built (they contain ``SIZE_RANGES``).
SIZE_LIMITS: dict[str, tuple[Size, Size]] = {
    "rack": ((0.08, 0.08, 0.04), (0.80, 1.00, 0.60)),
    "container": ((0.05, 0.05, 0.02), (0.60, 0.60, 0.40)),
    "hook": ((0.05, 0.03, 0.005), (0.80, 0.50, 0.10)),
    "box": ((0.01, 0.01, 0.01), (0.50, 0.50, 0.60)),
    "can": ((0.01, 0.01, 0.01), (0.30, 0.30, 0.50)),
}

#: The paper's named objects: type and real-world default size (x, y, z).
#: Boxes that the shipped problems push under the rack (sugar, milk) are short enough
#: to pass under the default rack's plate (underside at 0.11 m).
KNOWN_OBJECTS: dict[str, tuple[str, Size]] = {
    "sugar": ("box", (0.08, 0.05, 0.10)),
    "yogurt": ("box", (0.06, 0.06, 0.07)),
    "cream": ("box", (0.05, 0.05, 0.08)),
    "milk": ("box", (0.06, 0.06, 0.095)),
    "icecream": ("box", (0.09, 0.07, 0.06)),
    "pasta": ("box", (0.12, 0.05, 0.05)),
    "salt": ("can", (0.05, 0.05, 0.10)),
}

#: Default size per type, for objects whose name is not in :data:`KNOWN_OBJECTS`.
DEFAULT_SIZES: dict[str, Size] = {
    "table": TABLE_SIZE,
    "rack": (0.22, 0.40, 0.13),
    "container": (0.20, 0.25, 0.08),
    "hook": (0.30, 0.15, 0.02),
    "box": (0.06, 0.06, 0.08),
    "can": (0.05, 0.05, 0.10),
}

_COLORS: dict[str, tuple[float, float, float, float]] = {
    "sugar": (0.95, 0.85, 0.35, 1.0),
    "yogurt": (0.55, 0.75, 0.95, 1.0),
    "cream": (0.95, 0.6, 0.7, 1.0),
    "milk": (0.95, 0.95, 0.92, 1.0),
    "icecream": (0.55, 0.35, 0.25, 1.0),
    "pasta": (0.95, 0.55, 0.15, 1.0),
    "salt": (0.2, 0.35, 0.85, 1.0),
    "rack": (0.45, 0.3, 0.15, 1.0),
    "container": (0.3, 0.65, 0.35, 1.0),
    "hook": (0.55, 0.55, 0.6, 1.0),
    "box": (0.8, 0.4, 0.4, 1.0),
    "can": (0.4, 0.4, 0.8, 1.0),
}

# Grocery boxes weigh 0.1-0.4 kg; an average packed density gives that range.
_BOX_DENSITY = 400.0
_MASS_RANGE = (0.1, 0.4)
_CONTAINER_MASS = 0.3
_HOOK_MASS_PER_METRE = 0.45
_FRICTION = {"box": 0.6, "can": 0.6, "container": 0.5, "hook": 0.5, "rack": 0.6}
_BASE_NAME = re.compile(r"[a-z]+")


def _known_name(name: str | None) -> str | None:
    """Return the known product a name refers to (``"sugar_2"`` -> ``"sugar"``), if any."""
    if name is None:
        return None
    match = _BASE_NAME.match(name)
    if match and match.group(0) in KNOWN_OBJECTS:
        return match.group(0)
    return None


def _check_type(type_: str) -> None:
    if type_ not in OBJECT_TYPES:
        raise ValueError(f"unknown object type {type_!r}; known types: {', '.join(OBJECT_TYPES)}")


def default_size(type: str, name: str | None = None) -> Size:
    """Return the real-world size of an object of ``type`` (and, for products, ``name``).

    A name that starts with a known product (``sugar``, ``salt_2``, ...) of the same type
    gets that product's size; any other name gets the type's default.

    Raises:
        ValueError: If the type is unknown.
    """
    _check_type(type)
    product = _known_name(name)
    if product is not None and KNOWN_OBJECTS[product][0] == type:
        return KNOWN_OBJECTS[product][1]
    return DEFAULT_SIZES[type]


def sample_size(type: str, rng: np.random.Generator) -> Size:
    """Draw a size uniformly from ``SIZE_RANGES[type]``, rounded to millimetres.

    A can's diameter is drawn once, so its x and y are equal.

    Raises:
        ValueError: If the type is unknown.
    """
    _check_type(type)
    low, span = _size_bounds(type)
    # What ``rng.uniform(low, high)`` computes (the same numbers), without its checks:
    # those took three quarters of a draw's time.
    values = np.round(low + span * rng.random(3), 3)
    if type == "can":
        values[1] = values[0]
    return (float(values[0]), float(values[1]), float(values[2]))


@functools.cache
def _size_bounds(type_: str) -> tuple[np.ndarray, np.ndarray]:
    """Return a type's smallest size and the span to its largest (read-only arrays)."""
    low, high = (np.asarray(bound, dtype=float) for bound in SIZE_RANGES[type_])
    span = high - low
    low.flags.writeable = span.flags.writeable = False
    return low, span


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def bbox_pose(world: World, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Return the world centre (3,) and rotation (3, 3) of an object's bounding box.

    The rotation's columns are the object's x, y, z axes; with the centre and
    ``SimObject.size`` they give the object's oriented bounding box (``World.frame``;
    ``world`` may be a skill's view of the world as well).
    """
    return world.frame(name)


def footprint_excess(world: World, name: str, points: np.ndarray) -> np.ndarray:
    """Return how far table points lie outside an upright object's footprint, per axis.

    Args:
        world: the world holding the object.
        name: the object.
        points: table points (N, 2), or (N, 3) whose height is ignored, or one point.

    Returns:
        (N, 2): along the object's x and y axes, the distance of each point beyond the
        footprint's edge (negative inside), so that a point lies in the footprint grown by
        ``margin`` when both entries are at most ``margin``.
    """
    centre, rotation = bbox_pose(world, name)
    local = (np.atleast_2d(points)[:, :2] - centre[:2]) @ rotation[:2, :2]
    return np.abs(local) - np.asarray(world.objects[name].size[:2]) / 2


def footprint_distance(world: World, name: str, a: np.ndarray, b: np.ndarray) -> float:
    """Return the least horizontal distance from the segment a-b to an object's footprint."""
    points = np.linspace(np.asarray(a[:2]), np.asarray(b[:2]), 25)
    excess = footprint_excess(world, name, points)
    return float(np.min(np.linalg.norm(np.maximum(excess, 0.0), axis=1)))


def set_bbox_pose(world: World, name: str, center: Sequence[float], yaw: float) -> None:
    """Move an object, at rest, so that its bounding box is upright at ``center`` with ``yaw``."""
    obj = world.objects[name]
    quaternion = _yaw_quaternion(yaw)
    rotation = np.asarray(pybullet.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
    offset = np.asarray(obj.properties.get("bbox_center", (0.0, 0.0, 0.0)))
    base = np.asarray(center, dtype=float) - rotation @ offset
    pybullet.resetBasePositionAndOrientation(obj.body, base.tolist(), quaternion,
                                             physicsClientId=world.client)
    pybullet.resetBaseVelocity(obj.body, [0, 0, 0], [0, 0, 0], physicsClientId=world.client)


# ------------------------------------------------------------------------ builders


def derived_properties(type: str, size: Sequence[float]) -> dict[str, object]:
    """Return what an object's builder derives from its type and size alone.

    A rack's ``plate_thickness``, ``leg_width`` and ``underside``; a container's
    ``wall_thickness``, ``floor_thickness`` and ``interior``; a hook's
    ``handle_length``, ``head_length``, ``thickness`` and ``bbox_center`` (the bounding
    box's centre in the hook's base frame, its handle's centre); a can's ``radius``.
    The builders use these, and perception derives the same from an estimated size.
    """
    x, y, z = (float(v) for v in size)
    if type == "rack":
        thickness = min(RACK_PLATE_THICKNESS, z / 3.0)
        return {"plate_thickness": thickness, "leg_width": min(RACK_LEG_WIDTH, x / 4.0, y / 4.0),
                "underside": z - thickness}
    if type == "container":
        wall = min(CONTAINER_WALL, x / 6.0, y / 6.0)
        return {"wall_thickness": wall, "floor_thickness": min(CONTAINER_FLOOR, z / 3.0),
                "interior": (x - 2 * wall, y - 2 * wall)}
    if type == "hook":
        return {"handle_length": x, "head_length": y, "thickness": z,
                "bbox_center": (0.0, y / 2 - z / 2, 0.0)}
    if type == "can":
        return {"radius": x / 2}
    return {}


def _compound(
    world: World,
    half_extents: list[list[float]],
    positions: list[list[float]],
    color: Sequence[float],
) -> tuple[int, int]:
    """Return a compound collision shape and matching visual shape of boxes."""
    p = world.client
    count = len(half_extents)
    collision = pybullet.createCollisionShapeArray(
        [pybullet.GEOM_BOX] * count, halfExtents=half_extents,
        collisionFramePositions=positions, physicsClientId=p)
    visual = pybullet.createVisualShapeArray(
        [pybullet.GEOM_BOX] * count, halfExtents=half_extents,
        visualFramePositions=positions, rgbaColors=[list(color)] * count, physicsClientId=p)
    return collision, visual


def _build_rack(world: World, size: Size, color: Sequence[float]) -> tuple[int, dict, dict]:
    x, y, z = size
    properties = derived_properties("rack", size)
    thickness, leg = properties["plate_thickness"], properties["leg_width"]
    leg_height = properties["underside"]
    halves = [[x / 2, y / 2, thickness / 2]]
    positions = [[0.0, 0.0, z / 2 - thickness / 2]]
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            halves.append([leg / 2, leg / 2, leg_height / 2])
            positions.append([sx * (x / 2 - leg / 2), sy * (y / 2 - leg / 2),
                              -z / 2 + leg_height / 2])
    collision, visual = _compound(world, halves, positions, color)
    body = pybullet.createMultiBody(0.0, collision, visual, physicsClientId=world.client)
    return body, {"plate": -1}, properties


def _build_container(world: World, size: Size, color: Sequence[float]) -> tuple[int, dict, dict]:
    x, y, z = size
    properties = derived_properties("container", size)
    wall, floor = properties["wall_thickness"], properties["floor_thickness"]
    wall_height = z - floor
    wall_z = -z / 2 + floor + wall_height / 2
    halves = [
        [x / 2, y / 2, floor / 2],
        [wall / 2, y / 2, wall_height / 2],
        [wall / 2, y / 2, wall_height / 2],
        [x / 2 - wall, wall / 2, wall_height / 2],
        [x / 2 - wall, wall / 2, wall_height / 2],
    ]
    positions = [
        [0.0, 0.0, -z / 2 + floor / 2],
        [-(x / 2 - wall / 2), 0.0, wall_z],
        [x / 2 - wall / 2, 0.0, wall_z],
        [0.0, -(y / 2 - wall / 2), wall_z],
        [0.0, y / 2 - wall / 2, wall_z],
    ]
    collision, visual = _compound(world, halves, positions, color)
    body = pybullet.createMultiBody(_CONTAINER_MASS, collision, visual,
                                    physicsClientId=world.client)
    return body, {"body": -1}, properties


def _build_hook(world: World, size: Size, color: Sequence[float]) -> tuple[int, dict, dict]:
    handle_length, head_length, thickness = size
    p = world.client
    handle_half = [handle_length / 2, thickness / 2, thickness / 2]
    head_half = [thickness / 2, (head_length - thickness) / 2, thickness / 2]
    handle_shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=handle_half,
                                                 physicsClientId=p)
    handle_visual = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=handle_half,
                                               rgbaColor=list(color), physicsClientId=p)
    head_shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=head_half,
                                               physicsClientId=p)
    head_visual = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=head_half,
                                             rgbaColor=list(color), physicsClientId=p)
    total = _HOOK_MASS_PER_METRE * (handle_length + head_length)
    total = float(np.clip(total, 0.08, 0.4))
    head_mass = total * head_length / (handle_length + head_length)
    # The base is the handle, centred on its own axis; the head hangs off its +x end
    # towards +y, so the L's bounding box is centred at (0, head/2 - t/2, 0).
    body = pybullet.createMultiBody(
        total - head_mass, handle_shape, handle_visual,
        linkMasses=[head_mass],
        linkCollisionShapeIndices=[head_shape],
        linkVisualShapeIndices=[head_visual],
        linkPositions=[[handle_length / 2 - thickness / 2, head_length / 2, 0.0]],
        linkOrientations=[[0, 0, 0, 1]],
        linkInertialFramePositions=[[0, 0, 0]],
        linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0],
        linkJointTypes=[pybullet.JOINT_FIXED],
        linkJointAxis=[[0, 0, 1]],
        physicsClientId=p)
    return body, {"handle": -1, "head": 0}, derived_properties("hook", size)


def _build_box(world: World, size: Size, color: Sequence[float]) -> tuple[int, dict, dict]:
    half = [size[0] / 2, size[1] / 2, size[2] / 2]
    p = world.client
    shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half, physicsClientId=p)
    visual = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                        rgbaColor=list(color), physicsClientId=p)
    mass = float(np.clip(_BOX_DENSITY * size[0] * size[1] * size[2], *_MASS_RANGE))
    body = pybullet.createMultiBody(mass, shape, visual, physicsClientId=p)
    return body, {"body": -1}, {"mass": mass}


def _build_can(world: World, size: Size, color: Sequence[float]) -> tuple[int, dict, dict]:
    radius, height = size[0] / 2, size[2]
    p = world.client
    shape = pybullet.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius, height=height,
                                          physicsClientId=p)
    visual = pybullet.createVisualShape(pybullet.GEOM_CYLINDER, radius=radius, length=height,
                                        rgbaColor=list(color), physicsClientId=p)
    mass = float(np.clip(_BOX_DENSITY * math.pi * radius**2 * height, *_MASS_RANGE))
    body = pybullet.createMultiBody(mass, shape, visual, physicsClientId=p)
    return body, {"body": -1}, {"mass": mass, **derived_properties("can", size)}


_BUILDERS = {
    "rack": _build_rack,
    "container": _build_container,
    "hook": _build_hook,
    "box": _build_box,
    "can": _build_can,
}


def create_object(
    world: World,
    name: str,
    type: str,
    size: Sequence[float] | None,
    position: Sequence[float],
    yaw: float = 0.0,
    color: Sequence[float] | None = None,
) -> SimObject:
    """Build an object in ``world.client``, register it with the world and return it.

    Args:
        world: The world to add the object to.
        name: The object's scene-graph name, unique in the world.
        type: One of ``rack``, ``container``, ``hook``, ``box``, ``can`` (the table is
            the world's own body).
        size: Bounding box ``(x, y, z)`` in metres; ``None`` means
            :func:`default_size`. A can's x and y must be equal.
        position: World position of the bounding-box centre.
        yaw: Rotation about the world z axis, radians.
        color: RGBA in 0..1; ``None`` picks the product's or the type's colour.

    Raises:
        ValueError: If the type is not buildable, the size is not three positive
            lengths, a can is not round, a hook is thicker than its handle or head is
            long, or the name is taken.
    """
    if type not in _BUILDERS:
        raise ValueError(
            f"cannot build object {name!r} of type {type!r}; buildable types: "
            f"{', '.join(_BUILDERS)} (the table is part of the world)")
    if name in world.objects:
        raise ValueError(f"the world already holds an object named {name!r}")
    if size is None:
        size = default_size(type, name)
    values = tuple(float(v) for v in size)
    if len(values) != 3 or not all(math.isfinite(v) and v > 0 for v in values):
        raise ValueError(f"object {name!r} needs three positive lengths (x, y, z), got {size!r}")
    if type == "can" and abs(values[0] - values[1]) > 1e-6:
        raise ValueError(f"can {name!r} is round: its x and y must be equal, got {values!r}")
    if type == "hook" and values[2] >= min(values[0], values[1]):
        raise ValueError(f"hook {name!r} needs a thickness z below its handle and head lengths "
                         f"x and y, got {values!r}")
    if color is None:
        color = _COLORS.get(_known_name(name) or "", _COLORS[type])
    body, parts, properties = _BUILDERS[type](world, values, color)
    friction = _FRICTION[type]
    for link in range(-1, pybullet.getNumJoints(body, physicsClientId=world.client)):
        pybullet.changeDynamics(body, link, lateralFriction=friction, spinningFriction=0.001,
                                rollingFriction=0.0005 if type == "can" else 0.0,
                                restitution=0.0, physicsClientId=world.client)
    obj = SimObject(name=name, type=type, size=(values[0], values[1], values[2]), body=body,
                    parts=parts, properties=properties)
    world.add_object(obj)
    set_bbox_pose(world, name, position, yaw)
    return obj
