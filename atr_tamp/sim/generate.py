"""Procedural generation ``M(w)``: build a physically valid PyBullet scene from a scene graph.

:func:`generate_scene` first checks the request (:func:`check_realisable`): structure
(one table named ``"table"``, every movable object on exactly one support, the table
related to nothing and a rack only by ``(on rack table)`` and ``nextto``, at most one
object on a box or can, nothing on a hook, no ``on`` cycles, ``under`` only for objects
standing on the table, ``nextto`` only between objects standing on the table and not
under a rack, a rack's workspace fact, where stated, agreeing with those of what
stands on or under it, the table never beyond the workspace) and geometry (a
stack under a rack must pass below its plate and between its legs, objects on a
container must fit in it or span its walls, the rack's plate and the container's
floor have room for what is put on them, an object on a box or can must not dwarf
it). A request that fails raises
:class:`InfeasibleScene` at once, with a reason naming the objects.

It then runs bounded rejection sampling. One attempt places the objects one after
another, supports before what they carry: objects standing beyond the workspace,
racks (fixed, in or beyond the workspace as their load asks; in the workspace with
their long sides facing across it, see :func:`_rack_turn`), objects under racks,
the other objects standing on the table (next to their requested neighbours, at least
``NEXTTO_DISTANCE`` plus a margin away from everything else they stand beside), then
stacked objects. An object beyond the workspace keeps its *pull lane*, the strip from
it toward the robot that a hook sweeps, clear of everything but hooks, so that
``beyondworkspace`` means what the domain takes it to mean: the hook can fetch it, and
fetching it moves nothing else. Each object gets a
few candidate poses, each checked against the perception classifiers it must
satisfy, for interpenetration (``getClosestPoints`` against every placed body, the
robot included), and for staying on the table. A complete placement is perceived
(:func:`~atr_tamp.sim.perception.perceive`), settled by physics and perceived again;
the attempt succeeds when :func:`~atr_tamp.sim.perception.scene_mismatches` finds
nothing and every object has come to rest. After ``max_attempts`` failures it
raises :class:`InfeasibleScene` with the most common failure.

Workspace facts of fixed objects. Perception gives a fixed object (the table, a rack)
no workspace fact, so that the scene graph of a scene that never mentions one is
unchanged. A requested scene may state one all the same, as a problem's init does
(``(inworkspace rack)``): a rack stated in (beyond) the workspace is placed with its
centre in (beyond) it, and the table, whose top holds the workspace, is in it. Such a
fact is read back by :func:`fixed_workspace_fact` (the rule perception applies to a
movable object: the bounding-box centre in ``layout.WORKSPACE``), and
:func:`perceive_generated`, which the closed loop perceives with, adds it to the
perceived graph for exactly the fixed objects whose fact the generated scene stated
(:func:`stated_workspace_facts`): the symbolic state and the perceived one then agree,
and an unstated fact stays absent from both.
"""

from __future__ import annotations

import math
import weakref
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from atr_tamp.scene_graph import SceneGraph, Size
from atr_tamp.sim import layout
from atr_tamp.sim._bullet import pybullet
from atr_tamp.sim.objects import (
    CONTAINER_FLOOR,
    CONTAINER_WALL,
    RACK_LEG_WIDTH,
    RACK_PLATE_THICKNESS,
    SIZE_LIMITS,
    TABLE_SIZE,
    bbox_pose,
    create_object,
    default_size,
    footprint_excess,
    set_bbox_pose,
)
from atr_tamp.sim.perception import (
    NEXTTO_DISTANCE,
    TABLE,
    distance,
    off_table,
    on,
    perceive,
    scene_mismatches,
    under,
)
from atr_tamp.sim.world import HAND_HALF_EXTENTS, SimObject, World
from atr_tamp.vocabulary import FIXED_TYPES

#: Candidate poses tried per object in one attempt.
POSES_PER_OBJECT = 30
#: ... per rack: a rack is large and must keep clear of every pull lane placed before it.
POSES_PER_RACK = 120
#: Gap between objects that must not touch, metres.
CLEARANCE = 0.004
#: Extra distance kept between objects that must not be perceived next to each other.
NEXTTO_MARGIN = 0.025
#: Range of the gap between objects requested next to each other, metres.
NEXTTO_GAP = (0.006, 0.028)
#: Height above its support at which an object is dropped, metres.
DROP = 0.001
#: Headroom kept between a stack under a rack and the plate's underside, metres.
UNDER_HEADROOM = 0.006
#: Speed (m/s) below which a settled scene counts as at rest.
REST_SPEED = 0.01
#: Distance kept from the robot at its home configuration, metres.
ROBOT_CLEARANCE = 0.02
#: Fraction of a surface that the footprints of the objects on it may cover.
_PACKING = 0.8
#: Least gap between the plate of a rack and an object standing beside it, m.
RACK_MARGIN = 0.02
#: Margin on either side of what a pull sweeps, m (see ``pull_lane_sides``).
PULL_LANE_MARGIN = 0.02
#: Radius from the base down to which the pull lane runs, m.
PULL_LANE_END = 0.25
_WORKSPACE_MARGIN = 0.015
_TABLE_MARGIN = 0.01
_PARKING = np.array([50.0, 50.0, 5.0])


