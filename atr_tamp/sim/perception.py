"""Perception: read the scene graph and segmented point clouds off the simulated world.

Geometric classifiers, one per predicate of the vocabulary, read PyBullet poses,
bounding boxes and closest-point distances. Object names are those of
``world.objects``; ``"table"`` names the world's fixed table.

* ``on(a, b)``: ``a`` rests on a support surface of ``b``: ``a``'s bottom (lowest point
  of its world AABB) lies within :data:`ON_TOLERANCE` of the surface height, ``a``'s
  bounding-box centre lies over the surface, and ``a`` touches ``b`` (closest distance
  at most :data:`CONTACT_DISTANCE`). The surfaces are the table's top (z = 0), the
  top of ``b``'s AABB for every other type (the rack's plate, a box's lid, the
  container's rim), and, for a container, its floor (``a``'s centre over the
  interior): an object inside the container is ``on`` it.
* ``under(a, rack)``: ``a`` is a movable object standing on the table whose top is
  below the plate's underside (within :data:`UNDER_TOLERANCE`) and whose
  bounding-box centre lies within the plate's footprint. Standing on the table is
  part of the definition so that the contents of a container pushed under the rack
  are in the container, not under the rack, as the domain's ``push-under`` says.
* ``nextto(a, b)``: ``a`` and ``b`` both stand on the table (a rack always does),
  neither is ``under`` a rack, and the closest distance between their shapes is at
  most :data:`NEXTTO_DISTANCE`. The classifier is symmetric: a scene read by
  :func:`perceive` holds ``(nextto a b)`` and ``(nextto b a)`` together.
* ``inworkspace(a)``: ``a`` is movable, still on the table top (see
  :func:`off_table`) and its bounding-box centre lies in ``layout.WORKSPACE``;
  ``beyondworkspace(a)``: ``a`` is movable and not in the workspace, so that every
  movable object has exactly one workspace fact. An object that fell off the table is
  beyond the workspace, whatever lies under it: the arm cannot reach below the top.

:func:`perceive` assembles these into a :class:`SceneGraph`; when an object rests on
several supports it keeps the one whose surface is nearest its bottom, so every
object is ``on`` at most one object; "standing on the table" above means that this
one support is the table. :func:`scene_mismatches` compares a requested
scene with a perceived one; see its docstring for exactly what it compares.

The simulated depth camera renders with PyBullet's TinyRenderer, back-projects depth
to points in the world frame (the robot's base frame) and splits them by the
segmentation mask. It does not see the robot: the Panda's meshes are most of
TinyRenderer's work (57 ms of a 128 x 128 frame, 6 ms without them, measured), the
segmented clouds drop the robot's pixels anyway, and observations are taken with the
arm at home, where it hid no object pixel in 24 scenes of three skills (measured).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from atr_tamp.scene_graph import EnvironmentContext, SceneGraph
from atr_tamp.sim import layout
from atr_tamp.sim._bullet import pybullet
from atr_tamp.sim.objects import TABLE_SIZE, bbox_pose
from atr_tamp.sim.world import World
from atr_tamp.vocabulary import FIXED_TYPES, MOVABLE_TYPES

#: Largest vertical gap between an object's bottom and a surface it rests on, metres.
ON_TOLERANCE = 0.008
#: Largest distance between two shapes that still counts as touching, metres.
CONTACT_DISTANCE = 0.004
#: How far an object's top may reach above a rack's underside and still be under it.
UNDER_TOLERANCE = 0.002
#: Largest distance between two shapes standing next to each other, metres.
NEXTTO_DISTANCE = 0.05
#: Margin by which a centre may lie outside a support's footprint, metres.
_FOOTPRINT_MARGIN = 0.005
#: An object whose lowest point is this far below the table top has fallen off, m.
FALL_DEPTH = 0.02

TABLE = "table"


# --------------------------------------------------------------------- geometry


def _body(world: World, name: str) -> int:
    return world.table if name == TABLE else world.objects[name].body


def _aabb(world: World, name: str) -> tuple[np.ndarray, np.ndarray]:
    if name == TABLE:
        (x0, x1), (y0, y1) = layout.TABLE_X, layout.TABLE_Y
        return np.array([x0, y0, -layout.TABLE_THICKNESS]), np.array([x1, y1, 0.0])
    return world.aabb(name)


def distance(world: World, a: str, b: str, limit: float = 0.3) -> float:
    """Return the closest distance between the shapes of ``a`` and ``b`` (``inf`` past ``limit``).

    Negative values are penetration depths.
    """
    points = pybullet.getClosestPoints(_body(world, a), _body(world, b), limit,
                                       physicsClientId=world.client)
    return min((point[8] for point in points), default=math.inf)


def _local(world: World, frame: str, point: np.ndarray) -> np.ndarray:
    """Return ``point`` in the bounding-box frame of object ``frame``."""
    center, rotation = bbox_pose(world, frame)
    return rotation.T @ (np.asarray(point, dtype=float) - center)


def _over_footprint(local: np.ndarray, half_x: float, half_y: float, margin: float) -> bool:
    return abs(local[0]) <= half_x + margin and abs(local[1]) <= half_y + margin


def _on_gap(world: World, a: str, b: str) -> float | None:
    """Return the gap between ``a``'s bottom and the ``b`` surface it rests on, or ``None``."""
    if a == b or a == TABLE or a not in world.objects:
        return None
    low_a, _ = _aabb(world, a)
    center_a, _ = bbox_pose(world, a)
    if b == TABLE:
        (x0, x1), (y0, y1) = layout.TABLE_X, layout.TABLE_Y
        if not (x0 <= center_a[0] <= x1 and y0 <= center_a[1] <= y1):
            return None
        if abs(low_a[2]) > ON_TOLERANCE or distance(world, a, b, CONTACT_DISTANCE) > \
                CONTACT_DISTANCE:
            return None
        return abs(float(low_a[2]))
    support = world.objects[b]
    if distance(world, a, b, CONTACT_DISTANCE) > CONTACT_DISTANCE:
        return None
    _, high_b = _aabb(world, b)
    local = _local(world, b, center_a)
    half_x, half_y, half_z = (s / 2 for s in support.size)
    gaps = []
    if (abs(low_a[2] - high_b[2]) <= ON_TOLERANCE and center_a[2] > high_b[2]
            and _over_footprint(local, half_x, half_y, _FOOTPRINT_MARGIN)):
        gaps.append(abs(float(low_a[2] - high_b[2])))
    if support.type == "container":
        inner_x, inner_y = support.properties["interior"]
        center_b, rotation = bbox_pose(world, b)
        floor = center_b + rotation @ np.array(
            [0.0, 0.0, -half_z + support.properties["floor_thickness"]])
        if (abs(low_a[2] - floor[2]) <= ON_TOLERANCE and center_a[2] > floor[2]
                and _over_footprint(local, inner_x / 2, inner_y / 2, 0.0)):
            gaps.append(abs(float(low_a[2] - floor[2])))
    return min(gaps) if gaps else None


