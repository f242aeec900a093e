"""What a skill sees of the simulator: narrow handles on the world and the arm.

A skill's primitive, success predicate and scripted policy receive a :class:`SkillWorld`
and (the primitive) an :class:`Arm`, never the PyBullet client or body ids. The world
handle reads the task objects (type, size, frames, bounding boxes, speeds), lets the
physics settle and perceives the scene graph; the arm handle moves the gripper, opens,
closes, grasps and releases.

Frames: :meth:`SkillWorld.frame`, :meth:`SkillWorld.reference_point`, the objects'
sizes and bounding boxes are what a skill positions its action against. A handle built
on perception's estimates (:func:`perceived_view`, and every one the environment and the
closed loop hand a skill) reads them from the segmented point clouds of one camera
image, taken before the skill acts (``atr_tamp.sim.estimation``); objects the camera
does not see are not in it. A handle built without estimates reads the simulator's
truth: the scripted policies (oracles) and the success checks use that one
(:attr:`SkillWorld.truth`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from atr_tamp.scene_graph import SceneGraph
from atr_tamp.sim.control import ControlConfig, Panda
from atr_tamp.sim.estimation import ObjectEstimate, estimate_objects
from atr_tamp.sim.motions import reference_point
from atr_tamp.sim.world import World


@dataclass(frozen=True)
class ObjectInfo:
    """A task object as a skill sees it: its name, type, size and build properties."""

    name: str
    type: str
    """The object's type, e.g. ``"box"``."""
    size: tuple[float, float, float]
    """Its bounding box (x, y, z) in its own frame, m."""
    properties: Mapping[str, Any]
    """What its builder recorded (a rack's ``leg_width``, a container's
    ``wall_thickness``, ...)."""


class SkillWorld:
    """A skill's view of a simulated world (see the module docstring).

    Args:
        world: The world it views; the handle holds it privately.
        estimates: Perception's estimate of each object; None reads the simulator's truth.
    """

    def __init__(self, world: World, estimates: Mapping[str, ObjectEstimate] | None = None
                 ) -> None:
        self._world = world
        self._estimates = None if estimates is None else dict(estimates)
        if estimates is None:
            objects = {name: ObjectInfo(name, obj.type, obj.size,
                                        MappingProxyType(dict(obj.properties)))
                       for name, obj in world.objects.items()}
        else:
            objects = {name: ObjectInfo(name, estimate.type, estimate.size,
                                        MappingProxyType(dict(estimate.properties)))
                       for name, estimate in estimates.items()}
        self.objects: Mapping[str, ObjectInfo] = MappingProxyType(objects)
        """The task objects by name (the table is not one of them); with estimates, only
        those the camera sees, with their estimated sizes."""

    @property
    def perceived(self) -> bool:
        """Return whether this handle reads perception's estimates (not the truth)."""
        return self._estimates is not None

    @property
    def truth(self) -> SkillWorld:
        """Return a handle on the same world that reads the simulator's truth (oracles)."""
        return self if self._estimates is None else SkillWorld(self._world)

    @property
    def steps(self) -> int:
        """Return the physics steps run since the world was created."""
        return self._world.steps

    @property
    def physics_hz(self) -> int:
        """Return the physics steps per simulated second."""
        return self._world.physics_hz

    def frame(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Return the centre (3,) and rotation (3, 3) of an object's bounding box.

        The rotation's columns are the object's x, y, z axes in the world.
        """
        if self._estimates is None:
            return self._world.frame(name)
        estimate = self._estimate(name)
        return estimate.centre.copy(), estimate.rotation.copy()

    def base_frame(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Return the position (3,) and rotation (3, 3) of an object's own frame.

        For most objects it is the bounding box's; a hook's is its handle's centre.
        """
        if self._estimates is None:
            return self._world.base_frame(name)
        estimate = self._estimate(name)
        return estimate.base_position, estimate.rotation.copy()

    def reference_point(self, name: str) -> np.ndarray:
        """Return the point an action offset for ``name`` is relative to.

        The centre of the object's bounding box; for the table, the middle of the
        workspace on the table top (``motions.TABLE_REFERENCE``).
        """
        return reference_point(self, name)

    def aabb(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Return the world axis-aligned bounding box (low, high) of an object."""
        if self._estimates is None:
            return self._world.aabb(name)
        return self._estimate(name).aabb()

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Return the position and (x, y, z, w) quaternion of an object's own frame."""
        if self._estimates is None:
            return self._world.pose(name)
        position, rotation = self.base_frame(name)
        yaw = math.atan2(rotation[1, 0], rotation[0, 0])
        return position, np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])

    def _estimate(self, name: str) -> ObjectEstimate:
        assert self._estimates is not None
        if name not in self._estimates:
            raise KeyError(f"{name!r} is not seen by the camera (seen: "
                           f"{', '.join(sorted(self._estimates)) or 'nothing'})")
        return self._estimates[name]

    def object_speeds(self) -> dict[str, float]:
        """Return each object's linear speed plus angular speed times its size, m/s."""
        return self._world.object_speeds()

    def settle(self, max_seconds: float = 2.0, tolerance: float = 0.01) -> int:
        """Step the physics until every object is slower than ``tolerance``; return steps."""
        return self._world.settle(max_seconds=max_seconds, tolerance=tolerance)

    def perceive(self) -> SceneGraph:
        """Return the scene graph perceived in the current state."""
        from atr_tamp.sim.perception import perceive

        return perceive(self._world)


