"""The motion pieces every skill shares: pick, carry, release, push along a line, grip a tool.

A skill's primitive is built from these, on the handles a skill receives
(:class:`~atr_tamp.sim.handles.SkillWorld` and :class:`~atr_tamp.sim.handles.Arm`); the
geometry helpers read the objects' frames and sizes through the same handles (a raw
``World`` serves them as well). An action is two 3-D positions ``(p_i, p_j)``, each an
offset, in world-aligned axes, from its target object's *reference point*
(:func:`reference_point`: the centre of its bounding box; for the table, the middle of
the workspace on the table top).

:class:`PrimitiveRun` keeps the bookkeeping of one execution: it ends a primitive, with
:meth:`PrimitiveRun.outcome`, by letting go, lifting the hand clear after a failure and
letting the scene settle, and reports an :class:`Outcome`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from atr_tamp.sim.objects import bbox_pose, footprint_distance, footprint_excess
from atr_tamp.sim.world import HAND_HALF_EXTENTS

if TYPE_CHECKING:
    from atr_tamp.sim.handles import Arm, SkillWorld

#: Reference point of the table: the middle of the workspace on the table top.
TABLE_REFERENCE = np.array([0.45, 0.0, 0.0])
#: Height of approach and retreat above a grasp or release point, m.
APPROACH_HEIGHT = 0.10
#: How far the hand lifts off after a push, or after a failed primitive, m.
CLEAR_HEIGHT = 0.05
#: Height the carried object's bottom keeps above the top of any object it passes over, m.
CARRY_CLEARANCE = 0.03
#: Lowest the grasp point goes while pushing: the closed fingertips just clear the table, m.
MIN_PUSH_HEIGHT = 0.03
#: Widest object side the open gripper closes across with a margin, m (opening 0.08).
MAX_GRIP_WIDTH = 0.07
#: Height of the hand's underside above the grasp point, m (measured on the Panda).
HAND_CLEARANCE = 0.035
#: A grasp this far from i's reference point horizontally carries i without half turns, m.
OFF_CENTRE_GRASP = 0.02
#: Room around the hand beyond which more room does not matter, m.
HAND_ROOM = 0.03
#: Speed of pushes and of the last part of lowering an object onto another, m/s.
CONTACT_SPEED = 0.25
#: Height above the release point below which an object is lowered at ``CONTACT_SPEED``, m.
SOFT_LANDING = 0.03
#: Peak speed of the gripper's descent from ``APPROACH_HEIGHT`` onto a grasp point, m/s.
#: Lowered at the arm's 1 m/s, the grasp point drifted up to 2 cm off its line above a
#: 6 cm box 0.35 m from the base (the folded arm's null space swings toward home and the
#: position-controlled joints lag), and the open finger caught the box's top edge and
#: tipped it; at 0.3 m/s it drifted 0.74 cm there (elsewhere near the base still 1.35 cm).
GRASP_APPROACH_SPEED = 0.3
#: How far the closed fingers reach ahead of the grasp point across the hand's thin side, m.
FINGER_REACH = 0.0115
#: Distances from the robot's base (least, most) at which the arm can lower the gripper to
#: push, m: measured, at most yaws it cannot fold closer nor stretch farther gripper down.
PUSH_REACH = (0.25, 0.78)
#: Highest the fingertips push an object, in its half depths: an object pushed higher than
#: about 1/mu (mu = 0.36, the box's and the table's friction of 0.6 multiplied) tips over.
TIP_RATIO = 2.2
#: How far below a pushed object's top the fingertips at least go, m.
FINGER_HOLD = 0.015
#: How far the hand backs off from where a push ended before it lifts, m.
PUSH_RETREAT = 0.03


@dataclass
class Outcome:
    """What a primitive did: whether its motions completed, and why not."""

    completed: bool
    """Whether every motion arrived (a primitive may complete and its skill still fail)."""
    clipped: bool
    """Whether the action was clipped into the skill's bounds."""
    action: np.ndarray
    """The action that ran."""
    steps: int
    """Physics steps it took."""
    message: str = ""
    """Why it stopped, when it did not complete."""
    grasped: bool | None = None
    """Whether the fingers held what they closed on; None when nothing was grasped."""


def reference_point(world: SkillWorld, name: str) -> np.ndarray:
    """Return the point an action offset for object ``name`` is relative to."""
    if name == "table":
        return TABLE_REFERENCE.copy()
    return world.frame(name)[0]


def object_yaw(world: SkillWorld, name: str) -> float:
    """Return the heading of an object's x axis about the world z axis."""
    _, rotation = bbox_pose(world, name)
    return math.atan2(rotation[1, 0], rotation[0, 0])