# ------------------------------------------------------------------- classifiers


def on(world: World, a: str, b: str) -> bool:
    """Return whether ``a`` rests on (or, for a container, in) ``b``; see the module notes."""
    return _on_gap(world, a, b) is not None


def under(world: World, a: str, rack: str) -> bool:
    """Return whether ``a`` stands on the table below the plate of ``rack``."""
    if a == rack or a not in world.objects or rack not in world.objects:
        return False
    plate = world.objects[rack]
    if plate.type != "rack" or world.objects[a].type not in MOVABLE_TYPES:
        return False
    _, high_a = _aabb(world, a)
    _, high_rack = _aabb(world, rack)
    underside = high_rack[2] - plate.properties["plate_thickness"]
    if high_a[2] > underside + UNDER_TOLERANCE:
        return False
    local = _local(world, rack, bbox_pose(world, a)[0])
    if not _over_footprint(local, plate.size[0] / 2, plate.size[1] / 2, 0.0):
        return False
    return support_of(world, a) == TABLE


def _under_any(world: World, a: str) -> bool:
    return any(obj.type == "rack" and under(world, a, rack)
               for rack, obj in world.objects.items())


def nextto(world: World, a: str, b: str) -> bool:
    """Return whether ``a`` and ``b`` stand on the table within ``NEXTTO_DISTANCE`` (symmetric)."""
    if a == b or TABLE in (a, b) or a not in world.objects or b not in world.objects:
        return False
    for name in (a, b):
        if support_of(world, name) != TABLE or _under_any(world, name):
            return False
    return distance(world, a, b, NEXTTO_DISTANCE) <= NEXTTO_DISTANCE