class InfeasibleScene(ValueError):
    """Report a scene graph that cannot be built; ``reason`` names the objects involved."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


# ----------------------------------------------------------------- the request


@dataclass
class _Request:
    """A checked scene: sizes, supports, the racks objects are under, nextto pairs."""

    types: dict[str, str]
    sizes: dict[str, Size]
    support: dict[str, str]
    under: dict[str, str]
    beside: dict[str, set[str]]
    workspace: dict[str, str | None]
    carried: dict[str, list[str]] = field(default_factory=dict)

    def loads(self, rack: str) -> list[str]:
        """Return the objects on or under ``rack``."""
        return [n for n, s in self.support.items() if s == rack] + [
            n for n, r in self.under.items() if r == rack]


def _atom(*parts: str) -> str:
    return "(" + " ".join(parts) + ")"


def _called(types: dict[str, str], name: str) -> str:
    """Return ``name`` with its type in front, unless the name already says it."""
    return name if name.startswith(types[name]) else f"{types[name]} {name}"


def _fmt(size: Size) -> str:
    return " x ".join(f"{v:.3g}" for v in size)


def _rotated_half(size: Size, yaw: float) -> tuple[float, float]:
    """Return the half extents along x and y of a footprint turned by ``yaw``."""
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    return (c * size[0] + s * size[1]) / 2, (s * size[0] + c * size[1]) / 2


def _rack_geometry(size: Size) -> tuple[float, float]:
    """Return a rack's (plate thickness, leg width), as ``objects`` builds it."""
    return min(RACK_PLATE_THICKNESS, size[2] / 3.0), min(RACK_LEG_WIDTH, size[0] / 4, size[1] / 4)


def _container_geometry(size: Size) -> tuple[float, float, float, float]:
    """Return a container's (wall, floor, interior x, interior y), as ``objects`` builds it."""
    wall = min(CONTAINER_WALL, size[0] / 6.0, size[1] / 6.0)
    floor = min(CONTAINER_FLOOR, size[2] / 3.0)
    return wall, floor, size[0] - 2 * wall, size[1] - 2 * wall


def _under_options(size: Size, rack: Size) -> list[tuple[int, str]]:
    """Return the (quarter turn, leg gap) ways ``size`` fits between a rack's legs."""
    _, leg = _rack_geometry(rack)
    options = []
    for turn in (0, 1):
        half_x, half_y = _rotated_half(size, turn * math.pi / 2)
        if half_y <= rack[1] / 2 - leg - CLEARANCE:
            options.append((turn, "y"))
        if half_x <= rack[0] / 2 - leg - CLEARANCE:
            options.append((turn, "x"))
    return options


def _inside_turns(size: Size, container: Size) -> list[int]:
    """Return the quarter turns at which ``size`` fits inside a container's walls."""
    _, _, inner_x, inner_y = _container_geometry(container)
    turns = []
    for turn in (0, 1):
        half_x, half_y = _rotated_half(size, turn * math.pi / 2)
        if half_x <= inner_x / 2 - CLEARANCE and half_y <= inner_y / 2 - CLEARANCE:
            turns.append(turn)
    return turns


def _rim_axes(size: Size, container: Size) -> list[tuple[int, str]]:
    """Return the (quarter turn, axis) ways ``size`` rests across a container's walls."""
    wall, _, inner_x, inner_y = _container_geometry(container)
    axes = []
    for turn in (0, 1):
        half_x, half_y = _rotated_half(size, turn * math.pi / 2)
        if half_x >= inner_x / 2 + wall / 2:
            axes.append((turn, "x"))
        if half_y >= inner_y / 2 + wall / 2:
            axes.append((turn, "y"))
    return axes


def _area(request: _Request, name: str) -> float:
    """Return the area an object covers on a surface (a hook covers only its L)."""
    x, y, z = request.sizes[name]
    return z * (x + y - z) if request.types[name] == "hook" else x * y


def _stack_top(request: _Request, name: str) -> float:
    """Return the height above its own bottom that ``name`` and everything on it reach."""
    size = request.sizes[name]
    top = size[2]
    for child in request.carried.get(name, []):
        if request.types[name] == "container" and _inside_turns(request.sizes[child], size):
            base = _container_geometry(size)[1]
        else:
            base = size[2]
        top = max(top, base + _stack_top(request, child))
    return top


def check_realisable(graph: SceneGraph) -> None:
    """Check that ``graph`` can in principle be built, without touching a simulator.

    Raises:
        InfeasibleScene: With a reason naming the objects, if it cannot.
    """
    _check(graph)


def _check(graph: SceneGraph) -> _Request:
    """Return the checked request of ``graph``: its sizes, supports and relations."""
    types = graph.objects()
    _check_table(types)
    sizes = _checked_sizes(graph, types)
    _check_relations(graph, types)
    support, under_rack = _supports(graph, types)
    carried = _loads(types, support)
    beside = _neighbours(graph, support, under_rack)
    request = _Request(types, sizes, support, under_rack, beside,
                       {name: graph.workspace(name) for name in types}, carried)
    _check_rack_workspaces(request)
    _check_geometry(request)
    return request


def _check_table(types: dict[str, str]) -> None:
    """Check that the scene has one table, named ``table``."""
    tables = [name for name, type_ in types.items() if type_ == "table"]
    if not tables:
        raise InfeasibleScene("the scene has no table: add an object 'table' of type table")
    if len(tables) > 1:
        raise InfeasibleScene(f"the world has one table but the scene has {len(tables)} "
                              f"({', '.join(tables)})")
    if tables[0] != TABLE:
        raise InfeasibleScene(f"the table must be named 'table', not {tables[0]!r}")