def grasp_yaw(world: SkillWorld, name: str, point: np.ndarray | None = None,
              release: np.ndarray | None = None) -> float:
    """Return the gripper yaw that closes the fingers across the object, clear of the rest.

    At yaw 0 the fingers close along the world y axis. A box is gripped across its
    narrower side, or across its wider one where that fits the open gripper too and
    leaves the hand more room from its neighbours, where it grips the object and where
    it lets go of it: the hand is much longer along its closing axis than the object,
    and beside a rack or a tall box the narrow-side grasp can bring it down on them.
    A hook is gripped across its handle, which runs along its x axis, and a container,
    wider than the open gripper, across the wall nearest the grasp point (one finger
    inside it, one outside).

    Args:
        world: the world.
        name: the object to grip.
        point: the grasp point, world frame; the object's centre when omitted.
        release: where the grasp point lets go of the object after carrying it without
            turning, world frame; None when only the grasp matters.
    """
    obj = world.objects[name]
    yaw = object_yaw(world, name)
    if obj.type == "hook":
        return yaw
    if obj.type == "container":
        return yaw + math.pi / 2 if nearest_wall(world, name, point)[0] == 0 else yaw
    narrow, wide = (yaw, yaw + math.pi / 2) if obj.size[1] <= obj.size[0] else (
        yaw + math.pi / 2, yaw)
    if max(obj.size[:2]) > MAX_GRIP_WIDTH:
        return narrow
    if point is None:
        point = bbox_pose(world, name)[0]
    points = [point] if release is None else [point, release]
    room_narrow, room_wide = (min(min(hand_room(world, name, p, y) for p in points), HAND_ROOM)
                              for y in (narrow, wide))
    return wide if room_wide > room_narrow else narrow


def nearest_wall(world: SkillWorld, name: str, point: np.ndarray | None = None
                 ) -> tuple[int, float]:
    """Return the container wall nearest ``point`` (its centre when omitted).

    Returns:
        The container's axis the wall is across (0: a wall at its x = +-x/2, 1: at
        +-y/2) and the wall's side along it (+1 or -1).
    """
    centre, rotation = bbox_pose(world, name)
    local = np.zeros(3) if point is None else rotation.T @ (np.asarray(point) - centre)
    half = np.asarray(world.objects[name].size[:2]) / 2
    gaps = half - np.abs(local[:2])
    axis = int(np.argmin(gaps))
    return axis, 1.0 if local[axis] >= 0 else -1.0


def hand_room(world: SkillWorld, name: str, point: np.ndarray, yaw: float) -> float:
    """Return the horizontal room between the gripping hand and the objects it could hit.

    The hand's footprint is a rectangle centred over the grasp point, ``HAND_HALF_EXTENTS``
    along the gripper's x and closing axes; only objects reaching above the hand's
    underside (``HAND_CLEARANCE`` over the grasp point) count.
    """
    axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    grid = np.array([(a, b) for a in np.linspace(-1, 1, 3) for b in np.linspace(-1, 1, 9)])
    points = np.asarray(point)[:2] + (grid * np.asarray(HAND_HALF_EXTENTS)) @ axes
    return footprint_room(world, points, {name}, above=point[2] + HAND_CLEARANCE)


def footprint_room(world: SkillWorld, points: np.ndarray, ignore: set[str],
                   above: float | None = None) -> float:
    """Return the least horizontal distance from table points to the other objects' footprints.

    It is 0 when a point lies in a footprint. Objects in ``ignore`` do not count, nor,
    when ``above`` is given, objects whose top is lower than that height.
    """
    room = math.inf
    for other in world.objects:
        if other in ignore or (above is not None and world.aabb(other)[1][2] < above):
            continue
        excess = np.maximum(footprint_excess(world, other, points), 0.0)
        room = min(room, float(np.min(np.linalg.norm(excess, axis=1))))
    return room


def tallest(world: SkillWorld, exclude: set[str]) -> float:
    """Return the highest point of the objects on the table, apart from ``exclude``."""
    tops = [world.aabb(name)[1][2] for name in world.objects if name not in exclude]
    return max(tops, default=0.0)


