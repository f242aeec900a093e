"""Success predicates: did a skill reach its symbolic effect, physically sound?

A skill succeeds when, after the world has settled, the perceived scene graph holds the
skill's goal atom and the physical checks pass:

* ``place-onto(i, j)``: ``(on i j)``, every object at rest;
* ``place-nextto(i, j)``: ``(nextto i j)`` and ``(on i table)``;
* ``push-under(i, j)``: ``(under i j)``;
* ``pull-with(i, j)``: ``(inworkspace i)``;
* every skill: every object upright (the scene graph cannot say that a can lies on its
  side, but the next skill fails on it), and none fell off the table (its lowest point
  above ``-perception.FALL_DEPTH`` and its bounding-box centre over the table top).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from atr_tamp.scene_graph import SceneGraph
from atr_tamp.sim.objects import bbox_pose
from atr_tamp.sim.perception import TABLE, off_table, perceive
from atr_tamp.sim.world import World

#: Largest tilt of an object's z axis from vertical that still counts as upright, degrees.
UPRIGHT_TILT = 15.0
#: Speed (see ``World.object_speeds``) below which an object is at rest, m/s.
REST_SPEED = 0.02


@dataclass
class Verdict:
    """A success check: whether it passed and, if not, every reason why."""

    success: bool
    reasons: list[str] = field(default_factory=list)
    scene: SceneGraph | None = None

    def __bool__(self) -> bool:
        return self.success


def goal_atom(skill: str, i: str, j: str) -> tuple[str, ...]:
    """Return the atom that skill ``(skill, i, j)`` makes true.

    Raises:
        KeyError: If the skill is unknown.
    """
    atoms = {
        "place-onto": ("on", i, j),
        "place-nextto": ("nextto", i, j),
        "push-under": ("under", i, j),
        "pull-with": ("inworkspace", i),
    }
    if skill not in atoms:
        raise KeyError(f"unknown skill {skill!r}; known skills: {', '.join(atoms)}")
    return atoms[skill]


def upright(world: World, name: str, tilt: float = UPRIGHT_TILT) -> bool:
    """Return whether the object's z axis is within ``tilt`` degrees of the world's."""
    _, rotation = bbox_pose(world, name)
    return bool(rotation[2, 2] >= math.cos(math.radians(tilt)))


def fallen(world: World) -> list[str]:
    """Return the objects that are no longer on the table top (see ``perception.off_table``)."""
    return [name for name in world.objects if off_table(world, name)]


def check(world: World, skill: str, i: str, j: str, settle: bool = True,
          before: SceneGraph | None = None) -> Verdict:
    """Return whether skill ``(skill, i, j)`` succeeded in the world's current state.

    Args:
        world: The world after the primitive ran.
        skill: The skill name.
        i: The first target object.
        j: The second target object.
        settle: Step the physics until the objects are at rest first.
        before: The scene perceived before the skill ran. When its goal atom held there
            already, nothing was achieved and the check fails: otherwise any action
            would count as a success on such a task and be imitated.

    Raises:
        KeyError: If the skill is unknown.
    """
    atom = goal_atom(skill, i, j)
    if settle:
        world.settle(max_seconds=1.0, tolerance=REST_SPEED / 2)
    reasons = []
    if before is not None and before.has(*atom):
        reasons.append(f"({' '.join(atom)}) held before the skill ran")
    scene = perceive(world)
    if not scene.has(*atom):
        reasons.append(f"({' '.join(atom)}) is not perceived")
    toppled = sorted(name for name in world.objects if not upright(world, name))
    if toppled:
        reasons.append(f"not upright: {', '.join(toppled)}")
    if skill == "place-onto":
        moving = sorted(name for name, speed in world.object_speeds().items()
                        if speed >= REST_SPEED)
        if moving:
            reasons.append(f"still moving: {', '.join(moving)}")
    if skill == "place-nextto" and not scene.has("on", i, TABLE):
        reasons.append(f"{i} is not on the table")
    off = fallen(world)
    if off:
        reasons.append(f"off the table: {', '.join(off)}")
    return Verdict(not reasons, reasons, scene)


def succeeded(world: World, skill: str, i: str, j: str) -> bool:
    """Return whether skill ``(skill, i, j)`` succeeded; see :func:`check`."""
    return check(world, skill, i, j).success