def _checked_sizes(graph: SceneGraph, types: dict[str, str]) -> dict[str, Size]:
    """Return every object's size (its type's default where unstated), checked."""
    sizes: dict[str, Size] = {}
    for name, type_ in types.items():
        size = graph.size(name)
        if type_ == "table":
            if size is not None and max(abs(u - v) for u, v in zip(size, TABLE_SIZE,
                                                                   strict=True)) > 1e-6:
                raise InfeasibleScene(f"the table is fixed at {_fmt(TABLE_SIZE)} m; "
                                      f"it cannot be {_fmt(size)}")
            sizes[name] = TABLE_SIZE
            if graph.workspace(name) == "beyondworkspace":
                raise InfeasibleScene(f"(beyondworkspace {name}): the workspace is part of the "
                                      "table's top, so the table is in it; state "
                                      f"(inworkspace {name}) or nothing")
            continue
        size = size if size is not None else default_size(type_, name)
        if min(size) <= 0.0:
            raise InfeasibleScene(f"{name} has size {_fmt(size)}: every length must be positive")
        low, high = SIZE_LIMITS[type_]
        if any(v < lo or v > hi for v, lo, hi in zip(size, low, high, strict=True)):
            raise InfeasibleScene(f"{name} has size {_fmt(size)}: a {type_} is between "
                                  f"{_fmt(low)} and {_fmt(high)} m (SIZE_LIMITS)")
        if type_ == "can" and abs(size[0] - size[1]) > 1e-6:
            raise InfeasibleScene(f"can {name} is round, so its x and y must be equal, got "
                                  f"{_fmt(size)}")
        if type_ == "hook" and size[2] >= min(size[0], size[1]):
            raise InfeasibleScene(f"hook {name} ({_fmt(size)}) is thicker (z) than its handle "
                                  "(x) or head (y) is long")
        sizes[name] = size
    return sizes


def _check_relations(graph: SceneGraph, types: dict[str, str]) -> None:
    """Check each relation against its objects' types (a rack only on the table, ...)."""
    for relation, a, b in sorted(graph.relations()):
        atom = _atom(relation, a, b)
        if types[a] == "table":
            raise InfeasibleScene(f"{atom}: the table is fixed and rests on nothing")
        if relation == "under" and types[b] != "rack":
            raise InfeasibleScene(f"{atom}: objects can only be under a rack, and {b} is a "
                                  f"{types[b]}")
        if relation == "nextto" and types[b] == "table":
            raise InfeasibleScene(f"{atom}: nothing stands next to the table; state "
                                  f"(on {a} table) instead")
        if types[a] == "rack" and relation != "nextto" and (relation, b) != ("on", TABLE):
            raise InfeasibleScene(f"{atom}: {_called(types, a)} is fixed; a rack stands on the "
                                  "table and nowhere else")


def _supports(graph: SceneGraph, types: dict[str, str]
              ) -> tuple[dict[str, str], dict[str, str]]:
    """Return each object's one support and the rack each object under one is under."""
    support: dict[str, str] = {}
    under_rack: dict[str, str] = {}
    for name, type_ in types.items():
        if type_ == "table":
            continue
        targets = graph.targets("on", name)
        if not targets:
            raise InfeasibleScene(f"{name} rests on nothing: state one (on {name} ...), e.g. "
                                  f"(on {name} table)")
        if len(targets) > 1:
            raise InfeasibleScene(f"{name} is on {len(targets)} objects ({', '.join(targets)}): "
                                  "an object rests on one support")
        support[name] = targets[0]
        racks = graph.targets("under", name)
        if len(racks) > 1:
            raise InfeasibleScene(f"{name} is under {len(racks)} racks ({', '.join(racks)}); "
                                  "it can be under one")
        if racks:
            if support[name] != TABLE:
                raise InfeasibleScene(
                    f"(under {name} {racks[0]}) needs (on {name} table): only objects standing "
                    f"on the table are under a rack, and {name} is on {support[name]}")
            under_rack[name] = racks[0]
    return support, under_rack


def _loads(types: dict[str, str], support: dict[str, str]) -> dict[str, list[str]]:
    """Return what rests on each support, checking loads and that ``on`` has no cycle."""
    carried: dict[str, list[str]] = {}
    for name, base in support.items():
        carried.setdefault(base, []).append(name)
    for base, loads in carried.items():
        if types[base] == "hook":
            raise InfeasibleScene(f"{', '.join(sorted(loads))} on {_called(types, base)}: "
                                  "nothing rests on a hook")
        if types[base] in ("box", "can") and len(loads) > 1:
            raise InfeasibleScene(
                f"{len(loads)} objects ({', '.join(sorted(loads))}) on {_called(types, base)}: a "
                f"box or can carries at most one object")
    for name in support:
        chain = [name]
        while chain[-1] in support:
            chain.append(support[chain[-1]])
            if chain[-1] in chain[:-1]:
                raise InfeasibleScene("the on relations form a cycle: " + " on ".join(chain))
    return carried


def _neighbours(graph: SceneGraph, support: dict[str, str],
                under_rack: dict[str, str]) -> dict[str, set[str]]:
    """Return the objects each object stands next to, checking both stand on the table."""
    beside: dict[str, set[str]] = {name: set() for name in support}
    for _, a, b in sorted(graph.relations("nextto")):
        for name in (a, b):
            if support.get(name) != TABLE:
                raise InfeasibleScene(f"(nextto {a} {b}): {name} stands on {support.get(name)}; "
                                      "next to needs both objects standing on the table")
            if name in under_rack:
                raise InfeasibleScene(f"(nextto {a} {b}): {name} is under {under_rack[name]}, "
                                      "where nothing counts as next to anything")
        beside[a].add(b)
        beside[b].add(a)
    return beside