def turned(offset: np.ndarray, angle: float) -> np.ndarray:
    """Return ``offset`` turned by ``angle`` about the vertical axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], offset[2]])


def hook_grasp_yaw(world: SkillWorld, arm: Arm, name: str, point: np.ndarray) -> float:
    """Return the yaw at which to grip hook ``name`` at ``point``: its own, if the wrist allows.

    Gripped at the hook's own yaw, the hand ends the turn toward the pulled object with
    the wrist mid-range; gripped the other way round it ends near a limit. The other way
    round is taken only where the hook lies so that the wrist cannot grip it at its own yaw.
    """
    yaw = object_yaw(world, name)
    middle = arm.wrist_middle()
    for candidate in (yaw, yaw + math.pi):
        after = arm.wrist_after(above(point), candidate, symmetric=False)
        if abs(after - middle) <= arm.config.wrist_band:
            return candidate
    return yaw


def hook_inner_face(world: SkillWorld, name: str) -> np.ndarray:
    """Return the world position of the middle of the inner (handle-side) face of a hook's head.

    The hook's base frame is its handle's centre; the head runs along +y at the handle's
    +x end (see ``atr_tamp.sim.objects``).
    """
    handle, head, thickness = world.objects[name].size
    position, rotation = world.base_frame(name)
    local = np.array([handle / 2 - thickness, head / 2, 0.0])
    return position + rotation @ local


class PrimitiveRun:
    """Bookkeeping of one primitive execution: stop at the first failed motion."""

    def __init__(self, world: SkillWorld, arm: Arm, action: np.ndarray,
                 clipped: bool = False) -> None:
        self.world, self.arm = world, arm
        self.start_steps = world.steps
        self.action, self.clipped = action, clipped
        self.grasped: bool | None = None

    def outcome(self, completed: bool, message: str = "") -> Outcome:
        """End the run: let go, lift the hand clear after a failure, and let the scene settle.

        The arm stays where the primitive left it, above the scene: the camera renders
        without it, and the next motion (the next skill's, or ``Panda.home``) starts from
        there. A controlled trip home after every skill took a quarter of an episode.
        """
        if self.arm.holding is not None:
            self.arm.release()
        hand = self.arm.grasp_pose()[0]
        lift = min(CLEAR_HEIGHT, self.arm.config.safe_height - hand[2])
        if not completed and lift > 0:
            # A failed motion may leave the hand pressed against an object.
            self.arm.move_linear(above(hand, lift))
        self.world.settle(max_seconds=1.0)
        return Outcome(completed, self.clipped, self.action, self.world.steps - self.start_steps,
                       message, self.grasped)


def above(point: np.ndarray, height: float = APPROACH_HEIGHT) -> np.ndarray:
    """Return ``point`` raised by ``height``."""
    return point + np.array([0.0, 0.0, height])


def carry_height(world: SkillWorld, held: str, grasp: np.ndarray, release: np.ndarray) -> float:
    """Return the grasp point's height at which a carried object clears what it passes over.

    ``held``, carried from ``grasp`` to ``release`` in a straight line, passes
    ``CARRY_CLEARANCE`` above every object whose footprint comes within its reach. Carried
    at the arm's safe height, a tall box gripped near its top swept a yogurt off the rack
    it passed over (measured in examples/goal_scene_graph.py).
    """
    low, high = world.aabb(held)
    hangs = grasp[2] - low[2]  # how far the held object reaches below the grasp point
    reach = float(np.max(high[:2] - low[:2])) / 2
    tops = [world.aabb(name)[1][2] for name in world.objects
            if name != held
            and footprint_distance(world, name, grasp, release) < reach + CARRY_CLEARANCE]
    return max(tops, default=0.0) + CARRY_CLEARANCE + hangs


def pick(run: PrimitiveRun, name: str, point: np.ndarray, yaw: float,
         symmetric: bool = True) -> str:
    """Grasp object ``name`` with the grasp point at ``point``; return an error or ''.

    ``symmetric`` as for ``Panda.move_to``: False grasps at exactly ``yaw``.
    """
    arm = run.arm
    arm.open_gripper()
    if not arm.move_to(above(point), yaw, symmetric=symmetric):
        return f"could not reach above {name}"
    # Straight down at the yaw the hand has above i (no yaw given: no turn).
    # Re-planned there, the turn may flip the hand by pi to spare the wrist, and the open
    # fingers then sweep across i's top as they come down (measured: a finger landed on a
    # 6 cm box turned 45 degrees, milk_beside_sugar seed 88).
    if not arm.move_linear(point, speed=GRASP_APPROACH_SPEED):
        return f"could not reach the grasp point on {name}"
    run.grasped = arm.grasp(name)
    if not run.grasped:
        arm.move_linear(above(point))
        return f"the fingers did not close on {name}"
    return ""


def place(world: SkillWorld, arm: Arm, i: str, j: str, action: np.ndarray) -> Outcome:
    """Pick i at ``ref_i + p_i``, carry it clear of the rest and release it at ``ref_j + p_j``.

    The gripper's yaw is ``grasp_yaw``'s for the grasp and the release; i is carried
    without turning, above everything it passes over (``carry_height``).
    """
    run = PrimitiveRun(world, arm, action)
    grasp_point = reference_point(world, i) + action[:3]
    release_point = reference_point(world, j) + action[3:]
    yaw = grasp_yaw(world, i, grasp_point, release_point)
    # i is carried without turning: where it lands beside or on j is then its box there.
    # A half turn of the hand serves a grasp at i's centre as well, and the controller
    # takes one to spare the wrist; but one off the centre (a container's wall) would
    # swing i about the grasp point to the other side, so such a grasp takes the half
    # turn up front, where it leaves the wrist room for the whole carry.
    steady = float(np.linalg.norm(action[:2])) > OFF_CENTRE_GRASP
    if steady:
        yaw = carry_yaw(arm, yaw, (grasp_point, release_point))
    error = pick(run, i, grasp_point, yaw, symmetric=not steady)
    if error:
        return run.outcome(False, error)
    lift = max(max(grasp_point[2], release_point[2]) + APPROACH_HEIGHT,
               carry_height(world, i, grasp_point, release_point))
    if not arm.move_linear(np.array([*grasp_point[:2], lift])):
        return run.outcome(False, f"could not lift {i}")
    if not arm.move_to(np.array([*release_point[:2], lift]), arm.grasp_yaw(),
                       symmetric=not steady):
        return run.outcome(False, f"could not carry {i} to {j}")
    # Lower quickly to just above the release point, then gently: lowering stops early
    # when i touches down on j, and that is fine, i is let go there.
    if release_point[2] + SOFT_LANDING < lift:
        arm.move_linear(release_point + np.array([0.0, 0.0, SOFT_LANDING]))
    arm.move_linear(release_point, speed=CONTACT_SPEED)
    arm.release()
    arm.move_linear(above(arm.grasp_pose()[0]))
    return run.outcome(True)


def carry_yaw(arm: Arm, yaw: float, points: Sequence[np.ndarray]) -> float:
    """Return ``yaw`` or ``yaw + pi``: the one that keeps the wrist nearest its middle.

    The worst wrist angle over the hand above each of ``points``, turned exactly to the
    candidate, decides.
    """
    middle = arm.wrist_middle()

    def worst(candidate: float) -> float:
        return max(abs(arm.wrist_after(above(point), candidate, symmetric=False) - middle)
                   for point in points)

    return min((yaw, yaw + math.pi), key=worst)


def object_reach(world: SkillWorld, name: str, direction: np.ndarray) -> float:
    """Return how far an object reaches from its centre along a horizontal ``direction``."""
    obj = world.objects[name]
    if obj.type == "can":
        return obj.size[0] / 2
    _, rotation = bbox_pose(world, name)
    local = np.abs(rotation[:2, :2].T @ np.asarray(direction[:2]))
    return float(local @ np.asarray(obj.size[:2]) / 2)


def within_reach(point: np.ndarray) -> bool:
    """Return whether the arm can lower the gripper to ``point`` on the table for a push."""
    return PUSH_REACH[0] <= math.hypot(point[0], point[1]) <= PUSH_REACH[1]


def heading(direction: np.ndarray) -> float:
    """Return the gripper yaw whose hand leads a push along ``direction`` with its thin side.

    At yaw 0 the fingers close along the world y axis, so the hand's thin side leads a push
    along x.
    """
    return math.atan2(direction[1], direction[0])


def push_line(run: PrimitiveRun, i: str, j: str, start: np.ndarray, end: np.ndarray,
              yaw: float) -> str:
    """Lower the closed gripper at ``start`` and push i in a straight line to ``end``.

    Return an error, or '' when the push arrived.
    """
    arm = run.arm
    if not arm.move_to(above(start), yaw):
        return f"could not reach above the start of the push behind {i}"
    # The fingers closed on the way here (push_under); this waits for them if they lag.
    arm.close_gripper()
    if not arm.move_linear(start):
        return f"could not lower the gripper behind {i}"
    if not arm.move_linear(end, speed=CONTACT_SPEED):
        return f"the push of {i} toward {j} was blocked"
    # Back off before lifting: fingers rising along i's back would drag it back out.
    back = start - end
    back[2] = 0.0
    retreat = end + back * min(1.0, PUSH_RETREAT / max(float(np.linalg.norm(back)), 1e-6))
    arm.move_linear(retreat, speed=CONTACT_SPEED)
    arm.move_linear(above(retreat, CLEAR_HEIGHT))
    return ""


def clearance(world: SkillWorld, point: np.ndarray, ignore: set[str]) -> float:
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