def off_table(world: World, a: str) -> bool:
    """Return whether object ``a`` left the table top: it fell off or was flung.

    Its lowest point lies more than ``FALL_DEPTH`` below the top, or its bounding-box
    centre is no longer over the table.
    """
    low, high = world.aabb(a)
    centre = (low + high) / 2
    (x0, x1), (y0, y1) = layout.TABLE_X, layout.TABLE_Y
    return bool(low[2] < -FALL_DEPTH or not (x0 <= centre[0] <= x1 and y0 <= centre[1] <= y1))


def inworkspace(world: World, a: str) -> bool:
    """Return whether movable ``a`` is on the table top with its centre in the workspace."""
    if a not in world.objects or world.objects[a].type not in MOVABLE_TYPES:
        return False
    center, _ = bbox_pose(world, a)
    return (layout.WORKSPACE.contains(float(center[0]), float(center[1]))
            and not off_table(world, a))


def beyondworkspace(world: World, a: str) -> bool:
    """Return whether movable ``a`` lies outside the workspace."""
    if a not in world.objects or world.objects[a].type not in MOVABLE_TYPES:
        return False
    return not inworkspace(world, a)


def support_of(world: World, a: str) -> str | None:
    """Return the one object ``a`` is perceived ``on`` (the nearest surface below), or ``None``."""
    candidates = []
    for b in [TABLE, *world.objects]:
        gap = _on_gap(world, a, b)
        if gap is not None:
            candidates.append((gap, b))
    return min(candidates)[1] if candidates else None


def perceive(world: World) -> SceneGraph:
    """Return the scene graph of the current simulated state.

    Nodes: the table (named ``"table"``, with its size) and every task object with its
    type and size; movable objects carry their workspace fact, fixed ones none.
    Edges: each object's one ``on`` support (see :func:`support_of`), ``under`` for
    every rack an object is under, and ``nextto`` in both directions for every pair
    that stands next to each other.
    """
    graph = SceneGraph()
    graph.add_object(TABLE, "table", TABLE_SIZE)
    names = list(world.objects)
    for name in names:
        obj = world.objects[name]
        workspace = None
        if obj.type not in FIXED_TYPES:
            workspace = "inworkspace" if inworkspace(world, name) else "beyondworkspace"
        graph.add_object(name, obj.type, obj.size, workspace)
    standing = {}
    for name in names:
        support = support_of(world, name)
        if support is not None:
            graph.add_relation("on", name, support)
        standing[name] = support == TABLE
    racks = [name for name in names if world.objects[name].type == "rack"]
    stored = set()
    for name in names:
        for rack in racks:
            if under(world, name, rack):
                graph.add_relation("under", name, rack)
                stored.add(name)
    table_level = [name for name in names if standing[name] and name not in stored]
    for index, a in enumerate(table_level):
        for b in table_level[index + 1:]:
            if distance(world, a, b, NEXTTO_DISTANCE) <= NEXTTO_DISTANCE:
                graph.add_relation("nextto", a, b)
                graph.add_relation("nextto", b, a)
    return graph


