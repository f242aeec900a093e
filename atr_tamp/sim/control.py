"""The Panda under control: Cartesian motions of the grasp point and a verified grasp.

Every motion is closed-loop joint position control at ``layout.CONTROL_HZ`` (or the world's
physics rate, when that is lower): a reference for
the grasp point moves along a straight line (or a short polyline) with a trapezoidal speed
profile, inverse kinematics turns it into joint targets each control tick, and the motion
stops as soon as the arm has arrived and come to rest, or when its time bound runs out.
The joint targets come from the closed-form top-down solution (``kinematics``): exact,
and about a fifteenth of the cost of PyBullet's iterative solver (4 against 50-60
microseconds a tick), which serves only where the closed form does not reach.
The physics only ever advances through ``World.step``, so the world's step counter counts
exactly what the motions took.

The gripper always points straight down; its yaw about the world z axis is the only free
rotation. Since the parallel gripper is symmetric, a yaw and that yaw plus pi are the same
grasp; the controller turns the short way unless that would take the wrist joint near its
limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from atr_tamp.sim import layout
from atr_tamp.sim._bullet import pybullet
from atr_tamp.sim.kinematics import SHOULDER_HEIGHT, top_down_joints
from atr_tamp.sim.world import (
    ARM_JOINTS,
    FINGER_JOINTS,
    FINGER_OPEN,
    GRASP_LINK,
    GRIPPER_LINKS,
    HAND_LINK,
    HOME_CONFIGURATION,
    SimObject,
    World,
)

Vector = Sequence[float] | np.ndarray
#: The Panda's shoulder (the axis of its second joint), in the world: its base is at the
#: origin and the joint ``kinematics.SHOULDER_HEIGHT`` above it (the URDF).
SHOULDER = np.array([0.0, 0.0, SHOULDER_HEIGHT])


@dataclass(frozen=True)
class ControlConfig:
    """Speeds, gains and limits of the arm and gripper controllers.

    The Cartesian speeds are the real Panda's limits (1.7 m/s, 2.5 rad/s, 25 rad/s^2),
    except the acceleration: at the Panda's 13 m/s^2 the position-controlled arm lags
    its reference enough for inverse kinematics near the workspace's inner edge to fold
    the elbow onto a joint limit (measured), so it is 10 m/s^2.
    """

    free_speed: float = 1.7
    """Peak Cartesian speed of ``move_to`` in free space, m/s."""
    linear_speed: float = 1.0
    """Default peak Cartesian speed of ``move_linear`` (approach, carry, push), m/s."""
    acceleration: float = 10.0
    """Cartesian acceleration and braking of the grasp point, m/s^2."""
    angular_speed: float = 2.5
    """Peak yaw rate of the gripper, rad/s."""
    angular_acceleration: float = 25.0
    """Yaw acceleration and braking of the gripper, rad/s^2."""
    joint_speed: float = 1.5
    """Peak joint speed of joint-space motions (``home``), rad/s."""
    joint_acceleration: float = 8.0
    """Joint acceleration and braking of joint-space motions, rad/s^2."""
    safe_height: float = 0.25
    """Height of the grasp point above the table for long free-space moves, m."""
    far_distance: float = 0.15
    """Horizontal distance beyond which ``move_to`` goes via ``safe_height``, m."""
    refuse_beyond: float = 2.0
    """Farthest a motion's target may lie from the arm's shoulder, m: about twice the
    Panda's reach (0.855 m to the flange, plus the hand). A motion toward a target
    beyond it fails at once, without moving: such targets come from objects that fell
    off the table (one was 3 km below it after a closed-loop episode's replanning had
    chased it for minutes of wall clock). Within it, the slowest motion (0.25 m/s)
    takes at most about 8 s."""
    ik_iterations: int = 5
    """Iterations of PyBullet's inverse-kinematics solver, where the closed form does not
    reach (see ``Panda._arm_targets``)."""
    ik_every: int = 1
    """Control ticks per inverse-kinematics solve along a Cartesian motion. Between solves
    the joint targets move linearly from the last solution to one solved for the
    reference at the end of the window, so the commanded motion stays smooth."""
    position_gain: float | None = None
    """Position gain of the joint position controllers (PyBullet's ``positionGain``);
    when None, ``position_gain_at(physics_hz)`` of the world's rate."""
    rest_speed: float = 0.15
    """A joint-space motion has come to rest when no joint moves faster than this, rad/s."""
    rest_linear_speed: float = 0.02
    """A Cartesian motion has come to rest when the grasp point is slower than this, m/s."""
    rest_angular_speed: float = 0.1
    """... and the gripper turns slower than this, rad/s."""
    wrist_band: float = 2.2
    """Turn the short way only if the wrist then stays this close to its mid-range, rad."""
    yaw_tolerance: float = 0.05
    """A motion has arrived when the gripper's yaw is this close to the target, rad."""
    settle_seconds: float = 0.75
    """Time allowed beyond a motion's planned duration before it gives up, s."""
    gripper_force: float = 20.0
    """Force of each finger when closing, N (the URDF's effort limit)."""
    gripper_speed: float = 0.2
    """Finger speed, m/s (the URDF's velocity limit)."""
    gripper_seconds: float = 0.5
    """Time bound of opening or closing the gripper, s."""
    hold_force: float = 200.0
    """Largest force the fixed grasp constraint exerts on a held object, N."""
    contact_alignment: float = 0.7
    """A finger grips when a contact normal is this aligned with its closing axis (cosine)."""

    def __post_init__(self) -> None:
        if self.ik_every < 1:
            raise ValueError(f"ik_every must be at least 1 control tick, got {self.ik_every}")


#: Position gains of the joint position controllers at 240 Hz: the arm's, and the
#: fingers' (PyBullet's default).
ARM_POSITION_GAIN = 0.15
FINGER_POSITION_GAIN = 0.1


def position_gain_at(physics_hz: int, gain_at_240: float = ARM_POSITION_GAIN) -> float:
    """Return the joint position gain that tracks as well at ``physics_hz`` as one at 240 Hz.

    PyBullet's motor corrects the gain's share of a joint's position error each step, so a
    coarser rate needs a larger gain: ``gain_at_240`` times (240 / ``physics_hz``) squared,
    at most 1. The square is measured, not derived. Stopping after 0.3 m at 1 m/s, the
    grasp point overshoots by 5.1 mm at 240 Hz with 0.15; at 120 Hz by 5.6 mm with 0.6 and
    by 11.5 with 0.3 (the gain scaled with the step); at 480 Hz by 3.6 mm with 0.0375.
    """
    return min(1.0, gain_at_240 * (layout.TUNED_HZ / physics_hz) ** 2)


def down_orientation(yaw: float) -> tuple[float, float, float, float]:
    """Return the quaternion of the gripper pointing down: roll pi about x, then yaw about z."""
    return pybullet.getQuaternionFromEuler((math.pi, 0.0, yaw))


def _yaw(orientation: Vector) -> float:
    """Return the yaw about the world z axis of an (x, y, z, w) quaternion's x axis."""
    matrix = pybullet.getMatrixFromQuaternion(orientation)  # row-major 3 x 3
    return math.atan2(matrix[3], matrix[0])


def _wrap(angle: float) -> float:
    """Return ``angle`` wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _trapezoid(distance: float, speed: float, acceleration: float) -> tuple[float, float]:
    """Return the duration and the accelerating fraction of a trapezoidal speed profile.

    The profile covers ``distance`` accelerating at ``acceleration`` up to ``speed``,
    cruising, and braking symmetrically; a short one never reaches ``speed`` (a triangle).
    """
    if distance <= 0.0:
        return 0.0, 0.5
    if distance >= speed * speed / acceleration:
        accelerating = speed / acceleration
        duration = distance / speed + accelerating
    else:
        accelerating = math.sqrt(distance / acceleration)
        duration = 2.0 * accelerating
    return duration, accelerating / duration


def _progress(tau: float, fraction: float) -> float:
    """Return the covered share of a trapezoidal profile at time share ``tau``.

    Args:
        tau: elapsed time over the duration, clipped to [0, 1].
        fraction: share of the duration spent accelerating (and braking), in (0, 0.5].
    """
    tau = min(max(tau, 0.0), 1.0)
    peak = 1.0 / (1.0 - fraction)
    if tau < fraction:
        return 0.5 * peak / fraction * tau * tau
    if tau > 1.0 - fraction:
        return 1.0 - 0.5 * peak / fraction * (1.0 - tau) ** 2
    return peak * (tau - 0.5 * fraction)


class Panda:
    """The Franka Panda of a ``World`` under joint position control.

    Args:
        world: the world whose robot this controls.
        config: controller speeds and gains; the defaults when omitted.
    """

    def __init__(self, world: World, config: ControlConfig | None = None) -> None:
        self.world = world
        self.config = config if config is not None else ControlConfig()
        self._client = world.client
        self._robot = world.robot
        # PyBullet gives the base's centre of mass; its URDF frame is the inertial offset back.
        centre, orientation = pybullet.getBasePositionAndOrientation(
            self._robot, physicsClientId=self._client)
        inertial = pybullet.getDynamicsInfo(self._robot, -1, physicsClientId=self._client)
        base, _ = pybullet.multiplyTransforms(centre, orientation, *pybullet.invertTransform(
            inertial[3], inertial[4]))
        if max(map(abs, base)) > 1e-9 or abs(orientation[3]) < 1.0 - 1e-9:
            raise ValueError(f"the arm's base is at {base}, turned by {orientation}: the "
                             "closed-form kinematics want it at the origin, upright")
        self._ticks = max(1, round(world.physics_hz / layout.CONTROL_HZ))
        self._dt = self._ticks / world.physics_hz
        self._constraint: int | None = None
        self._held: str | None = None
        self._held_scene = -1  # the world's scene count when the grasp was made
        self._arm_forces: list[float] = []
        self._arm_speeds: list[float] = []
        # Inverse kinematics wants one entry per movable joint (arm and fingers, in order).
        self._dof_joints: list[int] = []
        lower, upper = [], []
        for joint in range(pybullet.getNumJoints(self._robot, physicsClientId=self._client)):
            info = pybullet.getJointInfo(self._robot, joint, physicsClientId=self._client)
            if info[2] == pybullet.JOINT_FIXED:
                continue
            self._dof_joints.append(joint)
            lower.append(info[8])
            upper.append(info[9])
            if joint in ARM_JOINTS:
                self._arm_forces.append(info[10])
                self._arm_speeds.append(info[11])
        self._lower = lower
        self._upper = upper
        self._ranges = [hi - lo for lo, hi in zip(lower, upper, strict=True)]
        self._arm_slots = [self._dof_joints.index(joint) for joint in ARM_JOINTS]
        self._finger_slots = [self._dof_joints.index(joint) for joint in FINGER_JOINTS]
        # Inverse kinematics' rest pose: home for the arm, the fingers where they are.
        self._rest = self._joint_positions_all()
        for slot, angle in zip(self._arm_slots, HOME_CONFIGURATION, strict=True):
            self._rest[slot] = angle
        self._lower_array, self._upper_array = np.asarray(lower), np.asarray(upper)
        gain = (position_gain_at(world.physics_hz) if self.config.position_gain is None
                else self.config.position_gain)
        self._arm_gains = [gain] * len(ARM_JOINTS)
        self._finger_gain = position_gain_at(world.physics_hz, FINGER_POSITION_GAIN)
        self._couple_fingers()

    def _couple_fingers(self) -> None:
        """Gear the two fingers together, as the real gripper's mechanism does.

        The URDF declares the right finger a mimic of the left one, which PyBullet ignores;
        with independent fingers the first to touch an off-centre object shoves it along,
        and a grasp ends off-centre. One gear constraint per robot is enough, so an existing
        one (another ``Panda`` on the same world) is reused.
        """
        left, right = FINGER_JOINTS
        for index in range(pybullet.getNumConstraints(physicsClientId=self._client)):
            uid = pybullet.getConstraintUniqueId(index, physicsClientId=self._client)
            info = pybullet.getConstraintInfo(uid, physicsClientId=self._client)
            if (info[0], info[1], info[2], info[3], info[4]) == (
                    self._robot, left, self._robot, right, pybullet.JOINT_GEAR):
                return
        gear = pybullet.createConstraint(self._robot, left, self._robot, right,
                                         pybullet.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0],
                                         physicsClientId=self._client)
        pybullet.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50,
                                  physicsClientId=self._client)

    # -- state ---------------------------------------------------------------------------
    @property
    def holding(self) -> str | None:
        """Return the name of the object held by the grasp constraint, or None."""
        if self._held is not None and self.world.scenes_removed != self._held_scene:
            # The object left the world (``World.reset``), and its constraint with it; a
            # new object may have its name and its body id.
            self._constraint = None
            self._held = None
        return self._held

    def grasp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the world position and (x, y, z, w) quaternion of the grasp point."""
        state = pybullet.getLinkState(self._robot, GRASP_LINK, computeForwardKinematics=True,
                                      physicsClientId=self._client)
        return np.asarray(state[4]), np.asarray(state[5])

    def grasp_yaw(self) -> float:
        """Return the gripper's current yaw about the world z axis."""
        _, orientation = self.grasp_pose()
        return _yaw(orientation)

    def joint_positions(self) -> np.ndarray:
        """Return the seven arm joint angles."""
        return np.array([state[0] for state in self._joint_states(ARM_JOINTS)])

    def finger_opening(self) -> float:
        """Return the sum of the two finger joint positions, m (0 closed, 0.08 open)."""
        return float(sum(state[0] for state in self._joint_states(FINGER_JOINTS)))

    def _joint_states(self, joints: Sequence[int]) -> list[tuple]:
        return pybullet.getJointStates(self._robot, list(joints), physicsClientId=self._client)

    def _arm_at_rest(self) -> bool:
        speeds = [abs(state[1]) for state in self._joint_states(ARM_JOINTS)]
        return max(speeds) < self.config.rest_speed

    # -- arm motions ---------------------------------------------------------------------
    def move_to(self, position: Vector, yaw: float | None = 0.0,
                max_seconds: float | None = None, tolerance: float = 0.01,
                symmetric: bool = True) -> bool:
        """Move the grasp point quickly through free space to ``position``, gripper down.

        A long move (farther than ``config.far_distance`` horizontally) that starts or ends
        below ``config.safe_height`` goes up to that height first, across, then down.

        Args:
            position: world target of the grasp point, m.
            yaw: gripper yaw about the world z axis, rad (taken modulo pi); None keeps the
                current yaw, without turning.
            max_seconds: time bound of the motion; when None, its planned duration plus
                ``config.settle_seconds``.
            tolerance: largest distance from the target that counts as arrived, m.
            symmetric: whether ``yaw + pi`` serves as well (an empty gripper); pass False
                when the held object's heading matters (the hook) to turn exactly to ``yaw``.

        Returns:
            Whether the grasp point arrived within ``tolerance`` and the arm came to rest.
        """
        target = np.asarray(position, dtype=float)
        start, _ = self.grasp_pose()
        waypoints = [target]
        height = self.config.safe_height
        if (np.linalg.norm(target[:2] - start[:2]) > self.config.far_distance
                and min(start[2], target[2]) < height):
            waypoints = [np.array([start[0], start[1], max(start[2], height)]),
                         np.array([target[0], target[1], max(target[2], height)]), target]
        return self._follow(waypoints, yaw, self.config.free_speed, max_seconds, tolerance,
                            symmetric)

    def move_linear(self, position: Vector, yaw: float | None = None,
                    speed: float | None = None, max_seconds: float | None = None,
                    tolerance: float = 0.01, symmetric: bool = True) -> bool:
        """Move the grasp point along a straight line to ``position``, gripper down.

        Use it to approach, lift, carry and push: the grasp point stays on the segment, so a
        held object does not swing and a push goes where it points.

        Args:
            position: world target of the grasp point, m.
            yaw: gripper yaw about the world z axis, rad (taken modulo pi); None keeps the
                current yaw, without turning (even where the wrist is far from mid-range).
            speed: peak speed along the line, m/s; ``config.linear_speed`` when None.
            max_seconds: time bound of the motion; when None, its planned duration plus
                ``config.settle_seconds``.
            tolerance: largest distance from the target that counts as arrived, m.
            symmetric: as for ``move_to``.

        Returns:
            Whether the grasp point arrived within ``tolerance`` and the arm came to rest.
        """
        speed = self.config.linear_speed if speed is None else speed
        if speed <= 0:
            raise ValueError(f"move_linear needs a positive speed, got {speed}")
        return self._follow([np.asarray(position, dtype=float)], yaw, speed, max_seconds,
                            tolerance, symmetric)

    def home(self, max_seconds: float | None = None, tolerance: float = 0.01) -> bool:
        """Drive the arm back to ``HOME_CONFIGURATION`` in joint space under control.

        Args:
            max_seconds: time bound; when None, the planned duration plus
                ``config.settle_seconds``.
            tolerance: largest joint error that counts as arrived, rad.

        Returns:
            Whether every joint arrived within ``tolerance`` and the arm came to rest.
        """
        start = self.joint_positions()
        goal = np.asarray(HOME_CONFIGURATION)
        duration, fraction = _trapezoid(float(np.max(np.abs(goal - start))),
                                        self.config.joint_speed, self.config.joint_acceleration)
        duration = max(duration, self._dt)
        previous = start
        for tick in range(self._tick_budget(duration, max_seconds)):
            elapsed = (tick + 1) * self._dt
            reference = start + (goal - start) * _progress(elapsed / duration, fraction)
            # As in ``_follow``: the reference now, with the tick's velocity to come.
            self._command_arm(previous, (reference - previous) / self._dt)
            previous = reference
            self.world.step(self._ticks)
            if (elapsed >= duration and self._arm_at_rest()
                    and np.max(np.abs(self.joint_positions() - goal)) < tolerance):
                return True
        return False

    def _follow(self, waypoints: list[np.ndarray], yaw: float | None, speed: float,
                max_seconds: float | None, tolerance: float, symmetric: bool = True) -> bool:
        """Track a polyline from the grasp point through ``waypoints``; see ``move_to``.

        ``yaw`` None keeps the gripper's yaw: no turn is planned. (Planned toward the
        current yaw, a turn may still come out a half or whole turn, to bring the wrist
        back toward mid-range: 17 of 39 lifts after a pull spun the empty hand by pi.)
        """
        if any(float(np.linalg.norm(np.asarray(point) - SHOULDER)) > self.config.refuse_beyond
               for point in waypoints):
            return False
        start, _ = self.grasp_pose()
        points = [start, *waypoints]
        lengths = [float(np.linalg.norm(b - a)) for a, b in zip(points, points[1:], strict=False)]
        total = sum(lengths)
        start_yaw = self.grasp_yaw()
        turn = (0.0 if yaw is None
                else self._plan_turn(start, start_yaw, waypoints[-1], yaw, symmetric))
        goal_yaw = start_yaw + turn
        # Translation and rotation share one time profile: the slower of the two sets it.
        duration, fraction = max(
            _trapezoid(total, speed, self.config.acceleration),
            _trapezoid(abs(turn), self.config.angular_speed, self.config.angular_acceleration))
        duration = max(duration, self._dt)
        # Per tick the controller works on plain floats: on seven joints and three
        # coordinates numpy's call overhead was 40% of its time outside the physics.
        previous = self.joint_positions().tolist()
        window = self.config.ik_every
        for tick in range(self._tick_budget(duration, max_seconds)):
            # Solve for where the reference will be at the end of this window and
            # interpolate toward that. Exact targets are commanded where the reference is
            # now (the end of the last tick), with this tick's mean velocity as the
            # feed-forward: PyBullet's motor drives a joint at the feed-forward plus the
            # gain's share of the position error over the step, so a target at the tick's
            # end led the reference by a whole tick (4 mm at 1 m/s and 240 Hz; a stop's
            # overshoot was 6.4 mm, now 5.1). The iterative solver's targets fall short of the
            # reference (see ``_iterative_inverse_kinematics``); that lead makes up for
            # it, so they are commanded as solved.
            elapsed = (tick + 1) * self._dt
            if tick % window == 0:
                window_start = previous
                progress = _progress((tick + window) * self._dt / duration, fraction)
                reference = self._along(points, lengths, progress * total)
                window_end, exact = self._arm_targets(reference, start_yaw + progress * turn)
            ahead = window - 1 - tick % window
            share = ahead / window
            targets = (window_end if ahead == 0 else
                       [end - share * (end - begin)
                        for end, begin in zip(window_end, window_start, strict=True)])
            self._command_arm(previous if exact else targets,
                              [(target - last) / self._dt
                               for target, last in zip(targets, previous, strict=True)])
            previous = targets
            self.world.step(self._ticks)
            if elapsed >= duration and self._arrived(waypoints[-1], goal_yaw, tolerance):
                return True
        return False

    def _tick_budget(self, duration: float, max_seconds: float | None) -> int:
        """Return the number of control ticks a motion planned to last ``duration`` may take."""
        return self._ticks_for(duration + self.config.settle_seconds if max_seconds is None
                               else max_seconds)

    def _ticks_for(self, seconds: float) -> int:
        """Return the number of control ticks in ``seconds`` (at least one)."""
        # Count whole ticks: adding up 1/240 s in floating point drifts by a tick now and then.
        return max(1, math.ceil(round(seconds / self._dt, 6)))

    def _arrived(self, target: np.ndarray, yaw: float, tolerance: float) -> bool:
        # One query for the pose and the velocity (as grasp_pose and grasp_yaw compute them).
        state = pybullet.getLinkState(self._robot, GRASP_LINK, computeLinkVelocity=True,
                                      computeForwardKinematics=True,
                                      physicsClientId=self._client)
        if (float(np.linalg.norm(np.asarray(state[4]) - target)) >= tolerance
                or abs(_wrap(_yaw(state[5]) - yaw)) >= self.config.yaw_tolerance):
            return False
        # Judge rest by the grasp point, not the joints: after arrival the null-space pull
        # toward the home posture may keep the elbow moving while the gripper stays put.
        return (float(np.linalg.norm(state[6])) < self.config.rest_linear_speed
                and float(np.linalg.norm(state[7])) < self.config.rest_angular_speed)

    @staticmethod
    def _along(points: list[np.ndarray], lengths: list[float], distance: float
               ) -> tuple[float, float, float]:
        """Return the point ``distance`` along the polyline ``points``."""
        for a, b, length in zip(points, points[1:], lengths, strict=False):
            if distance <= length and length > 0:
                share = distance / length
                return (float(a[0] + (b[0] - a[0]) * share),
                        float(a[1] + (b[1] - a[1]) * share),
                        float(a[2] + (b[2] - a[2]) * share))
            distance -= length
        last = points[-1]
        return float(last[0]), float(last[1]), float(last[2])

    def _plan_turn(self, start: np.ndarray, start_yaw: float, target: np.ndarray,
                   yaw: float, symmetric: bool = True) -> float:
        """Return the yaw change to make toward ``yaw``, sparing the wrist's limits.

        A symmetric gripper may end at ``yaw`` or ``yaw + pi``; an exact turn at ``yaw``
        plus any whole turn. Take the shortest change while it leaves the wrist (joint 7)
        within ``config.wrist_band`` of the middle of its range; otherwise the one that ends
        with the wrist nearest the middle. See ``wrist_after``.
        """
        period = math.pi if symmetric else 2.0 * math.pi
        short = _wrap(yaw - start_yaw)
        if symmetric:
            short = math.remainder(short, period)
        middle = self.wrist_middle()

        def off_middle(turn: float) -> float:
            return abs(self._wrist_after_turn(start, target, turn) - middle)

        if off_middle(short) <= self.config.wrist_band:
            return short
        return min((short + k * period for k in (-2, -1, 0, 1, 2)), key=off_middle)

    def wrist_after(self, position: Vector, yaw: float, symmetric: bool = True) -> float:
        """Predict the wrist angle (joint 7) after a move of the grasp point to ``position``.

        The wrist turns against the gripper's yaw relative to the bearing of the grasp
        point from the base (the base joint follows the bearing). Primitives use it to
        choose between grasps that leave the wrist room for a later turn.
        """
        start, _ = self.grasp_pose()
        target = np.asarray(position, dtype=float)
        turn = self._plan_turn(start, self.grasp_yaw(), target, yaw, symmetric)
        return self._wrist_after_turn(start, target, turn)

    def _wrist_after_turn(self, start: np.ndarray, target: np.ndarray, turn: float) -> float:
        bearing_change = _wrap(math.atan2(target[1], target[0])
                               - math.atan2(start[1], start[0]))
        wrist = float(self._joint_states([ARM_JOINTS[-1]])[0][0])
        return wrist - (turn - bearing_change)

    def wrist_middle(self) -> float:
        """Return the middle of the wrist's (joint 7) range, rad."""
        slot = self._arm_slots[-1]
        return 0.5 * (self._lower[slot] + self._upper[slot])

    def _joint_positions_all(self) -> list[float]:
        return [state[0] for state in self._joint_states(self._dof_joints)]

    def _arm_targets(self, position: Sequence[float], yaw: float) -> tuple[list[float], bool]:
        """Return the seven arm joint targets toward the pose, gripper down, and if exact.

        The closed form (``kinematics.top_down_joints``, the arm planar, exact) wherever it
        reaches. With the arm planar the wrist's range leaves a gap of 0.35 rad of yaws
        relative to the arm's bearing, which an exact heading (the hook's) sometimes asks
        for; there, and beyond the arm's reach, PyBullet's iterative solver takes over, which
        also turns joints 3 and 5 and covers only part of the way from the measured state.
        """
        joints, reached = top_down_joints(position, yaw)
        if reached:
            return joints, True
        return self._iterative_inverse_kinematics(position, yaw)[self._arm_slots].tolist(), False

    def _iterative_inverse_kinematics(self, position: Sequence[float], yaw: float
                                      ) -> np.ndarray:
        """Return joint positions (all movable joints) toward the pose, by PyBullet's solver.

        The solver starts from the arm's current state, and each of its iterations covers
        only about a fifth of the remaining error (measured), so the closed loop relies on
        re-solving from the measured state every tick. Passing it the previous solution
        instead (``currentPositions``) leaves a steady error of centimetres.
        """
        rest = self._rest
        for slot, state in zip(self._finger_slots, self._joint_states(FINGER_JOINTS),
                               strict=True):
            rest[slot] = state[0]
        solution = pybullet.calculateInverseKinematics(
            self._robot, GRASP_LINK, list(position), down_orientation(yaw),
            lowerLimits=self._lower, upperLimits=self._upper, jointRanges=self._ranges,
            restPoses=rest,
            maxNumIterations=self.config.ik_iterations, residualThreshold=1e-4,
            physicsClientId=self._client)
        # Two ufuncs: np.clip's dispatch costs several times more on seven numbers.
        return np.minimum(np.maximum(solution, self._lower_array), self._upper_array)

    def _command_arm(self, targets: Vector, velocities: Vector) -> None:
        """Send joint position targets, with joint velocities as feed-forward.

        ``_follow`` and ``home`` send the reference where it is at the start of the tick,
        and the velocities that carry it to the tick's end. One array call for the seven
        joints (0.013 ms a tick, where seven calls took 0.031 ms, a quarter of the
        controller's own time). The feed-forward velocity is clipped to each joint's
        velocity limit.
        """
        pybullet.setJointMotorControlArray(
            self._robot, ARM_JOINTS, pybullet.POSITION_CONTROL,
            targetPositions=[float(target) for target in targets],
            targetVelocities=[min(max(float(velocity), -limit), limit) for velocity, limit
                              in zip(velocities, self._arm_speeds, strict=True)],
            forces=self._arm_forces, positionGains=self._arm_gains,
            physicsClientId=self._client)

    # -- gripper -------------------------------------------------------------------------
    def open_gripper(self, max_seconds: float | None = None) -> float:
        """Open the fingers until they stop; return the finger opening (see ``finger_opening``).

        A held object stays fixed to the hand; ``release`` lets go of it.

        Args:
            max_seconds: time bound; ``config.gripper_seconds`` when None.
        """
        return self._drive_fingers(FINGER_OPEN, self.config.gripper_force, max_seconds)

    def close_gripper(self, force: float | None = None, max_seconds: float | None = None,
                      wait: bool = True) -> float:
        """Close the fingers until they stop; return the finger opening (see ``finger_opening``).

        Args:
            force: squeezing force of each finger, N; ``config.gripper_force`` when None.
            max_seconds: time bound; ``config.gripper_seconds`` when None.
            wait: False only commands the fingers and returns at once: they close while
                the arm's next motion runs (its steps drive them too).
        """
        force = self.config.gripper_force if force is None else force
        return self._drive_fingers(0.0, force, max_seconds, wait)

    def _drive_fingers(self, target: float, force: float, max_seconds: float | None,
                       wait: bool = True) -> float:
        """Drive both fingers toward ``target`` until they reach it or stall."""
        for finger in FINGER_JOINTS:
            pybullet.setJointMotorControl2(self._robot, finger, pybullet.POSITION_CONTROL,
                                           targetPosition=target, force=force,
                                           maxVelocity=self.config.gripper_speed,
                                           positionGain=self._finger_gain,
                                           physicsClientId=self._client)
        if not wait:
            return self.finger_opening()
        ticks = self._ticks_for(self.config.gripper_seconds if max_seconds is None
                                else max_seconds)
        # A finger has stalled when it moves less than a tenth of its commanded speed.
        stall = 0.1 * self.config.gripper_speed
        still = 0
        for tick in range(ticks):
            self.world.step(self._ticks)
            states = self._joint_states(FINGER_JOINTS)
            if all(abs(state[0] - target) < 1e-3 for state in states):
                break
            # Two still ticks in a row, after the fingers had time to start moving.
            still = still + 1 if all(abs(state[1]) < stall for state in states) else 0
            if still >= 2 and tick >= 3:
                break
        return self.finger_opening()

    # -- grasping ------------------------------------------------------------------------
    def grasp(self, obj: SimObject, force: float | None = None) -> bool:
        """Close the gripper on ``obj`` and hold it if both fingers squeeze it.

        The grasp holds only when each finger touches the object with a contact whose normal
        points along that finger's closing direction (a finger resting on top of an object
        too wide for the gripper does not count). A held object is then fixed to the hand
        with a constraint at its pose relative to the hand, so carrying it is reliable,
        and the hand and fingers stop colliding with it until ``release``: the constraint
        alone carries it, and the finger contacts it would otherwise fight cost a fifth of
        every physics step of a carry (instructions counted; no measured success rate
        changed). It still collides with everything else.
        On failure the gripper opens again.

        Args:
            obj: the object to grasp.
            force: squeezing force of each finger, N; ``config.gripper_force`` when None.

        Returns:
            Whether the object is now held.

        Raises:
            RuntimeError: if the gripper already holds an object.
        """
        if self.holding is not None:
            raise RuntimeError(f"the gripper already holds {self._held!r}; release() it "
                               f"before grasping {obj.name!r}")
        self.close_gripper(force)
        if not self._squeezes(obj):
            self.open_gripper()
            return False
        hand = pybullet.getLinkState(self._robot, HAND_LINK, computeForwardKinematics=True,
                                     physicsClientId=self._client)
        # Constraint frames are relative to the link's centre of mass (state[0], state[1]),
        # and a body's base pose as PyBullet reports it is its centre-of-mass frame too.
        body_position, body_orientation = pybullet.getBasePositionAndOrientation(
            obj.body, physicsClientId=self._client)
        inverse_position, inverse_orientation = pybullet.invertTransform(hand[0], hand[1])
        relative_position, relative_orientation = pybullet.multiplyTransforms(
            inverse_position, inverse_orientation, body_position, body_orientation)
        self._constraint = pybullet.createConstraint(
            self._robot, HAND_LINK, obj.body, -1, pybullet.JOINT_FIXED, [0, 0, 0],
            parentFramePosition=relative_position, childFramePosition=[0, 0, 0],
            parentFrameOrientation=relative_orientation,
            childFrameOrientation=[0, 0, 0, 1], physicsClientId=self._client)
        pybullet.changeConstraint(self._constraint, maxForce=self.config.hold_force,
                                  physicsClientId=self._client)
        # The constraint carries the object; the fingers stop squeezing and hold their place
        # rather than fight it.
        for finger, state in zip(FINGER_JOINTS, self._joint_states(FINGER_JOINTS), strict=True):
            pybullet.setJointMotorControl2(self._robot, finger, pybullet.POSITION_CONTROL,
                                           targetPosition=state[0],
                                           force=self.config.gripper_force,
                                           positionGain=self._finger_gain,
                                           physicsClientId=self._client)
        self.world.set_robot_collisions(obj.body, GRIPPER_LINKS, enable=False)
        self._held = obj.name
        self._held_scene = self.world.scenes_removed
        return True

    def release(self) -> float:
        """Let go of the held object (if any) and open the gripper; return the opening."""
        held = self.holding
        body = self.world.objects[held].body if held is not None else None
        if body is not None and self._constraint is not None:
            pybullet.removeConstraint(self._constraint, physicsClientId=self._client)
        self._constraint = None
        self._held = None
        if body is None:
            return self.open_gripper()
        # The gripper's collisions with the object stay off while the fingers open, and
        # only then come back: were they on, the fingers would start from contacts whose
        # normals Bullet keeps in world coordinates from the grasp on, so after the hand
        # has turned with the object they push along stale directions (after a half turn,
        # inward) and can jam the opening fingers.
        try:
            return self.open_gripper()
        finally:
            self.world.set_robot_collisions(body, GRIPPER_LINKS, enable=True)

    def _squeezes(self, obj: SimObject) -> bool:
        """Return whether both fingers press on ``obj`` from opposite sides."""
        _, hand_orientation = self.grasp_pose()
        matrix = np.reshape(pybullet.getMatrixFromQuaternion(hand_orientation), (3, 3))
        # The left finger (joint 9) opens along the hand's +y axis, the right one along -y;
        # a contact normal on the object points from the object toward the finger.
        closing_axis = matrix[:, 1]
        for finger, side in zip(FINGER_JOINTS, (1.0, -1.0), strict=True):
            contacts = pybullet.getContactPoints(bodyA=self._robot, bodyB=obj.body,
                                                 linkIndexA=finger,
                                                 physicsClientId=self._client)
            if not any(side * float(np.dot(contact[7], closing_axis))
                       > self.config.contact_alignment for contact in contacts):
                return False
        return True
