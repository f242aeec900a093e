"""What perception tells a skill about each object: its box, frame and size, from its points.

Every estimate comes from the object's segmented points in one camera image (all the
pixels the object covers, before the policy's clouds are resampled) and from the scene
graph the geometric classifier reads (which object stands on which), never from the
simulator's poses or sizes:

* **footprint**: the smallest rectangle around the points seen from above (headings
  searched every ``HEADING_STEP``), its centre and sides; a can's is the square of its
  mean side, and a hook's the rectangle that puts the most points on two of its edges,
  its L (:func:`_fit_hook`);
* **top**: the highest point; **bottom**: the top of what the object stands on (the
  table's is 0; a container's floor is its bottom plus its floor thickness), else the
  lowest point seen;
* **frame**: the footprint rectangle's axes, z up; a hook's x axis runs along its
  handle toward its head, its y axis along the head, as the hook is built;
* **properties** derived from the estimated size by the builders' own rules
  (:func:`~atr_tamp.sim.objects.derived_properties`: a rack's leg width, a container's
  wall thickness, ...).

An object the camera does not see has no estimate. The estimates are what a skill's
handle (:class:`~atr_tamp.sim.handles.SkillWorld`) hands a primitive: a real robot's
primitive has nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from atr_tamp.sim.objects import derived_properties

#: Resolution of the footprint rectangle's heading search, radians.
HEADING_STEP = math.radians(1.0)
#: Share of the points that may lie outside the footprint on either side (outliers,
#: point noise), and above the top or below the bottom.
TRIM = 0.01
#: Points nearer than this to a rectangle edge count as on it, when fitting a hook's L, m.
EDGE_BAND = 0.012
#: Fewest points an object needs for an estimate.
MIN_POINTS = 5


@dataclass(frozen=True)
class ObjectEstimate:
    """An object's box as perception estimates it."""

    name: str
    type: str
    centre: np.ndarray
    """The bounding box's centre (3,), world frame."""
    rotation: np.ndarray
    """The object's axes (columns, 3 x 3), z up."""
    size: tuple[float, float, float]
    """The bounding box's extent along the object's axes, m."""
    properties: Mapping[str, Any] = field(default_factory=dict)
    """What the builders derive from the size (``derived_properties``)."""

    @property
    def base_position(self) -> np.ndarray:
        """Return the origin of the object's own frame (a hook's: its handle's centre)."""
        offset = np.asarray(self.properties.get("bbox_center", (0.0, 0.0, 0.0)))
        return self.centre - self.rotation @ offset

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the world axis-aligned bounding box (low, high) of the estimated box."""
        half = np.abs(self.rotation) @ (np.asarray(self.size) / 2)
        return self.centre - half, self.centre + half


#: The headings the footprint searches, and their frames' axes (H, 2, 2).
_HEADINGS = np.arange(0.0, math.pi / 2, HEADING_STEP)
_HEADING_AXES = np.stack([np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
                          for a in _HEADINGS])


def _extents(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the points in every searched frame and their trimmed extents.

    Returns:
        ``local`` (H, N, 2), and the low and high ends (H, 2) of each axis once the
        ``TRIM`` share of the points beyond either end is left out.
    """
    local = np.einsum("nk,hkl->hnl", points, _HEADING_AXES)
    ordered = np.sort(local, axis=1)
    cut = int(TRIM * len(points))
    return local, ordered[:, cut], ordered[:, len(points) - 1 - cut]