def _check_rack_workspaces(request: _Request) -> None:
    """Check that what is on or under a rack has the rack's workspace fact."""
    types, under_rack = request.types, request.under
    for rack in (name for name, type_ in types.items() if type_ == "rack"):
        fact = request.workspace[rack]
        for load in sorted(request.loads(rack)):
            other = request.workspace[load]
            if fact is not None and other is not None and other != fact:
                where = "under" if load in under_rack else "on"
                raise InfeasibleScene(
                    f"({fact} {rack}) and ({other} {load}): {load} is {where} {rack}, so it "
                    "stands where the rack stands")


def _together(names: list[str]) -> str:
    if len(names) == 1:
        return f"{names[0]} does not fit"
    return f"{', '.join(sorted(names))} do not fit together"


def _check_geometry(request: _Request) -> None:
    types, sizes = request.types, request.sizes
    for name, rack in request.under.items():
        thickness, _ = _rack_geometry(sizes[rack])
        underside = sizes[rack][2] - thickness
        top = _stack_top(request, name)
        if top > underside - UNDER_HEADROOM:
            what = (f"{name} is {top:.3g} m tall" if top == sizes[name][2]
                    else f"{name} with what it carries is {top:.3g} m tall")
            raise InfeasibleScene(f"{what} and does not fit under {_called(types, rack)} "
                                  f"(underside at {underside:.3g} m)")
        if not _under_options(sizes[name], sizes[rack]):
            raise InfeasibleScene(f"{name} ({_fmt(sizes[name])}) does not fit between the legs of "
                                  f"{_called(types, rack)} ({_fmt(sizes[rack])})")
    for base, loads in request.carried.items():
        if base == TABLE:
            continue
        base_size = sizes[base]
        if types[base] == "container":
            _, _, inner_x, inner_y = _container_geometry(base_size)
            inside = []
            for load in loads:
                if _inside_turns(sizes[load], base_size):
                    inside.append(load)
                elif not _rim_axes(sizes[load], base_size):
                    raise InfeasibleScene(
                        f"{load} ({_fmt(sizes[load])}) neither fits in {_called(types, base)} "
                        f"(inside {inner_x:.3g} x {inner_y:.3g}) nor spans its walls")
            if len(inside) < len(loads) and len(loads) > 1:
                raise InfeasibleScene(
                    f"{', '.join(sorted(loads))} on {_called(types, base)}: an object resting "
                    "on its walls covers it, so it carries nothing else")
            area = sum(_area(request, n) for n in inside)
            if area > _PACKING * inner_x * inner_y:
                raise InfeasibleScene(
                    f"{_together(inside)} in {_called(types, base)} "
                    f"(footprints {area:.3g} m^2, floor {inner_x * inner_y:.3g} m^2)")
        elif types[base] == "rack":
            area = sum(_area(request, n) for n in loads)
            if area > _PACKING * base_size[0] * base_size[1]:
                raise InfeasibleScene(
                    f"{_together(loads)} on {_called(types, base)} (footprints "
                    f"{area:.3g} m^2, plate {base_size[0] * base_size[1]:.3g} m^2)")
        else:
            (load,) = loads
            size = sizes[load]
            if (size[0] * size[1] > 3.0 * base_size[0] * base_size[1]
                    or max(size[:2]) > 2.5 * max(base_size[:2])):
                raise InfeasibleScene(
                    f"{load} ({_fmt(size)}) is too large to balance on {_called(types, base)} "
                    f"({_fmt(base_size)})")


# ------------------------------------------------------------------- placement


@dataclass
class _Attempt:
    """The objects placed so far in one attempt."""

    world: World
    request: _Request
    rng: np.random.Generator
    placed: list[str] = field(default_factory=list)

    def table_level(self) -> list[str]:
        """Return placed objects standing on the table and not under a rack."""
        return [n for n in self.placed
                if self.request.support.get(n) == TABLE and n not in self.request.under]


def _placement_order(request: _Request) -> list[str]:
    types, support = request.types, request.support
    racks = [n for n in types if types[n] == "rack"]
    stored = [n for n in types if n in request.under]
    free = [n for n in types if support.get(n) == TABLE and n not in request.under
            and types[n] != "rack"]
    free.sort(key=lambda n: -request.sizes[n][0] * request.sizes[n][1])
    # Objects beyond the workspace first: their pull lanes are long, and a rack placed
    # before them would leave little of the band beyond the workspace with a clear lane.
    pulled = [n for n in free if request.workspace.get(n) == "beyondworkspace"]
    free = [n for n in free if n not in pulled]
    order = pulled + racks + stored
    while free:
        linked = [n for n in free if request.beside[n] & set(order)]
        chosen = (linked or free)[0]
        order.append(chosen)
        free.remove(chosen)

    def depth(name: str) -> int:
        count = 0
        while support.get(name, TABLE) != TABLE:
            name = support[name]
            count += 1
        return count

    stacked = [n for n in types if n not in order and types[n] != "table"]
    stacked.sort(key=lambda n: (depth(n), -request.sizes[n][0] * request.sizes[n][1]))
    return order + stacked


