"""The Panda under control: reaching, a verified grasp, pick-and-place, bounded motions."""

from __future__ import annotations

import math
import time

import numpy as np
import pybullet
import pytest

from atr_tamp.sim.control import SHOULDER, ControlConfig, Panda
from atr_tamp.sim.kinematics import top_down_joints
from atr_tamp.sim.world import FINGER_JOINTS, HOME_CONFIGURATION, SimObject, World

BOX = (0.05, 0.05, 0.10)
PICK = (0.45, 0.10)
PLACE = (0.45, -0.15)
#: The grasp point 3 cm below the top of a 10 cm box; carrying and approaching 7 cm higher.
GRASP_Z = 0.07
ABOVE_Z = 0.14


@pytest.fixture
def panda(world: World) -> Panda:
    world.reset(seed=0)
    return Panda(world)


def add_box(world: World, name: str, xy: tuple[float, float],
            size: tuple[float, float, float] = BOX, mass: float = 0.2,
            yaw: float = 0.0) -> SimObject:
    half = [extent / 2 for extent in size]
    shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half,
                                          physicsClientId=world.client)
    body = pybullet.createMultiBody(mass, shape, -1, [xy[0], xy[1], half[2]],
                                    pybullet.getQuaternionFromEuler((0.0, 0.0, yaw)),
                                    physicsClientId=world.client)
    pybullet.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=world.client)
    obj = world.add_object(SimObject(name, "box", size, body))
    world.settle()
    return obj


def tilt(orientation: np.ndarray) -> float:
    """Return the angle between a body's z axis and the world's."""
    matrix = np.reshape(pybullet.getMatrixFromQuaternion(orientation), (3, 3))
    return math.acos(min(1.0, matrix[2, 2]))


@pytest.mark.parametrize("target, yaw", [((0.50, 0.20, 0.20), 0.0),
                                         ((0.40, -0.25, 0.10), 0.6),
                                         ((0.60, 0.00, 0.05), -1.0)])
def test_grasp_point_reaches_workspace_targets(panda: Panda, target: tuple, yaw: float) -> None:
    assert panda.move_to(target, yaw)
    position, orientation = panda.grasp_pose()
    assert np.linalg.norm(position - target) < 0.015
    # Pointing straight down, at the commanded yaw.
    assert math.pi - tilt(orientation) < 0.05
    assert abs(panda.grasp_yaw() - yaw) < 0.05


