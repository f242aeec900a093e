"""The built-in ``pull-with`` skill: pull object i into the workspace with hook j.

Its PDDL action is ``pull-with`` of the tabletop domain (``?j - hook``; effect
``(inworkspace i)``, ``(beyondworkspace i)`` deleted). The primitive grasps hook j at
``ref_j + p_j``, turns it so its handle points away from the robot along the bearing of
i, puts the inner face of its head at ``ref_i + p_i`` (beyond i), and pulls it straight
toward the robot.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from atr_tamp.plugin import (
    APPROACH_HEIGHT,
    FINGERTIP_DEPTH,
    ActionBounds,
    Arm,
    Outcome,
    PrimitiveRun,
    Skill,
    SkillWorld,
    above,
    clearance,
    half_extents,
    hook_grasp_yaw,
    hook_inner_face,
    object_yaw,
    pick,
    reference_point,
    tallest,
    turned,
)

#: Bounds of the action (p_i xyz, p_j xyz), m.
BOUNDS = ActionBounds((-0.10, -0.25, -0.06, -0.25, -0.15, -0.03),
                      (0.25, 0.25, 0.06, 0.25, 0.15, 0.05))
#: Height of the held hook's grasp point above the tallest other object while carried, m.
HOOK_CLEARANCE = 0.06
#: Distance from the base at which a pull ends with the head's inner face, m: what the
#: head drags in then lies in the workspace, and the gripper still above the table.
PULL_END_RADIUS = 0.60
#: Shortest pull, m, when the head is put down nearer than ``PULL_END_RADIUS``.
MIN_PULL_DISTANCE = 0.05
#: Speed of the hook's pull, m/s. Scripted pull-with on seeds 500-699 and 700-899
#: succeeded 199 and 193 times of 200 at 0.25 m/s and at 0.35 (in 7% fewer steps);
#: 197 at 0.5 m/s and 192 at 0.45.
PULL_SPEED = 0.35


def pull_with(world: SkillWorld, arm: Arm, i: str, j: str, action: np.ndarray) -> Outcome:
    """Grasp hook j at ``ref_j + p_j``, put its head's inner face at ``ref_i + p_i``, pull.

    The rules for what the action cannot say: the grasp's yaw is the hook's own (or half
    a turn off, where the wrist cannot reach it: ``hook_grasp_yaw``); the hook is turned
    so its handle points away from the robot along i's bearing, carried above everything
    on the table, and pulled straight toward the robot until the head is
    ``PULL_END_RADIUS`` from the base.
    """
    run = PrimitiveRun(world, arm, action)
    grasp_point = reference_point(world, j) + action[3:]
    target = reference_point(world, i)
    bearing = math.atan2(target[1], target[0])
    error = pick(run, j, grasp_point, hook_grasp_yaw(world, arm, j, grasp_point),
                  symmetric=False)
    if error:
        return run.outcome(False, error)
    # Where the head's inner face is from the grasp point, as the hook lies gripped: held
    # rigidly, it keeps that offset (turned with the hand) all the way.
    head_offset = hook_inner_face(world, j) - arm.grasp_pose()[0]
    # Turn the hook so that its handle points away from the robot along i's bearing.
    turn = math.remainder(bearing - object_yaw(world, j), 2 * math.pi)
    # Carry the hook above everything else on the table: it sweeps a wide area.
    lift = max(grasp_point[2] + APPROACH_HEIGHT, tallest(world, exclude={j}) + HOOK_CLEARANCE)
    start_yaw = arm.grasp_yaw()

    def give_up(message: str) -> Outcome:
        # Put the hook back where it was picked: dropped beyond the workspace it could
        # never be used again, and the task would be lost for good.
        arm.move_to(np.array([*grasp_point[:2], lift]), start_yaw, symmetric=False)
        arm.move_linear(grasp_point + np.array([0.0, 0.0, 0.01]))
        return run.outcome(False, message)

    if not arm.move_linear(np.array([*grasp_point[:2], lift])):
        return give_up(f"could not lift {j}")
    # Turn the hook while carrying it beyond i, in one motion: the grasp point goes where
    # the turned offset puts the head's inner face at ref_i + p_i.
    head_target = target + action[:3]
    grasp_target = head_target - turned(head_offset, turn)
    if not arm.move_to(np.array([*grasp_target[:2], lift]), arm.grasp_yaw() + turn,
                       symmetric=False):
        return give_up(f"could not bring {j} beyond {i}")
    if not arm.move_linear(grasp_target):
        return give_up(f"could not lower {j} behind {i}")
    toward_robot = -np.array([math.cos(bearing), math.sin(bearing), 0.0])
    distance = max(float(np.linalg.norm(head_target[:2])) - PULL_END_RADIUS,
                   MIN_PULL_DISTANCE)
    if not arm.move_linear(grasp_target + distance * toward_robot, speed=PULL_SPEED):
        return run.outcome(False, f"the pull of {i} with {j} was blocked")
    arm.release()
    arm.move_linear(above(arm.grasp_pose()[0]))
    return run.outcome(True)


# -- the scripted policy (an oracle: it reads true sizes and poses) ----------------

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
#: Gap kept between the fingertips and the table when gripping the hook, m.
FINGERTIP_TABLE_GAP = 0.008
#: Least horizontal room between the hook's grip and any other object, m (the fingers').
HOOK_GRIP_ROOM = 0.04


def scripted_action(world: SkillWorld, i: str, j: str) -> np.ndarray:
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
    reach = float(np.max(half_extents(world, i)[:2]))
    p_i = outward * (reach + thickness / 2 + 0.02)
    p_i[2] = thickness / 2 + 0.004 - target[2]
    face_radius = float(np.linalg.norm((target + p_i)[:2]))
    position, rotation = world.base_frame(j)

    def grip_at(from_face: float) -> np.ndarray:
        return position + rotation @ np.array([handle / 2 - thickness - from_face, 0.0, 0.0])

    def shortfall(from_face: float) -> float:
        """How far (m) gripping here leaves the hand out of reach or crowded; 0 if not."""
        grip = grip_at(from_face)
        radii = (float(np.linalg.norm(grip[:2])), face_radius - from_face,
                 PULL_END_RADIUS - from_face)
        short = sum(max(HOOK_NEAR_RADIUS - r, r - HOOK_REACH_RADIUS, 0.0) for r in radii)
        return short + max(HOOK_GRIP_ROOM - clearance(world, grip, ignore={j}), 0.0)

    nearest = max(HOOK_GRIP_MIN, 2 * reach + HOOK_GRIP_CLEARANCE)
    farthest = max(handle - thickness - HOOK_GRIP_END, nearest)
    options = [float(d) for d in np.linspace(nearest, farthest, 12)]
    # The first option without shortfall, i.e. nearest the face; else the least short.
    from_face = min(options, key=lambda d: (shortfall(d), d))
    grip = grip_at(from_face)
    # Grip high enough on the thin handle that the fingertips clear the table.
    grip[2] = max(grip[2], FINGERTIP_DEPTH + FINGERTIP_TABLE_GAP)
    return np.concatenate([p_i, grip - reference_point(world, j)])


_CHECKPOINT = Path(__file__).with_name("pull_with.pt")

#: The skill this plugin registers.
skill = Skill(
    name="pull-with",
    primitive=pull_with,
    bounds=BOUNDS,
    scripted_policy=scripted_action,
    checkpoint=_CHECKPOINT if _CHECKPOINT.is_file() else None,
    description="Grasp hook j, put its head beyond object i and pull i into the workspace.",
)