class Arm:
    """A skill's handle on the Franka Panda (see the module docstring).

    Positions are of the grasp point (between the fingertips), in the world frame, m;
    yaws turn the gripper, pointing down, about the vertical (at 0 the fingers close
    along the world y axis).

    Args:
        panda: The arm it drives; the handle holds it privately.
        world: The skill's view of the arm's world.
    """

    def __init__(self, panda: Panda, world: SkillWorld) -> None:
        self._panda = panda
        self._world = world

    @property
    def config(self) -> ControlConfig:
        """Return the controller's settings (speeds, ``safe_height``, ``wrist_band``)."""
        return self._panda.config

    @property
    def holding(self) -> str | None:
        """Return the name of the held object, or None."""
        return self._panda.holding

    def grasp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the grasp point's position and (x, y, z, w) quaternion."""
        return self._panda.grasp_pose()

    def grasp_yaw(self) -> float:
        """Return the gripper's yaw about the world z axis."""
        return self._panda.grasp_yaw()

    def move_to(self, position: Any, yaw: float | None = 0.0, max_seconds: float | None = None,
                tolerance: float = 0.01, symmetric: bool = True) -> bool:
        """Move the grasp point through free space to ``position`` at ``yaw``; return arrival.

        A long move goes up to ``config.safe_height``, across, then down. ``yaw`` None
        keeps the current yaw; ``symmetric`` lets the gripper end half a turn off ``yaw``
        (the same grasp of a symmetric object) when that spares the wrist.
        """
        return self._panda.move_to(position, yaw, max_seconds, tolerance, symmetric)

    def move_linear(self, position: Any, yaw: float | None = None, speed: float | None = None,
                    max_seconds: float | None = None, tolerance: float = 0.01,
                    symmetric: bool = True) -> bool:
        """Move the grasp point along a straight line at ``speed`` m/s; return arrival.

        The default speed is ``config.linear_speed``; a motion blocked by contact ends
        early and returns False.
        """
        return self._panda.move_linear(position, yaw, speed, max_seconds, tolerance, symmetric)

    def open_gripper(self) -> float:
        """Open the fingers; return the opening, m."""
        return self._panda.open_gripper()

    def close_gripper(self, wait: bool = True) -> float:
        """Close the fingers (``wait=False`` closes them during the next motion)."""
        return self._panda.close_gripper(wait=wait)

    def grasp(self, name: str) -> bool:
        """Close the gripper on object ``name`` and hold it if both fingers squeeze it."""
        return self._panda.grasp(self._world._world.objects[name])

    def release(self) -> float:
        """Let go of the held object and open the gripper; return the opening."""
        return self._panda.release()

    def wrist_middle(self) -> float:
        """Return the middle of the wrist joint's range, rad."""
        return self._panda.wrist_middle()

    def wrist_after(self, position: Any, yaw: float, symmetric: bool = True) -> float:
        """Return the wrist angle a ``move_to(position, yaw)`` would end at, rad."""
        return self._panda.wrist_after(position, yaw, symmetric=symmetric)


def handles(world: World, panda: Panda, view: SkillWorld | None = None
            ) -> tuple[SkillWorld, Arm]:
    """Return a skill's handles on ``world`` and its arm (``view``: the world handle to use)."""
    view = SkillWorld(world) if view is None else view
    return view, Arm(panda, view)


def view_from_clouds(world: World, clouds: Any, scene: SceneGraph) -> SkillWorld:
    """Return the handle of perception's estimates from one image's segmented clouds.

    Args:
        world: The world the clouds were rendered from.
        clouds: ``segmented_point_clouds``'s result (its ``pixel_points``).
        scene: The scene graph perceived at the same time (types, supports).
    """
    types = scene.objects()
    supports = {name: (scene.targets("on", name) or (None,))[0] for name in types}
    return SkillWorld(world, estimate_objects(clouds.pixel_points, types, supports))


def perceived_view(world: World, env_context: Any = None,
                   rng: np.random.Generator | None = None) -> SkillWorld:
    """Return the handle of perception's estimates from one camera image of ``world`` now.

    Args:
        world: The world.
        env_context: Its camera and point noise (``EnvironmentContext()`` when None).
        rng: The generator of the point noise (``world.rng`` when None).
    """
    from atr_tamp.scene_graph import EnvironmentContext
    from atr_tamp.sim.perception import Camera, perceive, segmented_point_clouds

    camera = Camera.from_context(env_context or EnvironmentContext())
    clouds = segmented_point_clouds(world, camera, 1, rng=rng)
    return view_from_clouds(world, clouds, perceive(world))


__all__ = ["Arm", "ObjectInfo", "SkillWorld", "handles", "perceived_view", "view_from_clouds"]