def scene_mismatches(requested: SceneGraph, perceived: SceneGraph,
                     size_tolerance: float = 1e-6) -> list[str]:
    """Return how ``perceived`` fails to realise ``requested``; empty when it does.

    The comparison, which generation uses to accept a scene:

    * both scenes have the same object names with the same types;
    * every size ``requested`` states equals the perceived size (within
      ``size_tolerance``); unknown requested sizes are not compared;
    * every workspace fact ``requested`` states is perceived; objects without one
      may be in or beyond the workspace;
    * the ``on`` atoms are exactly equal, and so are the ``under`` atoms;
    * the perceived ``nextto`` atoms equal the requested ones closed under symmetry
      (``(nextto a b)`` requested means both directions are perceived, and no pair
      that was not requested stands next to each other).
    """
    problems: list[str] = []
    want, got = requested.objects(), perceived.objects()
    for name in sorted(set(want) - set(got)):
        problems.append(f"{name} ({want[name]}) is not in the perceived scene")
    for name in sorted(set(got) - set(want)):
        problems.append(f"{name} ({got[name]}) was perceived but not requested")
    for name in sorted(set(want) & set(got)):
        if want[name] != got[name]:
            problems.append(f"{name} is a {got[name]}, not a {want[name]}")
            continue
        size, seen = requested.size(name), perceived.size(name)
        if size is not None and (seen is None or max(
                abs(u - v) for u, v in zip(size, seen, strict=True)) > size_tolerance):
            problems.append(f"{name} has size {seen}, not {size}")
        fact = requested.workspace(name)
        if fact is not None and perceived.workspace(name) != fact:
            problems.append(f"{name} is {perceived.workspace(name)}, not {fact}")
    for relation in ("on", "under"):
        wanted, seen = requested.relations(relation), perceived.relations(relation)
        problems.extend(f"({' '.join(atom)}) requested but not perceived"
                        for atom in sorted(wanted - seen))
        problems.extend(f"({' '.join(atom)}) perceived but not requested"
                        for atom in sorted(seen - wanted))
    wanted = requested.relations("nextto")
    wanted = wanted | {(r, b, a) for r, a, b in wanted}
    seen = perceived.relations("nextto")
    problems.extend(f"({' '.join(atom)}) requested but not perceived"
                    for atom in sorted(wanted - seen))
    problems.extend(f"({' '.join(atom)}) perceived but not requested"
                    for atom in sorted(seen - wanted))
    return problems


# ------------------------------------------------------------------------ camera


@dataclass(frozen=True)
class CameraImage:
    """One rendered frame: world points per pixel and the segmentation mask."""

    points: np.ndarray
    """(height, width, 3) world-frame point of each pixel (far-plane points on background)."""
    mask: np.ndarray
    """(height, width) PyBullet body id of each pixel, -1 for background."""


@dataclass(frozen=True)
class Camera:
    """A simulated depth camera looking from ``position`` at ``target`` (world frame)."""

    position: tuple[float, float, float] = layout.DEFAULT_CAMERA_POSITION
    """Camera centre, metres."""
    target: tuple[float, float, float] = layout.DEFAULT_CAMERA_TARGET
    """Point the optical axis passes through, metres."""
    point_noise: float = 0.0
    """Standard deviation of the Gaussian noise added to each point, metres."""
    width: int = 128
    """Image width, pixels."""
    height: int = 128
    """Image height, pixels."""
    fov: float = 60.0
    """Vertical field of view, degrees."""
    near: float = 0.1
    """Near clipping plane, metres."""
    far: float = 4.0
    """Far clipping plane, metres."""

    @classmethod
    def from_context(cls, context: EnvironmentContext, **options: Any) -> Camera:
        """Return the camera of an environment context; ``options`` set the other fields."""
        return cls(position=context.camera_position, target=context.camera_target,
                   point_noise=context.point_noise, **options)

    def view_matrix(self) -> tuple[float, ...]:
        """Return PyBullet's column-major view matrix."""
        direction = np.subtract(self.target, self.position)
        direction = direction / np.linalg.norm(direction)
        # Looking straight down (or up), the usual up vector is degenerate.
        up = (1.0, 0.0, 0.0) if abs(direction[2]) > 0.999 else (0.0, 0.0, 1.0)
        return pybullet.computeViewMatrix(self.position, self.target, up)

    def projection_matrix(self) -> tuple[float, ...]:
        """Return PyBullet's column-major projection matrix."""
        return pybullet.computeProjectionMatrixFOV(self.fov, self.width / self.height,
                                                   self.near, self.far)

    def render(self, world: World) -> CameraImage:
        """Render the world and back-project every pixel's depth to a world point."""
        view, projection = self.view_matrix(), self.projection_matrix()
        with world.robot_hidden():
            _, _, _, depth, mask = pybullet.getCameraImage(
                self.width, self.height, view, projection,
                renderer=pybullet.ER_TINY_RENDERER, physicsClientId=world.client)
        depth = np.asarray(depth, dtype=np.float64).reshape(self.height, self.width)
        mask = np.asarray(mask, dtype=np.int64).reshape(self.height, self.width)
        # TinyRenderer's pixel (row r, column c) samples the scene at NDC
        # (2c / W - 1, 1 - 2 (r + 1) / H): with pixel centres (+0.5) instead, every point
        # came out half a pixel off, 5.5 mm to the side and 3.9 mm high on a box 1 m
        # from the camera (measured against the boxes' true poses: now 0.0 and 0.0 mm).
        columns = np.arange(self.width) / self.width * 2.0 - 1.0
        rows = 1.0 - (np.arange(self.height) + 1.0) / self.height * 2.0
        x_ndc, y_ndc = np.meshgrid(columns, rows)
        ndc = np.stack([x_ndc, y_ndc, 2.0 * depth - 1.0, np.ones_like(depth)], axis=-1)
        # PyBullet's matrices are column-major: reshape in Fortran order.
        clip_to_world = np.linalg.inv(np.asarray(projection).reshape(4, 4, order="F")
                                      @ np.asarray(view).reshape(4, 4, order="F"))
        homogeneous = ndc.reshape(-1, 4) @ clip_to_world.T
        points = homogeneous[:, :3] / homogeneous[:, 3:4]
        return CameraImage(points=points.reshape(self.height, self.width, 3), mask=mask)