def _table_point(rng: np.random.Generator, fact: str | None) -> np.ndarray:
    """Return a table point (x, y) in (or beyond) the workspace, as ``fact`` asks."""
    if fact is None:
        fact = "inworkspace" if rng.random() < 0.8 else "beyondworkspace"
    ws = layout.WORKSPACE
    for _ in range(50):
        if fact == "inworkspace":
            low, high = ws.min_radius + _WORKSPACE_MARGIN, ws.max_radius - _WORKSPACE_MARGIN
        else:
            low, high = layout.BEYOND_RADIUS
        radius = math.sqrt(rng.uniform(low**2, high**2))
        limit = math.asin(min(1.0, (ws.max_abs_y - _WORKSPACE_MARGIN) / radius))
        angle = rng.uniform(-limit, limit)
        x, y = radius * math.cos(angle), radius * math.sin(angle)
        if fact == "beyondworkspace" or (
                ws.contains(x, y) and x >= ws.min_x + _WORKSPACE_MARGIN):
            return np.array([x, y])
    return np.array([0.45, 0.0])


def _surface_z(world: World, name: str) -> float:
    """Return the height of the top of a placed object's bounding box."""
    center, _ = bbox_pose(world, name)
    return float(center[2] + world.objects[name].size[2] / 2)


def _candidate(attempt: _Attempt, name: str) -> tuple[np.ndarray, float]:
    """Return a candidate bounding-box centre and yaw for ``name``."""
    world, request, rng = attempt.world, attempt.request, attempt.rng
    size = request.sizes[name]
    base = request.support[name]
    quarter = math.pi / 2
    if request.types[name] == "rack":
        region = _rack_region(request, name)
        turn = _rack_turn(size) if region == "inworkspace" else 0.0
        footprint = (size[1], size[0], size[2]) if turn else size
        xy = _rack_point(rng, region, footprint)
        yaw = math.atan2(xy[1], xy[0]) + turn + rng.normal(0.0, 0.1)
        return np.array([xy[0], xy[1], size[2] / 2]), yaw
    if name in request.under:
        rack = request.under[name]
        rack_size = request.sizes[rack]
        center, rotation = bbox_pose(world, rack)
        rack_yaw = math.atan2(rotation[1, 0], rotation[0, 0])
        options = _under_options(size, rack_size)
        turn, gap = options[rng.integers(len(options))]
        _, leg = _rack_geometry(rack_size)
        half_x, half_y = _rotated_half(size, turn * quarter)
        if gap == "y":
            span_x = rack_size[0] / 2 - 0.01
            span_y = rack_size[1] / 2 - leg - half_y - CLEARANCE
        else:
            span_x = rack_size[0] / 2 - leg - half_x - CLEARANCE
            span_y = rack_size[1] / 2 - 0.01
        local = np.array([rng.uniform(-1, 1) * max(span_x, 0.0),
                          rng.uniform(-1, 1) * max(span_y, 0.0), 0.0])
        xy = center + rotation @ local
        return np.array([xy[0], xy[1], size[2] / 2 + DROP]), rack_yaw + turn * quarter
    if base == TABLE:
        neighbours = sorted(request.beside[name] & set(attempt.placed))
        yaw = rng.uniform(-math.pi, math.pi)
        if neighbours:
            return _beside(attempt, name, neighbours[rng.integers(len(neighbours))], yaw)
        xy = _table_point(rng, request.workspace[name])
        return np.array([xy[0], xy[1], size[2] / 2 + DROP]), yaw
    base_type = request.types[base]
    center, rotation = bbox_pose(world, base)
    base_yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    base_size = request.sizes[base]
    top = _surface_z(world, base)
    if base_type == "rack":
        turn = int(rng.integers(2))
        yaw = turn * quarter + rng.normal(0.0, 0.15)
        half_x, half_y = _rotated_half(size, yaw)
        span = (max(base_size[0] / 2 - 0.6 * half_x, 0.0),
                max(base_size[1] / 2 - 0.6 * half_y, 0.0))
        local = np.array([rng.uniform(-span[0], span[0]), rng.uniform(-span[1], span[1]), 0.0])
    elif base_type == "container":
        _, floor, inner_x, inner_y = _container_geometry(base_size)
        turns = _inside_turns(size, base_size)
        if turns:
            turn = turns[rng.integers(len(turns))]
            yaw = turn * quarter + rng.normal(0.0, 0.05)
            half_x, half_y = _rotated_half(size, yaw)
            span = (max(inner_x / 2 - half_x - CLEARANCE, 0.0),
                    max(inner_y / 2 - half_y - CLEARANCE, 0.0))
            local = np.array([rng.uniform(-span[0], span[0]),
                              rng.uniform(-span[1], span[1]), 0.0])
            top = float(center[2] - base_size[2] / 2 + floor)
        else:
            turn, axis = _rim_axes(size, base_size)[0]
            yaw = turn * quarter
            local = np.zeros(3)
            other = 1 if axis == "x" else 0
            local[other] = rng.uniform(-0.2, 0.2) * base_size[other] / 2
    else:
        yaw = rng.uniform(-math.pi, math.pi)
        local = np.array([rng.uniform(-0.15, 0.15) * base_size[0] / 2,
                          rng.uniform(-0.15, 0.15) * base_size[1] / 2, 0.0])
    xy = center + rotation @ local
    return np.array([xy[0], xy[1], top + size[2] / 2 + DROP]), base_yaw + yaw