def _rectangle(points: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Return the smallest rectangle around 2-D points: (heading, low, high) in its frame."""
    _, low, high = _extents(points)
    best = int(np.argmin(np.prod(high - low, axis=1)))
    return float(_HEADINGS[best]), low[best], high[best]


def _axes(heading: float) -> np.ndarray:
    """Return the 2 x 2 matrix whose columns are the axes of a frame turned by ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    return np.array([[c, -s], [s, c]])


def _fit_hook(points: np.ndarray, thickness: float
              ) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Return a hook's footprint: (centre, 2 x 2 axes, handle length, head length).

    The hook is an L of two bars of width ``thickness``, the head at the handle's +x end
    reaching toward +y. Of the rectangles around the points and the corners where an L
    could meet in them, the one that puts the most points on the corner's two edges
    (within ``EDGE_BAND``, or the bars' width) is its bounding box; the longer of the
    two bars is the handle. Only right-handed frames are tried: a hook's L turns, it is
    never mirrored.
    """
    band = max(EDGE_BAND, thickness)
    best = None
    all_local, lows, highs = _extents(points)
    for index, axes in enumerate(_HEADING_AXES):
        local, low, high = all_local[index], lows[index], highs[index]
        extent = high - low
        for side_u in (-1.0, 1.0):  # the bar along v stands at u = low (-1) or high (+1)
            for side_v in (-1.0, 1.0):  # the bar along u stands at v = low or high
                on_u = (local[:, 0] <= low[0] + band) if side_u < 0 else (
                    local[:, 0] >= high[0] - band)
                on_v = (local[:, 1] <= low[1] + band) if side_v < 0 else (
                    local[:, 1] >= high[1] - band)
                if extent[0] >= extent[1]:  # the handle runs along u, toward the corner
                    x_axis, y_axis = np.array([side_u, 0.0]), np.array([0.0, -side_v])
                    handle, head = extent[0], extent[1]
                else:
                    x_axis, y_axis = np.array([0.0, side_v]), np.array([-side_u, 0.0])
                    handle, head = extent[1], extent[0]
                if x_axis[0] * y_axis[1] - x_axis[1] * y_axis[0] < 0:
                    continue
                key = (float(np.mean(on_u | on_v)), -float(np.prod(extent)))
                if best is None or key > best[0]:
                    frame = np.column_stack([axes @ x_axis, axes @ y_axis])
                    best = (key, axes @ ((low + high) / 2), frame, handle, head)
    _, centre, frame, handle, head = best
    return centre, frame, float(handle), float(head)


def estimate_object(name: str, type_: str, points: np.ndarray,
                    bottom: float | None) -> ObjectEstimate | None:
    """Return the estimate of one object from its points, or None with too few points.

    Args:
        name: The object.
        type_: Its type (from the scene graph).
        points: Its segmented points (N, 3), world frame.
        bottom: The height of the surface it stands on, when known; else its lowest
            point is taken.
    """
    if len(points) < MIN_POINTS:
        return None
    heights = points[:, 2]
    top = float(np.quantile(heights, 1 - TRIM))
    base = float(np.quantile(heights, TRIM)) if bottom is None else bottom
    height = max(top - base, 1e-3)
    if type_ == "hook":
        centre_xy, axes, handle, head = _fit_hook(points[:, :2], height)
        size = (handle, head, height)
    else:
        heading, low, high = _rectangle(points[:, :2])
        axes = _axes(heading)
        centre_xy = axes @ ((low + high) / 2)
        extent = high - low
        if type_ == "can":
            diameter = float(np.mean(extent))
            axes, extent = np.eye(2), np.array([diameter, diameter])
        size = (float(extent[0]), float(extent[1]), height)
    rotation = np.eye(3)
    rotation[:2, :2] = axes
    centre = np.array([centre_xy[0], centre_xy[1], base + height / 2])
    return ObjectEstimate(name, type_, centre, rotation, size, derived_properties(type_, size))


def estimate_objects(points: Mapping[str, np.ndarray], types: Mapping[str, str],
                     supports: Mapping[str, str | None]) -> dict[str, ObjectEstimate]:
    """Return the estimate of every object with enough points (see the module docstring).

    Args:
        points: Each object's segmented points (N, 3); the table's are not needed.
        types: Each object's type.
        supports: What each object stands on (the perceived ``on`` relation), or None.
    """
    estimates: dict[str, ObjectEstimate] = {}
    pending = [name for name in types if name in points and types[name] != "table"]
    # Supports first: an object's bottom is the top of what it stands on.
    for _ in range(len(pending) + 1):
        waiting = []
        for name in pending:
            support = supports.get(name)
            if support not in (None, "table") and support in pending and support not in (
                    estimates):
                waiting.append(name)
                continue
            estimate = estimate_object(name, types[name], points[name],
                                       _surface(support, estimates))
            if estimate is not None:
                estimates[name] = estimate
        if not waiting or len(waiting) == len(pending):
            for name in waiting:  # a cycle, or a support with no estimate
                estimate = estimate_object(name, types[name], points[name], None)
                if estimate is not None:
                    estimates[name] = estimate
            break
        pending = waiting
    return estimates


def _surface(support: str | None, estimates: Mapping[str, ObjectEstimate]) -> float | None:
    """Return the height objects placed on ``support`` stand at, or None when unknown."""
    if support == "table":
        return 0.0
    estimate = estimates.get(support) if support is not None else None
    if estimate is None:
        return None
    bottom = estimate.centre[2] - estimate.size[2] / 2
    if estimate.type == "container":
        return bottom + float(estimate.properties["floor_thickness"])
    return bottom + estimate.size[2]


__all__ = ["ObjectEstimate", "estimate_object", "estimate_objects"]
