"""Where things are: the one place that fixes the world's geometry.

Frames: the world frame is the robot's base frame. Its origin is the base of the Franka
Panda, which stands on the table top at the table's near edge; x points away from the
robot across the table, y to the robot's left, z up; the table top is the plane z = 0.

The workspace is the part of the table top the arm can reach and manipulate from above:
an annulus sector around the base. Objects beyond it (farther along x, still on the
table) need a tool, the hook, to be pulled in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: The default physics rate (``World(physics_hz=...)`` sets another) and the rate at which
#: controllers send commands (at most the physics rate). 120 Hz, not PyBullet's usual 240:
#: an episode takes half the steps, and the scripted and learned success rates, the closed
#: loop's and the round trip's are those of 240 Hz within their noise, with the joint
#: controllers' gains and the solver's iterations following the rate
#: (``control.position_gain_at``, ``world.solver_iterations_at``; measured in
#: ``docs/benchmarks.md``, "The default physics rate").
PHYSICS_HZ = 120
#: The rate at which the joint gains and the solver's iterations were tuned; other rates
#: derive theirs from it.
TUNED_HZ = 240
CONTROL_HZ = 240
GRAVITY = -9.81

#: Table top extent in the world frame, metres (the top surface is at z = 0).
TABLE_X = (-0.30, 1.10)
TABLE_Y = (-0.70, 0.70)
TABLE_THICKNESS = 0.05


@dataclass(frozen=True)
class Workspace:
    """The reachable region of the table top: radial distance from the base and its x range."""

    min_radius: float = 0.30
    """Closer than this the arm folds onto itself: its grasp point reaches down to the
    table top no nearer to the base (measured)."""
    max_radius: float = 0.68
    """Farther than this a top-down grasp is out of reach."""
    min_x: float = 0.15
    """Objects behind this line are too close to the robot's base."""
    max_abs_y: float = 0.45
    """Objects farther to the side are out of the camera's and the arm's comfort."""

    def contains(self, x: float, y: float) -> bool:
        """Return whether the table point (x, y) lies in the workspace."""
        radius = math.hypot(x, y)
        return (self.min_radius <= radius <= self.max_radius and x >= self.min_x
                and abs(y) <= self.max_abs_y)


#: The workspace of the shipped robot setup.
WORKSPACE = Workspace()

#: Band of the table beyond the workspace where objects can lie for the hook to fetch.
BEYOND_RADIUS = (0.72, 0.90)

#: The default external camera: across the table, looking back at the robot's workspace.
DEFAULT_CAMERA_POSITION = (1.35, 0.0, 0.85)
DEFAULT_CAMERA_TARGET = (0.45, 0.0, 0.0)