def _rack_region(request: _Request, rack: str) -> str | None:
    """Return where a rack should stand: as stated, else where all its loads ask, else anywhere."""
    if request.workspace[rack] is not None:
        return request.workspace[rack]
    facts = {request.workspace[n] for n in request.loads(rack)} - {None}
    if len(facts) == 1:
        return facts.pop()
    return None if facts else "inworkspace"


def _rack_turn(size: Size) -> float:
    """Return the turn (0 or pi/2) from facing the robot at which a rack in the workspace stands.

    A rack's long sides, whose openings between the legs fit the most, face across the
    workspace (their normals at right angles to the bearing from the base), not toward
    the robot: an object is then pushed in across the table at mid reach. Through a long
    side facing the robot, the last, square push starts nearer the base than the arm
    lowers the gripper to push (``primitives.PUSH_REACH``, 0.25 m): for the container of
    ``problems/salt_in_container.pddl`` every such push the scripted policy considered
    started 0.01-0.25 m from the base (10 scenes), and the pushed object had to cross
    the workspace in front of the base to be lined up.
    """
    return math.pi / 2 if size[1] > size[0] else 0.0


def _rack_point(rng: np.random.Generator, fact: str | None, size: Size) -> np.ndarray:
    """Return a rack centre (x, y) in or beyond the workspace (anywhere for ``None``).

    ``size`` is the rack's footprint as it will stand: its extent along the bearing from
    the base first, across it second.
    """
    if fact == "beyondworkspace":
        low, high = layout.BEYOND_RADIUS[0] + size[0] / 2, layout.BEYOND_RADIUS[1] - 0.02
        high = max(high, low)
    elif fact == "inworkspace":
        low, high = 0.36 + size[0] / 4, layout.WORKSPACE.max_radius - size[0] / 2
        high = max(high, low)
    else:
        low, high = 0.36, layout.BEYOND_RADIUS[1] - 0.02
    radius = rng.uniform(low, high)
    limit = math.asin(min(1.0, max(layout.WORKSPACE.max_abs_y - size[1] / 2, 0.0) / radius))
    angle = rng.uniform(-limit, limit)
    return np.array([radius * math.cos(angle), radius * math.sin(angle)])


def _support_extent(size: Size, yaw: float, direction: np.ndarray) -> float:
    """Return how far a footprint turned by ``yaw`` reaches from its centre along ``direction``."""
    c, s = math.cos(yaw), math.sin(yaw)
    along_x = abs(direction[0] * c + direction[1] * s)
    along_y = abs(-direction[0] * s + direction[1] * c)
    return (along_x * size[0] + along_y * size[1]) / 2


def _beside(attempt: _Attempt, name: str, neighbour: str, yaw: float) -> tuple[np.ndarray, float]:
    """Return a pose for ``name`` on the table at a small gap from placed ``neighbour``."""
    world, rng = attempt.world, attempt.rng
    size = attempt.request.sizes[name]
    center, rotation = bbox_pose(world, neighbour)
    neighbour_yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    gap = rng.uniform(*NEXTTO_GAP)
    fact = attempt.request.workspace[name]
    # Prefer a side of the neighbour on which the object lands in its requested region.
    for _ in range(8):
        angle = rng.uniform(-math.pi, math.pi)
        direction = np.array([math.cos(angle), math.sin(angle)])
        reach = (_support_extent(size, yaw, direction) + gap + _support_extent(
            attempt.request.sizes[neighbour], neighbour_yaw, -direction))
        x, y = center[:2] + reach * direction
        if fact is None or layout.WORKSPACE.contains(x, y) == (fact == "inworkspace"):
            break
    position = np.array([0.0, 0.0, size[2] / 2 + DROP])
    # The footprints are boxes only roughly (an L-shaped hook, a rack's legs), so walk
    # the new object along the direction towards the gap drawn; the pose returned is
    # the last one measured.
    for _ in range(3):
        position[:2] = center[:2] + reach * direction
        set_bbox_pose(world, name, position, yaw)
        measured = distance(world, name, neighbour, 0.5)
        if not math.isfinite(measured):
            break
        reach += gap - measured
    return position, yaw


def _violation(attempt: _Attempt, name: str) -> str | None:
    """Return why the current pose of ``name`` is unacceptable, or ``None``."""
    world, request = attempt.world, attempt.request
    low, high = world.aabb(name)
    (x0, x1), (y0, y1) = layout.TABLE_X, layout.TABLE_Y
    if (low[0] < x0 + _TABLE_MARGIN or high[0] > x1 - _TABLE_MARGIN
            or low[1] < y0 + _TABLE_MARGIN or high[1] > y1 - _TABLE_MARGIN):
        return f"{name} would hang over the table's edge"
    base = request.support[name]
    fact = request.workspace[name]
    if fact is not None:
        center, _ = bbox_pose(world, name)
        inside = layout.WORKSPACE.contains(float(center[0]), float(center[1]))
        if inside != (fact == "inworkspace"):
            return f"({fact} {name}) does not hold"
    points = pybullet.getClosestPoints(world.objects[name].body, world.robot, ROBOT_CLEARANCE,
                                       physicsClientId=world.client)
    if points:
        return f"{name} would touch the robot"
    for other in attempt.placed:
        limit = -0.0005 if other == base else CLEARANCE
        if distance(world, name, other, max(limit, 0.0)) <= limit:
            return f"{name} would collide with {other}"
    if base != TABLE:
        if not on(world, name, base):
            return f"(on {name} {base}) would not be perceived"
        return None
    if name in request.under:
        if not under(world, name, request.under[name]):
            return f"(under {name} {request.under[name]}) would not be perceived"
        return None
    for rack in attempt.placed:
        if request.types[rack] == "rack" and rack != name and _reaches_under(world, name, rack):
            return f"{name} would stand (partly) under rack {rack}"
    lane_problem = _pull_lane_violation(attempt, name)
    if lane_problem:
        return lane_problem
    for other in attempt.table_level():
        if other == name:
            continue
        gap = distance(world, name, other, NEXTTO_DISTANCE + NEXTTO_MARGIN)
        if other in request.beside[name]:
            if gap > NEXTTO_GAP[1] + 0.005:
                return f"(nextto {name} {other}) would not hold"
        elif gap < NEXTTO_DISTANCE + NEXTTO_MARGIN:
            return f"{name} would stand next to {other}"
    return None


