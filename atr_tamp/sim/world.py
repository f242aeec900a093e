"""The PyBullet world: one physics client with the table, the Franka Panda and task objects.

A ``World`` connects once (DIRECT by default, GUI on request) and is reset between
episodes without reconnecting: task objects are removed, the arm returns home and the
random generator is reseeded, so collection stays fast and deterministic under a seed.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet_data

from atr_tamp.sim import layout
from atr_tamp.sim._bullet import pybullet

#: Joint indices of the Panda in ``franka_panda/panda.urdf``.
ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
#: The link between the fingertips; inverse kinematics targets it.
GRASP_LINK = 11
HAND_LINK = 8
#: Half extents of the hand's footprint (link 8) along the gripper's x axis and along its
#: fingers' closing axis, m (its bounding box, the gripper pointing down).
HAND_HALF_EXTENTS = (0.036, 0.106)
#: Arm configuration at rest: above the near table edge, gripper down and open.
HOME_CONFIGURATION = (0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785)
FINGER_OPEN = 0.04
#: Constraint-solver iterations per physics step at 240 Hz. PyBullet's default of 50 costs a
#: quarter more per step than 20, and 20 a quarter more than 10 (instructions counted); at
#: 240 Hz none of them changed a measured scripted success rate (200 episodes per skill at
#: 20 and 10): contacts here are few (a box on a box, a push) and the grasp is a fixed
#: constraint. Other rates keep the iterations per simulated second (``solver_iterations_at``).
SOLVER_ITERATIONS = 10
#: The robot's links that touch what it grasps: the hand and the two fingers.
GRIPPER_LINKS = (HAND_LINK, *FINGER_JOINTS)


def solver_iterations_at(physics_hz: int) -> int:
    """Return the solver iterations per step at ``physics_hz``: 240 Hz's per simulated second.

    A coarser step needs more of them to converge. At 120 Hz with 10, the squeezing fingers
    sank 2-3 mm further into a box than at 240 Hz and the geared pair drifted sideways, so
    a grasp took 0.44 s to come to rest instead of 0.09 (place-onto's episodes); with 20 it
    took 0.09 s, and the scripted rates rose (``docs/benchmarks.md``).
    """
    return max(1, round(SOLVER_ITERATIONS * layout.TUNED_HZ / physics_hz))


@dataclass
class SimObject:
    """A task object in the world: its scene-graph identity and its PyBullet body.

    ``size`` is the object's bounding box (x, y, z) in metres; ``parts`` names link
    indices of interest (e.g. the hook's ``handle`` and ``head``), -1 being the base.
    """

    name: str
    type: str
    size: tuple[float, float, float]
    body: int
    parts: dict[str, int] = field(default_factory=dict)
    properties: dict[str, Any] = field(default_factory=dict)


class World:
    """One PyBullet client holding the table, the robot and the current task's objects."""

    def __init__(self, gui: bool = False, seed: int | None = None,
                 physics_hz: int = layout.PHYSICS_HZ) -> None:
        if int(physics_hz) != physics_hz or physics_hz < 1:
            raise ValueError(f"physics_hz must be a positive whole number, got {physics_hz}")
        self.physics_hz = int(physics_hz)
        self.client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        self.gui = gui
        self.rng = np.random.default_rng(seed)
        self.steps = 0
        self.objects: dict[str, SimObject] = {}
        #: How often the task objects were removed: what refers to one of them is stale
        #: once this changes (PyBullet reuses the ids of removed bodies).
        self.scenes_removed = 0
        # (robot link, body, body link) pairs whose collisions are switched off.
        self._uncollided: set[tuple[int, int, int]] = set()
        p = self.client
        pybullet.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=p)
        pybullet.setGravity(0, 0, layout.GRAVITY, physicsClientId=p)
        pybullet.setTimeStep(1.0 / self.physics_hz, physicsClientId=p)
        # Sorted overlapping pairs: the solver then visits contacts in an order that does
        # not depend on which bodies the world held before, so an episode depends on its
        # seed alone (without it, 12 of 12 pull-with episodes came out differently in a
        # fresh world and in one that had run an episode before).
        pybullet.setPhysicsEngineParameter(numSolverIterations=solver_iterations_at(self.physics_hz),
                                           deterministicOverlappingPairs=1,
                                           physicsClientId=p)
        if gui:
            pybullet.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0, physicsClientId=p)
        self.table = self._create_table()
        # No self-collision: the gripper always points down, so the arm never folds onto
        # itself, and the link-pair checks cost a fifth of every physics step.
        self.robot = pybullet.loadURDF("franka_panda/panda.urdf", [0, 0, 0], useFixedBase=True,
                                       physicsClientId=p)
        for finger in FINGER_JOINTS:
            pybullet.changeDynamics(self.robot, finger, lateralFriction=1.5,
                                    spinningFriction=0.002, physicsClientId=p)
        self._robot_colours = {shape[1]: shape[7] for shape in
                               pybullet.getVisualShapeData(self.robot, physicsClientId=p)}
        self.reset_robot()

    # -- construction --------------------------------------------------------------------
    def _create_table(self) -> int:
        """Add the table as a fixed box whose top surface is the plane z = 0."""
        (x0, x1), (y0, y1) = layout.TABLE_X, layout.TABLE_Y
        half = [(x1 - x0) / 2, (y1 - y0) / 2, layout.TABLE_THICKNESS / 2]
        p = self.client
        shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half,
                                              physicsClientId=p)
        visual = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                            rgbaColor=[0.72, 0.6, 0.45, 1], physicsClientId=p)
        table = pybullet.createMultiBody(0, shape, visual,
                                         [(x0 + x1) / 2, (y0 + y1) / 2, -half[2]],
                                         physicsClientId=p)
        pybullet.changeDynamics(table, -1, lateralFriction=0.6, physicsClientId=p)
        return table

    # -- episodes ------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Remove every task object, send the arm home and reseed the generator."""
        self.remove_objects()
        self.reset_robot()
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def reset_robot(self) -> None:
        """Put the arm at its home configuration with the gripper open, at rest."""
        p = self.client
        for joint, angle in zip(ARM_JOINTS, HOME_CONFIGURATION, strict=True):
            pybullet.resetJointState(self.robot, joint, angle, 0.0, physicsClientId=p)
            pybullet.setJointMotorControl2(self.robot, joint, pybullet.POSITION_CONTROL,
                                           targetPosition=angle, force=240,
                                           physicsClientId=p)
        for finger in FINGER_JOINTS:
            pybullet.resetJointState(self.robot, finger, FINGER_OPEN, 0.0, physicsClientId=p)
            pybullet.setJointMotorControl2(self.robot, finger, pybullet.POSITION_CONTROL,
                                           targetPosition=FINGER_OPEN, force=40,
                                           physicsClientId=p)

    def add_object(self, obj: SimObject) -> SimObject:
        """Register a task object created in this world's client.

        Raises:
            ValueError: if an object of that name is already in the world.
        """
        if obj.name in self.objects:
            raise ValueError(f"the world already holds an object named {obj.name!r}")
        self.objects[obj.name] = obj
        return obj

    def remove_objects(self) -> None:
        """Remove every task object from the simulation.

        Collisions switched off with ``set_robot_collisions`` are switched back on first:
        PyBullet keeps such a pair after the body is gone and applies it to the next body
        that reuses its id.
        """
        for robot_link, body, link in sorted(self._uncollided):
            pybullet.setCollisionFilterPair(self.robot, body, robot_link, link, 1,
                                            physicsClientId=self.client)
        self._uncollided.clear()
        for obj in self.objects.values():
            pybullet.removeBody(obj.body, physicsClientId=self.client)
        self.objects.clear()
        self.scenes_removed += 1

    def set_robot_collisions(self, body: int, robot_links: tuple[int, ...],
                             enable: bool) -> None:
        """Switch collisions between the robot's ``robot_links`` and every link of ``body``."""
        links = range(-1, pybullet.getNumJoints(body, physicsClientId=self.client))
        for robot_link in robot_links:
            for link in links:
                pybullet.setCollisionFilterPair(self.robot, body, robot_link, link,
                                                int(enable), physicsClientId=self.client)
                if enable:
                    self._uncollided.discard((robot_link, body, link))
                else:
                    self._uncollided.add((robot_link, body, link))

    # -- physics -------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps of ``1 / physics_hz`` seconds."""
        for _ in range(n):
            pybullet.stepSimulation(physicsClientId=self.client)
        self.steps += n

    def object_speeds(self) -> dict[str, float]:
        """Return each task object's linear speed plus angular speed times its size."""
        speeds = {}
        for name, obj in self.objects.items():
            linear, angular = pybullet.getBaseVelocity(obj.body, physicsClientId=self.client)
            speeds[name] = float(np.linalg.norm(linear)
                                 + np.linalg.norm(angular) * max(obj.size))
        return speeds

    def steps_in(self, seconds: float) -> int:
        """Return the number of physics steps in ``seconds`` of simulated time (at least 1)."""
        return max(1, round(seconds * self.physics_hz))

    def settle(self, max_seconds: float = 2.0, tolerance: float = 0.01,
               check_seconds: float = 0.05) -> int:
        """Step until every task object moves slower than ``tolerance`` m/s; return steps run.

        Speeds are checked every ``check_seconds`` of simulated time, for at most
        ``max_seconds``.
        """
        max_steps, check_every = self.steps_in(max_seconds), self.steps_in(check_seconds)
        done = 0
        while done < max_steps:
            self.step(check_every)
            done += check_every
            if all(speed < tolerance for speed in self.object_speeds().values()):
                break
        return done

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Return the position and (x, y, z, w) quaternion of a task object's base."""
        position, orientation = pybullet.getBasePositionAndOrientation(
            self.objects[name].body, physicsClientId=self.client)
        return np.asarray(position), np.asarray(orientation)

    def base_frame(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Return the position (3,) and rotation matrix (3, 3) of a task object's base."""
        position, orientation = pybullet.getBasePositionAndOrientation(
            self.objects[name].body, physicsClientId=self.client)
        rotation = np.asarray(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        return np.asarray(position), rotation

    def frame(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Return the world centre (3,) and rotation (3, 3) of an object's bounding box.

        The rotation's columns are the object's x, y, z axes; with the centre and
        ``SimObject.size`` they give the object's oriented bounding box.
        """
        position, rotation = self.base_frame(name)
        offset = np.asarray(self.objects[name].properties.get("bbox_center", (0.0, 0.0, 0.0)))
        return position + rotation @ offset, rotation

    def aabb(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Return the world axis-aligned bounding box (low, high) over all links of an object."""
        obj = self.objects[name]
        lows, highs = [], []
        for link in range(-1, pybullet.getNumJoints(obj.body, physicsClientId=self.client)):
            low, high = pybullet.getAABB(obj.body, link, physicsClientId=self.client)
            lows.append(low)
            highs.append(high)
        return np.min(lows, axis=0), np.max(highs, axis=0)

    @contextmanager
    def robot_hidden(self) -> Iterator[None]:
        """Make the robot invisible to renders inside the block (its visuals transparent)."""
        p = self.client
        colours = self._robot_colours
        for link, colour in colours.items():
            pybullet.changeVisualShape(self.robot, link, rgbaColor=[*colour[:3], 0.0],
                                       physicsClientId=p)
        try:
            yield
        finally:
            for link, colour in colours.items():
                pybullet.changeVisualShape(self.robot, link, rgbaColor=list(colour),
                                           physicsClientId=p)

    # -- lifetime ------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect from the physics server."""
        if self.client is not None and pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)
        self.client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
