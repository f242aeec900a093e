"""Success predicates: did a skill reach its symbolic effect, physically sound?

A skill succeeds when, after the world has settled, the perceived scene graph shows the
effect of the skill's PDDL action and the physical checks every skill shares pass:

* every atom the grounded action adds is perceived (``place-onto(i, j)``: ``(on i j)``;
  ``place-nextto(i, j)``: ``(nextto i j)`` and ``(on i table)``), and none of the atoms
  its goal deletes (see :class:`~atr_tamp.skill_action.SkillAction`);
* the goal did not hold before the skill ran (nothing would have been achieved: any
  action would count as a success on such a task and be imitated);
* every object upright (the scene graph cannot say that a can lies on its side, but the
  next skill fails on it), and none fell off the table (its lowest point above
  ``-perception.FALL_DEPTH`` and its bounding-box centre over the table top);
* every object but i where it stood: its support (``on``) and the racks it is ``under``
  as before the skill ran. The planner expects the action to change nothing else; a
  push that shoves a box standing beside the rack under it too leaves a state no plan
  recovers from (``under`` has no undoing action), though its own effect holds
  (measured in ``unstack_and_store``, 100 seeds: 35 of the 43 failures of an aid-free
  push-under checkpoint trained before this check);
* the skill's own success predicate, when it has one (``Skill.succeeded``; place-onto's
  asks that every object be at rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from atr_tamp.scene_graph import SceneGraph
from atr_tamp.sim.objects import bbox_pose
from atr_tamp.sim.perception import off_table, perceive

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


def upright(world: Any, name: str, tilt: float = UPRIGHT_TILT) -> bool:
    """Return whether the object's z axis is within ``tilt`` degrees of the world's."""
    _, rotation = bbox_pose(world, name)
    return bool(rotation[2, 2] >= math.cos(math.radians(tilt)))


def fallen(world: Any) -> list[str]:
    """Return the objects that are no longer on the table top (see ``perception.off_table``)."""
    return [name for name in world.objects if off_table(world, name)]


def still_moving(world: Any, speed: float = REST_SPEED) -> list[str]:
    """Return, sorted, the objects moving at ``speed`` or faster (see ``object_speeds``)."""
    return sorted(name for name, value in world.object_speeds().items() if value >= speed)


#: The relations that say where an object stands (it is their first argument): what it
#: stands on and the racks it is under. A skill may change them for its i only.
STANDING_RELATIONS = ("on", "under")


def displaced(before: SceneGraph, after: SceneGraph, moved: str) -> list[str]:
    """Return a reason for each object but ``moved`` whose standing relations changed."""
    def standing(scene: SceneGraph) -> set[tuple[str, ...]]:
        return {atom for atom in scene.to_propositions()
                if atom[0] in STANDING_RELATIONS and len(atom) == 3 and atom[1] != moved}

    was, now = standing(before), standing(after)
    changes: dict[str, list[str]] = {}
    for atom in sorted(was - now):
        changes.setdefault(atom[1], []).append(f"{_text(atom)} no longer holds")
    for atom in sorted(now - was):
        changes.setdefault(atom[1], []).append(f"{_text(atom)} now holds")
    return [f"{name} was displaced: {', '.join(change)}"
            for name, change in sorted(changes.items())]


def _text(literal: tuple) -> str:
    if literal[0] == "not":
        return f"(not {_text(literal[1])})"
    return f"({' '.join(literal)})"


def check(world: Any, skill: str, i: str, j: str, settle: bool = True,
          before: SceneGraph | None = None, registry: Any = None) -> Verdict:
    """Return whether skill ``(skill, i, j)`` succeeded in the world's current state.

    Args:
        world: The world after the primitive ran.
        skill: The skill's name.
        i: The first target object.
        j: The second target object.
        settle: Step the physics until the objects are at rest first.
        before: The scene perceived before the skill ran; when its goal held there
            already, nothing was achieved and the check fails.
        registry: The skill registry the skill is in (``atr_tamp.skill.REGISTRY`` when
            None).

    Raises:
        SkillError: If the skill is not registered.
    """
    from atr_tamp.sim.handles import SkillWorld
    from atr_tamp.skill import REGISTRY
    from atr_tamp.skill_action import skill_action

    registry = REGISTRY if registry is None else registry
    plugin = registry.get(skill)
    action = skill_action(plugin)
    if settle:
        world.settle(max_seconds=1.0, tolerance=REST_SPEED / 2)
    reasons = []
    if before is not None and action.goal_held(before, i, j):
        goal = " and ".join(_text(literal) for literal in action.goal(i, j))
        reasons.append(f"{goal} held before the skill ran")
    scene = perceive(world)
    present, absent = action.expected(before if before is not None else scene, i, j)
    reasons += [f"{_text(atom)} is not perceived" for atom in sorted(present)
                if not scene.has(*atom)]
    reasons += [f"{_text(atom)} still holds" for atom in sorted(absent) if scene.has(*atom)]
    toppled = sorted(name for name in world.objects if not upright(world, name))
    if toppled:
        reasons.append(f"not upright: {', '.join(toppled)}")
    off = fallen(world)
    if off:
        reasons.append(f"off the table: {', '.join(off)}")
    if before is not None:
        reasons += displaced(before, scene, i)
    if plugin.succeeded is not None:
        verdict = plugin.succeeded(before, SkillWorld(world), i, j)
        if isinstance(verdict, Verdict):
            reasons += verdict.reasons if not verdict.success else []
            if not verdict.success and not verdict.reasons:
                reasons.append(f"{skill}'s success predicate failed")
        elif not verdict:
            reasons.append(f"{skill}'s success predicate failed")
    return Verdict(not reasons, reasons, scene)


def succeeded(world: Any, skill: str, i: str, j: str) -> bool:
    """Return whether skill ``(skill, i, j)`` succeeded; see :func:`check`."""
    return check(world, skill, i, j).success