def _reaches_under(world: World, name: str, rack: str) -> bool:
    """Return whether any part of ``name``'s footprint is within ``RACK_MARGIN`` of the plate's.

    An object partly under the plate would be neither under the rack nor reachable from
    above: the hand comes down on the plate.
    """
    centre, rotation = bbox_pose(world, name)
    half = np.asarray(world.objects[name].size[:2]) / 2
    outline = np.array([(a, b) for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)])
    points = centre[:2] + (outline * half) @ rotation[:2, :2].T
    return bool(np.any(np.all(footprint_excess(world, rack, points) <= RACK_MARGIN, axis=1)))


def _over_rack(world: World, rack: str, point: np.ndarray, margin: float = 0.02) -> bool:
    return bool(np.all(footprint_excess(world, rack, point) <= margin))


def pull_lane_sides(head: float) -> tuple[float, float]:
    """Return how far a pull sweeps to the left and right of its lane's axis, m.

    Facing away from the robot along the lane: the head's inner face is centred on the
    axis and the head runs to the left, so the handle lies half a head to the right of
    the axis, and the hand gripping it reaches half its length (``HAND_HALF_EXTENTS``)
    beyond that, low enough over a gripped hook to sweep a box.
    """
    return (head / 2 + PULL_LANE_MARGIN,
            head / 2 + HAND_HALF_EXTENTS[1] + PULL_LANE_MARGIN)


def _pull_lane_violation(attempt: _Attempt, name: str) -> str | None:
    """Return why table-level ``name`` would block a pull lane, or have its own blocked.

    Only scenes with a hook have pull lanes, as wide as its longest head needs.
    """
    world, request = attempt.world, attempt.request
    heads = [request.sizes[n][1] for n in request.types if request.types[n] == "hook"]
    if not heads:
        return None
    sides = pull_lane_sides(max(heads))

    def pulled(other: str) -> bool:
        # A rack stated beyond the workspace is fixed: nothing pulls it in.
        return (request.types[other] not in FIXED_TYPES
                and request.workspace.get(other) == "beyondworkspace"
                and request.support.get(other) == TABLE)

    others = [n for n in attempt.placed if n != name and request.types[n] != "hook"]
    if pulled(name):
        centre, _ = bbox_pose(world, name)
        for other in others:
            if blocks_pull_lane(world, other, centre, sides):
                return f"{other} would stand in the way of pulling {name} in"
    if request.types[name] != "hook":
        for other in others:
            if pulled(other) and blocks_pull_lane(world, name, bbox_pose(world, other)[0],
                                                  sides):
                return f"{name} would stand in the way of pulling {other} in"
    return None


def blocks_pull_lane(world: World, obstacle: str, point: np.ndarray,
                     sides: tuple[float, float]) -> bool:
    """Return whether ``obstacle``'s footprint reaches into the pull lane from ``point``.

    The lane runs from the table point ``point`` straight toward the robot's base down
    to ``PULL_LANE_END``, ``sides`` (left, right; see ``pull_lane_sides``) to either
    side of its axis: what a hook and the hand sweep when they drag an object in.
    """
    radius = math.hypot(point[0], point[1])
    outward = np.array([point[0], point[1]]) / max(radius, 1e-9)
    left = np.array([-outward[1], outward[0]])
    along = np.arange(0.0, max(radius - PULL_LANE_END, 0.0) + 1e-9, 0.02)
    across = np.linspace(-sides[1], sides[0], 9)
    lane = (np.asarray(point[:2])[None, None, :] - along[:, None, None] * outward
            + across[None, :, None] * left).reshape(-1, 2)
    return bool(np.any(np.all(footprint_excess(world, obstacle, lane) <= 0.0, axis=1)))


def _place(attempt: _Attempt, name: str) -> str | None:
    """Place ``name`` in a valid pose; return ``None``, or the most common failure."""
    failures: Counter[str] = Counter()
    tries = POSES_PER_RACK if attempt.request.types[name] == "rack" else POSES_PER_OBJECT
    for _ in range(tries):
        position, yaw = _candidate(attempt, name)
        set_bbox_pose(attempt.world, name, position, yaw)
        reason = _violation(attempt, name)
        if reason is None:
            attempt.placed.append(name)
            return None
        failures[reason] += 1
    reason = failures.most_common(1)[0][0]
    return f"no valid pose for {name} in {tries} tries (most often: {reason})"


def _park(world: World, names: list[str]) -> None:
    for index, name in enumerate(names):
        set_bbox_pose(world, name, _PARKING + np.array([3.0 * index, 0.0, 0.0]), 0.0)