class PointClouds(dict[str, np.ndarray]):
    """Segmented point clouds by object name, each of shape ``(points_per_object, 3)``.

    ``visible[name]`` is ``False`` for an object the camera does not see; its cloud is
    all zeros. ``pixels[name]`` is the number of pixels the object covers, and
    ``pixel_points[name]`` (task objects only) are the points of all of them, with the
    same noise: what perception estimates an object's box from.
    """

    def __init__(self) -> None:
        super().__init__()
        self.visible: dict[str, bool] = {}
        self.pixels: dict[str, int] = {}
        self.pixel_points: dict[str, np.ndarray] = {}


def segmented_point_clouds(
    world: World,
    camera: Camera,
    points_per_object: int = 256,
    rng: np.random.Generator | None = None,
) -> PointClouds:
    """Return a fixed-size, world-frame point cloud for the table and every task object.

    Each object's pixels are resampled to ``points_per_object`` points (without
    replacement when it covers enough pixels, with replacement otherwise), then each
    point gets independent Gaussian noise of standard deviation
    ``camera.point_noise``. An object the camera cannot see gets an all-zero cloud and
    ``visible[name] = False`` in the returned :class:`PointClouds`.

    Args:
        world: The world to render.
        camera: The camera, e.g. ``Camera.from_context(env_context)``.
        points_per_object: Points in every cloud.
        rng: Generator for resampling and noise; ``None`` uses ``world.rng``.

    Raises:
        ValueError: If ``points_per_object`` is not positive.
    """
    if points_per_object < 1:
        raise ValueError(f"points_per_object must be positive, got {points_per_object}")
    rng = world.rng if rng is None else rng
    image = camera.render(world)
    clouds = PointClouds()
    for name in [TABLE, *world.objects]:
        points = image.points[image.mask == _body(world, name)]
        clouds.pixels[name] = len(points)
        clouds.visible[name] = len(points) > 0
        if name != TABLE:
            clouds.pixel_points[name] = points
        if len(points) == 0:
            clouds[name] = np.zeros((points_per_object, 3))
            continue
        clouds[name] = points[rng.choice(len(points), points_per_object,
                                         replace=len(points) < points_per_object)]
    # Noise is drawn after every choice of points, so that under one seed the noise
    # level changes the points' positions and not which pixels they come from; the
    # pixels' own noise after the clouds', so that the clouds are as they were.
    if camera.point_noise > 0.0:
        for name, points in clouds.items():
            if clouds.visible[name]:
                clouds[name] = points + rng.normal(0.0, camera.point_noise, points.shape)
        for name, points in clouds.pixel_points.items():
            if len(points):
                clouds.pixel_points[name] = points + rng.normal(0.0, camera.point_noise,
                                                                points.shape)
    return clouds
