"""atr-push-nextto: a third-party skill plugin for atr-tamp.

It registers the skill ``push-nextto(i, j)`` through the ``atr_tamp.skills`` entry-point
group (see this package's ``pyproject.toml``): its PDDL action (``push_nextto.pddl``, a
fragment that extends the tabletop domain), its primitive, its success predicate and a
scripted policy. Nothing in atr-tamp itself changes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from atr_tamp.sim.perception import perceive
from atr_tamp.sim.primitives import ActionBounds, Outcome, reference_point
from atr_tamp.sim.success import fallen
from atr_tamp.skill import Skill

#: Height of the fingertips above the table while pushing, m.
PUSH_HEIGHT = 0.04
#: How far behind the object the push starts, beyond its half extent, m.
BEHIND = 0.03
#: The gap left between the pushed object and its neighbour, m.
GAP = 0.015

BOUNDS = ActionBounds((-0.25, -0.25, -0.10, -0.40, -0.40, -0.15),
                      (0.25, 0.25, 0.10, 0.40, 0.40, 0.10))


def _reach(world, name: str, direction: np.ndarray) -> float:
    """Return the object's half extent along a horizontal direction (from its AABB)."""
    low, high = world.aabb(name) if name != "table" else (np.zeros(3), np.zeros(3))
    half = (np.asarray(high) - np.asarray(low)) / 2
    return float(abs(direction[0]) * half[0] + abs(direction[1]) * half[1])


def push_nextto(world, arm, i: str, j: str, action: np.ndarray) -> Outcome:
    """Push i in a straight line from ``ref_i + p_i`` to ``ref_j + p_j``, fingers closed."""
    start_steps = world.steps
    start = reference_point(world, i) + action[:3]
    end = reference_point(world, j) + action[3:]
    direction = end[:2] - start[:2]
    yaw = math.atan2(direction[1], direction[0])
    arm.close_gripper()
    completed = (arm.move_to(start + [0, 0, 0.1], yaw) and arm.move_linear(start)
                 and arm.move_linear(end, speed=0.25))
    arm.move_linear(arm.grasp_pose()[0] + [0, 0, 0.08])
    world.settle(max_seconds=1.0)
    return Outcome(completed, False, np.asarray(action), world.steps - start_steps,
                   "" if completed else f"the push of {i} toward {j} was blocked")


def succeeded(before, world, i: str, j: str) -> bool:
    """Return whether i now stands next to j and nothing fell off the table."""
    return perceive(world).has("nextto", i, j) and not fallen(world)


def scripted_policy(world, i: str, j: str) -> np.ndarray:
    """Start behind i on the line to j and stop when i's side is GAP from j's."""
    ref_i, ref_j = reference_point(world, i), reference_point(world, j)
    direction = ref_j[:2] - ref_i[:2]
    direction = direction / max(np.linalg.norm(direction), 1e-6)
    behind = _reach(world, i, direction) + BEHIND
    stop = _reach(world, i, direction) + _reach(world, j, direction) + GAP
    start = ref_i[:2] - direction * behind
    end = ref_j[:2] - direction * (stop + behind)
    return np.array([*(start - ref_i[:2]), PUSH_HEIGHT - ref_i[2],
                     *(end - ref_j[:2]), PUSH_HEIGHT - ref_j[2]])


#: The skill this plugin registers.
skill = Skill(
    name="push-nextto",
    primitive=push_nextto,
    succeeded=succeeded,
    bounds=BOUNDS,
    scripted_policy=scripted_policy,
    domain=Path(__file__).with_name("push_nextto.pddl"),
    description="Push object i along the table until it stands next to object j.",
)