def test_move_linear_stays_on_the_segment(panda: Panda, world: World,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    assert panda.move_to((0.45, 0.15, ABOVE_Z))
    start, goal = np.array([0.45, 0.15, ABOVE_Z]), np.array([0.45, -0.15, ABOVE_Z])
    deviations = []
    step = world.step

    def traced_step(n: int = 1) -> None:
        step(n)
        position, _ = panda.grasp_pose()
        along = np.clip(np.dot(position - start, goal - start) / np.sum((goal - start) ** 2),
                        0.0, 1.0)
        deviations.append(np.linalg.norm(position - (start + along * (goal - start))))

    monkeypatch.setattr(world, "step", traced_step)
    assert panda.move_linear(goal)
    assert max(deviations) < 0.01


@pytest.mark.parametrize("physics_hz", [240, 480])
def test_a_linear_motion_tracks_as_well_at_other_physics_rates(physics_hz: int) -> None:
    # The position gain follows the rate (``position_gain_at``); with 240 Hz's gain at
    # 120 Hz, the default, the arm overshot the stop below by 16.8 mm (11.5 with the gain
    # scaled with the step), where the segment test above allows 10.
    start, goal = np.array([0.45, 0.15, ABOVE_Z]), np.array([0.45, -0.15, ABOVE_Z])
    with World(seed=0, physics_hz=physics_hz) as other:
        panda = Panda(other)
        assert panda.move_to(start)
        deviations = []
        step = other.step

        def traced_step(n: int = 1) -> None:
            step(n)
            position, _ = panda.grasp_pose()
            along = np.clip(np.dot(position - start, goal - start)
                            / np.sum((goal - start) ** 2), 0.0, 1.0)
            deviations.append(np.linalg.norm(position - (start + along * (goal - start))))

        other.step = traced_step
        assert panda.move_linear(goal)
    assert max(deviations) < 0.008


@pytest.mark.parametrize("every", [2, 3])
def test_solving_inverse_kinematics_every_few_ticks_stays_on_the_segment(
        world: World, every: int, monkeypatch: pytest.MonkeyPatch) -> None:
    world.reset(seed=0)
    panda = Panda(world, ControlConfig(ik_every=every))
    assert panda.move_to((0.45, 0.15, ABOVE_Z))
    start, goal = np.array([0.45, 0.15, ABOVE_Z]), np.array([0.45, -0.15, ABOVE_Z])
    solve = panda._arm_targets
    solves = deviations = 0.0
    step = world.step

    def counted_solve(*args: object) -> tuple[list[float], bool]:
        nonlocal solves
        solves += 1
        return solve(*args)

    def traced_step(n: int = 1) -> None:
        nonlocal deviations
        step(n)
        position, _ = panda.grasp_pose()
        along = np.clip(np.dot(position - start, goal - start) / np.sum((goal - start) ** 2),
                        0.0, 1.0)
        deviations = max(deviations, np.linalg.norm(position - (start + along * (goal - start))))

    monkeypatch.setattr(panda, "_arm_targets", counted_solve)
    monkeypatch.setattr(world, "step", traced_step)
    steps_before = world.steps
    assert panda.move_linear(goal)
    assert np.linalg.norm(panda.grasp_pose()[0] - goal) < 0.01
    assert deviations < 0.01
    assert solves == math.ceil((world.steps - steps_before) / every)


def test_motions_within_reach_keep_the_arm_planar(panda: Panda, world: World) -> None:
    world.reset(seed=0)
    assert panda.move_to((0.55, 0.2, 0.1), yaw=0.7)
    assert panda.move_linear((0.4, -0.1, 0.2), yaw=-0.3)
    # Arrival is judged by the grasp point; a few milliradians of the joints' swing may
    # still be dying out then, so look a tenth of a second later.
    world.step(round(0.1 * world.physics_hz))
    joints = panda.joint_positions()
    assert abs(joints[2]) < 1e-3 and abs(joints[4]) < 1e-3  # joints 3 and 5: closed form


def test_a_heading_the_planar_arm_cannot_take_is_reached_by_the_iterative_solver(
        panda: Panda, world: World) -> None:
    world.reset(seed=0)
    target = (0.5, 0.0, 0.2)
    # The planar arm's wrist would need pi/4 + 2.3 = 3.09 rad, beyond its limit (2.97).
    yaw = -2.3
    assert not top_down_joints(target, yaw)[1]
    assert panda.move_to(target, yaw=-1.5, symmetric=False)
    assert panda.move_to(target, yaw=yaw, symmetric=False)
    assert math.remainder(panda.grasp_yaw() - yaw, 2.0 * math.pi) == pytest.approx(0.0, abs=0.05)


def test_inverse_kinematics_must_be_solved_at_least_every_tick() -> None:
    with pytest.raises(ValueError, match="ik_every"):
        ControlConfig(ik_every=0)


def test_pick_and_place_moves_the_box(panda: Panda, world: World,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    box = add_box(world, "box", PICK)
    start_position, _ = world.pose("box")
    physics_steps = 0
    step_simulation = pybullet.stepSimulation

    def counted(*args: object, **kwargs: object) -> None:
        nonlocal physics_steps
        physics_steps += 1
        step_simulation(*args, **kwargs)

    monkeypatch.setattr(pybullet, "stepSimulation", counted)
    steps_before, wall = world.steps, time.perf_counter()
    assert panda.move_to((*PICK, ABOVE_Z))
    assert panda.move_linear((*PICK, GRASP_Z))
    assert panda.grasp(box)
    assert panda.holding == "box"
    assert panda.move_linear((*PICK, ABOVE_Z))
    lifted, _ = world.pose("box")
    assert lifted[2] > start_position[2] + 0.05
    assert panda.move_linear((*PLACE, ABOVE_Z))
    assert panda.move_linear((*PLACE, GRASP_Z + 0.002))
    panda.release()
    assert panda.holding is None
    assert panda.move_linear((*PLACE, ABOVE_Z))
    steps, wall = world.steps - steps_before, time.perf_counter() - wall
    # Every physics step went through World.step, so its counter is exact.
    assert steps == physics_steps
    print(f"\npick-and-place: {steps} steps = {steps / world.physics_hz:.2f} s simulated, "
          f"{wall * 1000:.0f} ms wall")

    world.settle()
    position, orientation = world.pose("box")
    assert np.linalg.norm(position[:2] - PLACE) < 0.015
    assert np.linalg.norm(position[:2] - start_position[:2]) > 0.2
    assert position[2] == pytest.approx(BOX[2] / 2, abs=0.003)
    assert tilt(orientation) < 0.05
    assert world.object_speeds()["box"] < 0.01


def test_release_after_a_half_turn_with_the_box(panda: Panda, world: World) -> None:
    # A carry across the base that flips the gripper by half a turn (the wrist would hit
    # its limit otherwise). Bullet's stale contact normals then jam the fingers shut at
    # release unless release() handles them, and the box comes up with the gripper.
    size, pick, place, yaw = (0.05, 0.04, 0.044), (0.36, -0.315), (0.416, 0.267), -1.69
    box = add_box(world, "box", pick, size=size, yaw=yaw)
    assert panda.move_to((*pick, 0.094), yaw)
    assert panda.move_linear((*pick, 0.022))
    assert panda.grasp(box)
    assert panda.move_linear((*pick, 0.094))
    assert panda.move_to((*place, 0.094), yaw)
    assert abs(abs(panda.grasp_yaw() - yaw) - math.pi) < 0.1
    assert panda.move_linear((*place, 0.025))
    assert panda.release() > 0.075
    assert panda.move_linear((*place, 0.094))
    position, _ = world.pose("box")
    assert position[2] == pytest.approx(size[2] / 2, abs=0.003)
    assert np.linalg.norm(position[:2] - place) < 0.015


def test_grasp_beside_the_box_misses(panda: Panda, world: World) -> None:
    box = add_box(world, "box", PICK)
    start_position, _ = world.pose("box")
    assert panda.move_to((PICK[0], PICK[1] + 0.10, GRASP_Z))
    assert not panda.grasp(box)
    assert panda.holding is None
    assert panda.finger_opening() > 0.075
    position, _ = world.pose("box")
    assert np.linalg.norm(position - start_position) < 0.001


def test_grasp_on_a_box_too_wide_fails(panda: Panda, world: World) -> None:
    box = add_box(world, "wide", PICK, size=(0.12, 0.12, 0.10))
    assert panda.move_to((*PICK, 0.18))
    # Down until the open fingers rest on the top face. (Driven on toward the grasp height,
    # the arm would shove the box into the table or tip it: PyBullet's contacts give way
    # under the arm's torques, by 4-5 cm at 0.3 m/s at 120 and 240 Hz.)
    assert panda.move_linear((*PICK, 0.105), speed=0.3)
    assert all(pybullet.getContactPoints(bodyA=world.robot, bodyB=box.body, linkIndexA=finger,
                                         physicsClientId=world.client)
               for finger in FINGER_JOINTS)
    assert not panda.grasp(box)
    assert panda.holding is None


def test_off_centre_grasp_is_centred_by_the_coupled_fingers(panda: Panda,
                                                            world: World) -> None:
    box = add_box(world, "box", PICK)
    grasp_at = (PICK[0], PICK[1] + 0.008)
    assert panda.move_to((*grasp_at, ABOVE_Z))
    assert panda.move_linear((*grasp_at, GRASP_Z))
    assert panda.grasp(box)
    position, _ = world.pose("box")
    assert position[1] == pytest.approx(grasp_at[1], abs=0.003)
    assert panda.finger_opening() == pytest.approx(BOX[1], abs=0.004)


def test_motions_are_bounded_in_time(panda: Panda, world: World) -> None:
    # Out of reach: each motion runs exactly its time bound, then gives up.
    before = world.steps
    assert not panda.move_to((1.5, 0.0, 0.1), max_seconds=0.5)
    assert world.steps - before == round(0.5 * world.physics_hz)
    before = world.steps
    assert not panda.move_linear((1.5, 0.0, 0.1), max_seconds=0.25)
    assert world.steps - before == round(0.25 * world.physics_hz)


def test_a_target_far_beyond_reach_is_refused_without_moving(panda: Panda, world: World) -> None:
    # Where the grasp target of an object that fell off the table lies: hundreds of metres
    # down. Chasing it would take as long as its distance at the arm's speed.
    joints, before = panda.joint_positions(), world.steps
    assert not panda.move_to((0.47, -0.16, -300.0))
    assert not panda.move_linear((0.47, -0.16, -300.0))
    assert world.steps == before
    np.testing.assert_array_equal(panda.joint_positions(), joints)
    assert np.linalg.norm(np.subtract((1.5, 0.0, 0.1), SHOULDER)) < (
        ControlConfig().refuse_beyond)  # the bounded-time test above still moves


def test_at_a_coarser_physics_rate_motions_keep_their_times_and_still_place_a_box() -> None:
    with World(seed=0, physics_hz=60) as coarse:
        panda = Panda(coarse)
        before = coarse.steps
        assert not panda.move_to((1.5, 0.0, 0.1), max_seconds=0.5)
        assert coarse.steps - before == 30  # 0.5 s at 60 Hz
        panda.home()
        box = add_box(coarse, "box", PICK)
        assert panda.move_to((*PICK, ABOVE_Z))
        assert panda.move_linear((*PICK, GRASP_Z))
        assert panda.grasp(box)
        assert panda.move_linear((*PLACE, ABOVE_Z))
        assert panda.move_linear((*PLACE, GRASP_Z + 0.002))
        panda.release()
        assert panda.move_linear((*PLACE, ABOVE_Z))
        assert coarse.settle(max_seconds=1.0) <= 60
        position, orientation = coarse.pose("box")
        assert np.linalg.norm(position[:2] - PLACE) < 0.015
        assert tilt(orientation) < 0.05


def test_a_grasp_at_a_coarser_rate_closes_as_fast_and_as_evenly() -> None:
    # The solver's iterations per simulated second stay those of 240 Hz; with 240 Hz's
    # iterations per step at 120 Hz this grasp took 0.29 s, one finger 4.6 mm into the box.
    seconds, fingers = {}, {}
    for physics_hz in (240, 120):
        with World(seed=0, physics_hz=physics_hz) as other:
            panda = Panda(other)
            box = add_box(other, "box", PICK)
            assert panda.move_to((*PICK, ABOVE_Z))
            assert panda.move_linear((*PICK, GRASP_Z))
            before = other.steps
            assert panda.grasp(box)
            seconds[physics_hz] = (other.steps - before) / physics_hz
            fingers[physics_hz] = [state[0] for state in pybullet.getJointStates(
                other.robot, FINGER_JOINTS, physicsClientId=other.client)]
    assert seconds[120] < seconds[240] + 0.03
    assert abs(fingers[120][0] - fingers[120][1]) < 0.001
    assert sum(fingers[120]) == pytest.approx(sum(fingers[240]), abs=0.001)


def test_a_physics_rate_must_be_a_positive_whole_number() -> None:
    for bad in (0, -240, 120.5):
        with pytest.raises(ValueError, match="physics_hz"):
            World(physics_hz=bad)


def test_home_returns_under_control(panda: Panda, world: World) -> None:
    assert panda.move_to((0.5, -0.2, 0.1), yaw=0.8)
    before = world.steps
    assert panda.home()
    assert world.steps > before
    assert np.max(np.abs(panda.joint_positions() - HOME_CONFIGURATION)) < 0.01


def test_grasp_while_holding_is_refused(panda: Panda, world: World) -> None:
    box = add_box(world, "box", PICK)
    other = add_box(world, "other", PLACE)
    assert panda.move_to((*PICK, ABOVE_Z))
    assert panda.move_linear((*PICK, GRASP_Z))
    assert panda.grasp(box)
    with pytest.raises(RuntimeError, match="release"):
        panda.grasp(other)
    world.reset()
    assert panda.holding is None


def _contacts(world: World, body: int) -> int:
    return len(pybullet.getContactPoints(bodyA=world.robot, bodyB=body,
                                         physicsClientId=world.client))


def test_a_held_box_is_carried_by_the_constraint_alone(panda: Panda, world: World) -> None:
    box = add_box(world, "box", PICK)
    assert panda.move_to((*PICK, ABOVE_Z))
    assert panda.move_linear((*PICK, GRASP_Z))
    assert panda.grasp(box)
    world.step(2)
    assert _contacts(world, box.body) == 0  # the fingers no longer touch what they hold
    assert panda.move_linear((*PICK, ABOVE_Z))
    assert world.pose("box")[0][2] > BOX[2] / 2 + 0.05
    assert panda.move_linear((*PICK, GRASP_Z + 0.002))
    panda.release()
    # Released, it is an obstacle like any other: the fingers grip it again.
    assert panda.grasp(box)
    world.step(2)
    assert _contacts(world, box.body) == 0


def test_an_object_removed_while_held_leaves_the_next_one_solid(panda: Panda,
                                                                world: World) -> None:
    box = add_box(world, "box", PICK)
    assert panda.move_to((*PICK, ABOVE_Z))
    assert panda.move_linear((*PICK, GRASP_Z))
    assert panda.grasp(box)
    world.reset()
    # PyBullet gives the next body the freed id, and would give it the held box's
    # switched-off collisions with it.
    again = add_box(world, "box", PICK)
    assert again.body == box.body and panda.holding is None
    assert panda.move_to((*PICK, ABOVE_Z))
    assert panda.move_linear((*PICK, GRASP_Z))
    panda.close_gripper()
    assert _contacts(world, again.body) > 0
    assert panda.finger_opening() > BOX[1] - 0.005


def test_config_is_frozen() -> None:
    config = ControlConfig()
    with pytest.raises(AttributeError):
        config.free_speed = 2.0  # type: ignore[misc]


def test_exact_turn_spares_the_wrist(panda: Panda) -> None:
    # Turning clockwise is the short way to this heading (2.88 rad), but it would drive
    # the wrist (joint 7) past its limit; the controller turns anticlockwise instead.
    lower, upper = -2.8973, 2.8973
    target = (0.45, 0.0, 0.15)
    assert panda.move_to(target, 0.0, symmetric=False)
    predicted = panda.wrist_after(target, 3.4, symmetric=False)
    assert lower < predicted < upper
    assert panda.move_to(target, 3.4, symmetric=False)
    wrist = panda.joint_positions()[6]
    assert lower < wrist < upper and abs(predicted - wrist) < 0.15
    assert abs(math.remainder(panda.grasp_yaw() - 3.4, 2 * math.pi)) < 0.05


def test_a_motion_without_a_yaw_does_not_turn_even_with_the_wrist_far_off_middle(
        panda: Panda, world: World) -> None:
    # Asked to keep a yaw that leaves the wrist beyond its band, the turn planner would
    # spin the hand by pi to bring the wrist back; a motion with no yaw keeps it as it is.
    target = np.array([0.45, 0.0, 0.15])
    yaw = next(candidate for candidate in np.linspace(-math.pi, math.pi, 73)
               if abs(panda.wrist_after(target, candidate, symmetric=False)
                      - panda.wrist_middle()) > panda.config.wrist_band + 0.2)
    assert panda.move_to(target, yaw, symmetric=False)
    wrist, start = panda.joint_positions()[6], panda.grasp_yaw()
    assert abs(wrist - panda.wrist_middle()) > panda.config.wrist_band
    steps = world.steps
    assert panda.move_linear(target + [0.0, 0.0, 0.10])
    assert abs(math.remainder(panda.grasp_yaw() - start, 2 * math.pi)) < 0.02
    assert abs(panda.joint_positions()[6] - wrist) < 0.05
    # A 10 cm lift at 1 m/s: about 0.2 s, where a half turn at 2.5 rad/s takes 1.3 s.
    assert world.steps - steps < world.steps_in(0.5)


def test_fingers_commanded_without_waiting_close_during_the_next_motion(
        panda: Panda, world: World) -> None:
    steps = world.steps
    assert panda.close_gripper(wait=False) > 0.07  # still open: no step was taken
    assert world.steps == steps
    assert panda.move_to((0.45, 0.10, 0.25))
    assert panda.finger_opening() < 0.002
    steps = world.steps
    panda.close_gripper()
    assert world.steps - steps <= 1
