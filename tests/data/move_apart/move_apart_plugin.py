"""A test plugin whose goal is a deletion: move i away from j until they no longer stand together.

Its action (``move_apart.pddl``) only deletes atoms, ``(nextto i j)`` both ways; its
primitive is the shared pick-carry-release, putting i down away from j.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from atr_tamp.plugin import (
    WORKSPACE,
    ActionBounds,
    Skill,
    SkillWorld,
    clearance,
    pick_offset,
    place,
    reference_point,
    release_height,
)

BOUNDS = ActionBounds((-0.10, -0.10, -0.06, -0.35, -0.35, -0.05),
                      (0.10, 0.10, 0.12, 0.35, 0.35, 0.15))


def scripted(world: SkillWorld, i: str, j: str) -> np.ndarray:
    """Grip i and put it down 0.2-0.3 m from j, where the table has the most room."""
    p_i = pick_offset(world, i, BOUNDS)
    ref_j = reference_point(world, j)
    best, room = None, -1.0
    for angle in np.linspace(-np.pi, np.pi, 16, endpoint=False):
        for distance in (0.2, 0.25, 0.3):
            spot = ref_j + distance * np.array([np.cos(angle), np.sin(angle), 0.0])
            if not WORKSPACE.contains(spot[0], spot[1]):
                continue
            here = clearance(world, spot, ignore={i})
            if here > room:
                best, room = spot, here
    p_j = best - ref_j
    p_j[:2] += p_i[:2]
    p_j[2] = release_height(world, i) - ref_j[2]
    return np.concatenate([p_i, p_j])


skill = Skill(name="move-apart", primitive=place, bounds=BOUNDS, scripted_policy=scripted,
              domain=Path(__file__).with_name("move_apart.pddl"),
              description="Move object i away from object j.")