def _attempt(world: World, request: _Request, graph: SceneGraph, rng: np.random.Generator,
             order: list[str], settle_seconds: float) -> str | None:
    _park(world, order)
    attempt = _Attempt(world, request, rng)
    for name in order:
        reason = _place(attempt, name)
        if reason is not None:
            return reason
    problems = scene_mismatches(graph, _perceive_request(world, request))
    if problems:
        return "as placed, " + "; ".join(problems)
    world.settle(max_seconds=settle_seconds, tolerance=REST_SPEED)
    moving = sorted(n for n, speed in world.object_speeds().items() if speed >= REST_SPEED)
    if moving:
        return f"{', '.join(moving)} still moving after {settle_seconds:g} s of settling"
    problems = scene_mismatches(graph, _perceive_request(world, request))
    if problems:
        return "after settling, " + "; ".join(problems)
    return None


def generate_scene(
    world: World,
    graph: SceneGraph,
    rng: np.random.Generator,
    max_attempts: int = 20,
    settle_seconds: float = 0.5,
) -> dict[str, SimObject]:
    """Build the scene ``graph`` describes in ``world``, replacing any task objects there.

    Sizes come from the graph (``None`` means :func:`~atr_tamp.sim.objects.default_size`);
    poses are drawn with ``rng``. The scene is accepted only when perception reads
    back the requested graph (:func:`~atr_tamp.sim.perception.scene_mismatches`)
    after settling.

    Args:
        world: The world; its task objects are removed first.
        graph: The requested scene, with a table named ``"table"``.
        rng: Random generator for poses.
        max_attempts: Complete placements tried before giving up.
        settle_seconds: Most simulated time spent settling one attempt, s.

    Returns:
        Every scene object by name: the task objects created (also in
        ``world.objects``) and ``"table"``, a ``SimObject`` for the world's own
        table body, which is not registered in ``world.objects``. After
        :class:`InfeasibleScene` the world holds no task objects.

    Raises:
        InfeasibleScene: If the graph cannot be realised (at once, for a structural
            or geometric reason) or no attempt succeeded.
    """
    world.remove_objects()
    _STATED.pop(world, None)
    request = _check(graph)
    order = _placement_order(request)
    for name in order:
        create_object(world, name, request.types[name], request.sizes[name],
                      _PARKING, 0.0)
    failures: Counter[str] = Counter()
    for _ in range(max_attempts):
        reason = _attempt(world, request, graph, rng, order, settle_seconds)
        if reason is None:
            _STATED[world] = (world.scenes_removed, _stated(request))
            objects = dict(world.objects)
            objects[TABLE] = SimObject(name=TABLE, type="table", size=TABLE_SIZE,
                                       body=world.table)
            return objects
        failures[reason] += 1
    world.remove_objects()
    reason, count = failures.most_common(1)[0]
    raise InfeasibleScene(f"no valid scene in {max_attempts} attempts; most common failure "
                          f"({count}x): {reason}")


# ------------------------------------------------- workspace facts of fixed objects

#: Per world: the ``scenes_removed`` count of the scene generate_scene last built in it,
#: and the workspace facts that scene states for fixed objects.
_STATED: weakref.WeakKeyDictionary[World, tuple[int, dict[str, str]]] = (
    weakref.WeakKeyDictionary())


def _stated(request: _Request) -> dict[str, str]:
    return {name: fact for name, fact in request.workspace.items()
            if fact is not None and request.types[name] in FIXED_TYPES}


def fixed_workspace_fact(world: World, name: str) -> str:
    """Return ``"inworkspace"`` or ``"beyondworkspace"`` for a fixed object as it stands.

    A rack is in the workspace when its bounding-box centre lies in ``layout.WORKSPACE``
    and it is on the table top, the rule perception applies to a movable object; the
    table, whose top holds the workspace, is always in it.

    Raises:
        KeyError: If ``name`` is neither ``"table"`` nor an object of the world.
    """
    if name == TABLE:
        return "inworkspace"
    obj = world.objects[name]
    center, _ = bbox_pose(world, name)
    inside = (layout.WORKSPACE.contains(float(center[0]), float(center[1]))
              and not off_table(world, obj.name))
    return "inworkspace" if inside else "beyondworkspace"


def stated_workspace_facts(world: World) -> dict[str, str]:
    """Return the workspace facts the generated scene states for fixed objects, by name.

    The scene is the one :func:`generate_scene` last built in ``world``; the result is
    empty when it states none, or once that scene is gone (the world was reset or its
    objects removed).
    """
    count, facts = _STATED.get(world, (None, {}))
    if count != world.scenes_removed:
        return {}
    return {name: fact for name, fact in facts.items()
            if name == TABLE or name in world.objects}


def _with_fixed_facts(world: World, graph: SceneGraph, names) -> SceneGraph:
    for name in names:
        if name in graph:
            graph.set_workspace(name, fixed_workspace_fact(world, name))
    return graph


def _perceive_request(world: World, request: _Request) -> SceneGraph:
    return _with_fixed_facts(world, perceive(world), _stated(request))


def perceive_generated(world: World) -> SceneGraph:
    """Return the perceived scene graph, with the stated fixed objects' workspace facts.

    Those are the fixed objects whose fact the generated scene states (see
    :func:`stated_workspace_facts`), each read as it stands now
    (:func:`fixed_workspace_fact`). For a scene that states none, or a world not built
    by :func:`generate_scene`, this is :func:`~atr_tamp.sim.perception.perceive`'s graph.
    """
    return _with_fixed_facts(world, perceive(world), stated_workspace_facts(world))
