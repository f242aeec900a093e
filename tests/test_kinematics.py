"""The closed-form top-down inverse kinematics against PyBullet's forward kinematics."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pybullet_data
import pytest

from atr_tamp.sim.kinematics import (
    FOREARM,
    HAND_LENGTH,
    LOWER_LIMITS,
    SHOULDER_HEIGHT,
    UPPER_ARM,
    UPPER_LIMITS,
    WRIST_OFFSET,
    top_down_joints,
)
from atr_tamp.sim.world import ARM_JOINTS, GRASP_LINK, HOME_CONFIGURATION


@pytest.fixture(scope="module")
def panda() -> tuple[int, int]:
    client = pybullet.connect(pybullet.DIRECT)
    pybullet.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    robot = pybullet.loadURDF("franka_panda/panda.urdf", [0, 0, 0], useFixedBase=True,
                              physicsClientId=client)
    yield client, robot
    pybullet.disconnect(client)


def grasp_pose(panda: tuple[int, int], joints: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """Return PyBullet's grasp point and rotation matrix for the arm at ``joints``."""
    client, robot = panda
    for joint, angle in zip(ARM_JOINTS, joints, strict=True):
        pybullet.resetJointState(robot, joint, angle, physicsClientId=client)
    state = pybullet.getLinkState(robot, GRASP_LINK, computeForwardKinematics=True,
                                  physicsClientId=client)
    matrix = np.reshape(pybullet.getMatrixFromQuaternion(state[5]), (3, 3))
    return np.asarray(state[4]), matrix


def test_the_solution_puts_the_grasp_point_there_pointing_down(panda) -> None:
    rng = np.random.default_rng(0)
    reached = 0
    for _ in range(300):
        target = (rng.uniform(0.25, 0.85), rng.uniform(-0.45, 0.45), rng.uniform(0.0, 0.45))
        yaw = rng.uniform(-math.pi, math.pi)
        joints, ok = top_down_joints(target, yaw)
        if not ok:
            continue
        reached += 1
        position, matrix = grasp_pose(panda, joints)
        assert np.allclose(position, target, atol=1e-6)
        assert matrix[2, 2] == pytest.approx(-1.0, abs=1e-6)  # the gripper's z points down
        heading = math.atan2(matrix[1, 0], matrix[0, 0])
        assert math.remainder(heading - yaw, 2.0 * math.pi) == pytest.approx(0.0, abs=1e-6)
    assert reached > 200  # the table's workspace is mostly within reach at any yaw


def test_the_home_posture_is_the_solution_for_its_own_grasp_pose(panda) -> None:
    position, matrix = grasp_pose(panda, list(HOME_CONFIGURATION))
    joints, ok = top_down_joints(tuple(position), math.atan2(matrix[1, 0], matrix[0, 0]))
    assert ok
    assert np.allclose(joints, HOME_CONFIGURATION, atol=1e-6)


def test_a_point_beyond_reach_gives_the_nearest_posture_within_the_limits(panda) -> None:
    joints, ok = top_down_joints((1.6, 0.2, 0.1), 0.0)
    assert not ok
    assert all(low <= angle <= high
               for angle, low, high in zip(joints, LOWER_LIMITS, UPPER_LIMITS, strict=True))
    position, _ = grasp_pose(panda, joints)
    # Stretched out along the bearing toward the point, as far as the arm goes.
    assert math.atan2(position[1], position[0]) == pytest.approx(math.atan2(0.2, 1.6), abs=1e-6)
    # Joint 6, in the arm's plane relative to the shoulder, at the arm's full length and
    # on the line toward where it would have to be.
    def wrist(point: tuple[float, float, float]) -> np.ndarray:
        return np.array([math.hypot(point[0], point[1]) - WRIST_OFFSET,
                         point[2] + HAND_LENGTH - SHOULDER_HEIGHT])

    reached, wanted = wrist(tuple(position)), wrist((1.6, 0.2, 0.1))
    assert np.linalg.norm(reached) == pytest.approx(UPPER_ARM + FOREARM, abs=1e-6)
    assert reached / np.linalg.norm(reached) == pytest.approx(
        wanted / np.linalg.norm(wanted), abs=1e-6)


def test_a_yaw_beyond_the_wrist_s_range_is_clipped_to_its_limit() -> None:
    target = (0.5, 0.0, 0.2)
    turned, ok = top_down_joints(target, -2.0)
    assert ok and turned[6] == pytest.approx(2.0 + math.pi / 4)
    # The same yaw a whole turn on is the same wrist angle.
    assert top_down_joints(target, -2.0 + 2.0 * math.pi)[0] == pytest.approx(turned)
    # The wrist would need 0.785 + 2.4 = 3.19 rad, beyond its limit of 2.97.
    beyond, ok = top_down_joints(target, -2.4)
    assert not ok and abs(beyond[6]) == pytest.approx(UPPER_LIMITS[6])
    assert beyond[:6] == turned[:6]


def test_the_joint_limits_are_the_urdf_s(panda) -> None:
    client, robot = panda
    for joint, low, high in zip(ARM_JOINTS, LOWER_LIMITS, UPPER_LIMITS, strict=True):
        info = pybullet.getJointInfo(robot, joint, physicsClientId=client)
        assert (info[8], info[9]) == pytest.approx((low, high), abs=1e-9)
