"""Procedural generation M(w) and perception: scene graph -> PyBullet -> scene graph."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from atr_tamp.scene_graph import EnvironmentContext, SceneGraph, from_pddl_problem
from atr_tamp.sim.generate import (
    InfeasibleScene,
    blocks_pull_lane,
    check_realisable,
    generate_scene,
    pull_lane_sides,
)
from atr_tamp.sim.objects import TABLE_SIZE, bbox_pose, create_object, default_size
from atr_tamp.sim.perception import (
    Camera,
    beyondworkspace,
    inworkspace,
    nextto,
    off_table,
    on,
    perceive,
    scene_mismatches,
    segmented_point_clouds,
    under,
)
from atr_tamp.sim.world import World

REPO = Path(__file__).resolve().parent.parent
PROBLEMS = sorted((REPO / "problems").rglob("*.pddl"))
PRODUCTS = ("sugar", "yogurt", "cream", "milk", "icecream", "pasta", "salt")


def start_scene(path: Path) -> SceneGraph:
    return from_pddl_problem(path.read_text(), str(path)).start


def with_sizes(graph: SceneGraph, world: World) -> SceneGraph:
    """Return ``graph`` with every size filled in from the world."""
    full = SceneGraph()
    for name, type_ in graph.objects().items():
        size = TABLE_SIZE if name == "table" else world.objects[name].size
        full.add_object(name, type_, size, graph.workspace(name))
    for relation, a, b in graph.relations():
        full.add_relation(relation, a, b)
    return full


# ------------------------------------------------------------------- round trips


def test_salt_in_container_is_perceived_back_equal(world: World) -> None:
    graph = start_scene(REPO / "problems" / "salt_in_container.pddl")
    objects = generate_scene(world, graph, np.random.default_rng(0))
    assert set(objects) == set(graph.objects())
    assert objects["table"].body == world.table and "table" not in world.objects
    assert perceive(world) == with_sizes(graph, world)


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.stem)
def test_every_shipped_problem_is_realised(world: World, path: Path) -> None:
    graph = start_scene(path)
    generate_scene(world, graph, np.random.default_rng(1))
    assert scene_mismatches(graph, perceive(world)) == []


def test_generation_replaces_the_previous_scene(world: World) -> None:
    generate_scene(world, start_scene(REPO / "problems" / "unstack_and_store.pddl"),
                   np.random.default_rng(2))
    graph = start_scene(REPO / "problems" / "single_step" / "pull-with" / "salt_with_hook.pddl")
    generate_scene(world, graph, np.random.default_rng(2))
    assert set(world.objects) == {"hook", "salt"}


def test_requested_nextto_is_perceived_both_ways(world: World) -> None:
    graph = SceneGraph()
    graph.add_object("table", "table")
    for name in ("milk", "sugar", "yogurt"):
        graph.add_object(name, "box", workspace="inworkspace")
        graph.add_relation("on", name, "table")
    graph.add_relation("nextto", "milk", "sugar")
    generate_scene(world, graph, np.random.default_rng(3))
    seen = perceive(world)
    assert seen.has("nextto", "milk", "sugar") and seen.has("nextto", "sugar", "milk")
    assert not seen.relations("nextto") - {("nextto", "milk", "sugar"), ("nextto", "sugar", "milk")}
    assert nextto(world, "milk", "sugar") and nextto(world, "sugar", "milk")
    assert not nextto(world, "milk", "yogurt")


def random_feasible_graph(rng: np.random.Generator) -> SceneGraph | None:
    """Draw a table and up to five objects with random, physically sensible relations.

    Each object rests on one support (the table, the rack's plate, into the container,
    or onto a box or can that carries nothing yet); an object standing on the table
    may be under the rack (when it fits) or next to another; workspace facts follow
    each stack's base. Return ``None`` for the rare draw that ``check_realisable``
    rejects.
    """
    pool = ["rack", "container", "hook", *PRODUCTS]
    names = [pool[i] for i in sorted(rng.choice(len(pool), rng.integers(1, 6), replace=False))]
    types = {n: n if n in ("rack", "container", "hook") else
             ("can" if n == "salt" else "box") for n in names}
    graph = SceneGraph()
    graph.add_object("table", "table")
    support: dict[str, str] = {}
    carrying: set[str] = set()
    for name in names:
        size = None
        if rng.random() < 0.5:
            scale = rng.uniform(0.9, 1.1, 3)
            scale[1] = scale[0] if types[name] == "can" else scale[1]
            size = tuple(np.round(np.array(default_size(types[name], name)) * scale, 3))
        graph.add_object(name, types[name], size)
        options = ["table"] * 5
        if types[name] != "rack":
            options += ["rack"] * 2 if "rack" in support and types[name] != "container" else []
            if "container" in support and types[name] in ("box", "can"):
                options += ["container"] * 2
            if types[name] in ("box", "can"):
                options += [m for m in support if types[m] in ("box", "can") and m not in carrying]
        base = options[rng.integers(len(options))]
        support[name] = base
        carrying.add(base)
        graph.add_relation("on", name, base)

    def root(name: str) -> str:
        while support[name] != "table":
            name = support[name]
        return name

    standing = [n for n in names if support[n] == "table" and types[n] != "rack"]
    facts = {n: "inworkspace" if rng.random() < 0.8 else "beyondworkspace" for n in standing}
    facts["rack"] = "inworkspace"
    for name in standing:
        if "rack" in support and rng.random() < 0.25:
            graph.add_relation("under", name, "rack")
            try:
                check_realisable(graph)
                facts[name] = "inworkspace"
            except InfeasibleScene:
                graph.remove_relation("under", name, "rack")
    for name in names:
        if types[name] != "rack":
            graph.set_workspace(name, facts[root(name)])
    free = [n for n in names if support[n] == "table" and not graph.targets("under", n)]
    for i, a in enumerate(free):
        for b in free[i + 1:]:
            if rng.random() < 0.15 and facts[a] == facts[b]:
                graph.add_relation("nextto", *((a, b) if rng.random() < 0.5 else (b, a)))
    try:
        check_realisable(graph)
    except InfeasibleScene:
        return None
    return graph


def round_trip_rate(world: World, count: int, seed: int) -> tuple[float, float, list]:
    rng = np.random.default_rng(seed)
    graphs = []
    while len(graphs) < count:
        graph = random_feasible_graph(rng)
        if graph is not None:
            graphs.append(graph)
    failures = []
    start = time.perf_counter()
    for graph in graphs:
        try:
            generate_scene(world, graph, rng)
        except InfeasibleScene as error:
            failures.append((graph, error))
            continue
        problems = scene_mismatches(graph, perceive(world))
        if problems:
            failures.append((graph, problems))
    seconds = (time.perf_counter() - start) / count
    return 1.0 - len(failures) / count, seconds, failures


def test_random_feasible_graphs_round_trip(world: World) -> None:
    rate, seconds, failures = round_trip_rate(world, 30, seed=7)
    print(f"round trip: {rate:.1%} of 30 random graphs, {seconds * 1e3:.1f} ms per scene")
    assert rate >= 0.9, failures


def test_random_feasible_graphs_round_trip_at_scale(world: World) -> None:
    rate, seconds, failures = round_trip_rate(world, 500, seed=11)
    print(f"round trip: {rate:.1%} of 500 random graphs, {seconds * 1e3:.1f} ms per scene")
    assert rate >= 0.99, failures[:5]


# ------------------------------------------------------------------- infeasible


def scene(*atoms: tuple[str, ...], sizes: dict | None = None) -> SceneGraph:
    types = {"table": "table", "rack": "rack", "salt": "can", "container": "container",
             "hook": "hook"}
    graph = SceneGraph()
    names = sorted({name for atom in atoms for name in atom[1:]} | {"table"})
    for name in names:
        graph.add_object(name, types.get(name, "box"), (sizes or {}).get(name))
    for atom in atoms:
        graph.add_relation(*atom)
    return graph


@pytest.mark.parametrize(
    ("graph", "words"),
    [
        (scene(("on", "table", "salt"), ("on", "salt", "table")), ["table", "salt"]),
        (scene(*[("on", f"box{i}", "cream") for i in range(5)], ("on", "cream", "table")),
         ["5 objects", "cream", "at most one"]),
        (scene(("on", "rack", "table"), ("on", "milk", "table"), ("under", "milk", "rack"),
               sizes={"milk": (0.06, 0.06, 0.2)}),
         ["milk", "0.2 m tall", "under rack"]),
        (scene(("on", "rack", "sugar"), ("on", "sugar", "table")), ["rack", "sugar", "fixed"]),
        (scene(("on", "salt", "hook"), ("on", "hook", "table")), ["salt", "hook"]),
        (scene(("on", "sugar", "milk"), ("on", "milk", "sugar")), ["cycle"]),
        (scene(("on", "salt", "table"), ("on", "container", "table"),
               ("nextto", "salt", "table")), ["nextto salt table"]),
        (scene(("nextto", "salt", "milk"), ("on", "milk", "table")), ["salt rests on nothing"]),
        (scene(("on", "sugar", "container"), ("on", "container", "table"),
               sizes={"sugar": (0.185, 0.185, 0.05)}),
         ["sugar", "container"]),
    ],
    ids=["table-on-salt", "five-on-one", "too-tall-for-rack", "rack-on-box", "on-hook",
         "on-cycle", "nextto-table", "no-support", "container-too-small"],
)
def test_infeasible_scenes_are_refused_with_a_reason(world: World, graph: SceneGraph,
                                                     words: list[str]) -> None:
    with pytest.raises(InfeasibleScene) as caught:
        generate_scene(world, graph, np.random.default_rng(0))
    for word in words:
        assert word in caught.value.reason
    assert isinstance(caught.value, ValueError)
    assert world.objects == {}


def test_crowded_scene_fails_after_bounded_attempts(world: World) -> None:
    # Five large containers cannot all stand pairwise next to each other.
    graph = SceneGraph()
    graph.add_object("table", "table")
    names = [f"container_{i}" for i in range(5)]
    for name in names:
        graph.add_object(name, "container", (0.3, 0.35, 0.1), "beyondworkspace")
        graph.add_relation("on", name, "table")
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            graph.add_relation("nextto", a, b)
    start = time.perf_counter()
    with pytest.raises(InfeasibleScene, match="no valid scene in 3 attempts"):
        generate_scene(world, graph, np.random.default_rng(0), max_attempts=3)
    assert time.perf_counter() - start < 5.0


def test_objects_beyond_the_workspace_keep_their_pull_lane_clear(world: World) -> None:
    # A rack in the workspace and two boxes beyond it: the hook must be able to drag
    # each box straight toward the robot, so no rack stands in its lane.
    graph = SceneGraph()
    graph.add_object("table", "table")
    graph.add_object("rack", "rack", (0.30, 0.16, 0.22))
    graph.add_relation("on", "rack", "table")
    graph.add_object("hook", "hook", (0.30, 0.15, 0.02), "inworkspace")
    graph.add_relation("on", "hook", "table")
    for name in ("yogurt", "pasta"):
        graph.add_object(name, "box", None, "beyondworkspace")
        graph.add_relation("on", name, "table")
    for seed in range(6):
        generate_scene(world, graph, np.random.default_rng(seed))
        for name in ("yogurt", "pasta"):
            position, _ = world.pose(name)
            assert not blocks_pull_lane(world, "rack", position, pull_lane_sides(0.15))
    # The lane test itself: a point straight behind the rack is blocked.
    rack_centre, _ = world.pose("rack")
    behind = rack_centre * (0.80 / np.linalg.norm(rack_centre[:2]))
    assert blocks_pull_lane(world, "rack", behind, pull_lane_sides(0.15))


def _long_axis_off_bearing(world: World, name: str) -> float:
    """Return the angle between a rack's long axis and its bearing from the base, rad."""
    centre, rotation = bbox_pose(world, name)
    axis = rotation[:2, int(np.argmax(world.objects[name].size[:2]))]
    bearing = centre[:2] / np.linalg.norm(centre[:2])
    return float(np.arccos(min(1.0, abs(float(axis @ bearing)))))


@pytest.mark.parametrize("size", [(0.22, 0.40, 0.13), (0.30, 0.16, 0.22)])
def test_a_rack_in_the_workspace_faces_across_it(world: World, size: tuple) -> None:
    # Its long sides, the widest openings between its legs, face across the workspace
    # (the long axis points away from the robot), whichever of x and y is the longer.
    graph = SceneGraph()
    graph.add_object("table", "table")
    graph.add_object("rack", "rack", size)
    graph.add_relation("on", "rack", "table")
    for seed in range(4):
        generate_scene(world, graph, np.random.default_rng(seed))
        assert _long_axis_off_bearing(world, "rack") < 0.4
        radius = np.linalg.norm(world.pose("rack")[0][:2])
        assert radius - max(size[:2]) / 2 > 0.2  # the near end clear of the base


def test_a_rack_beyond_the_workspace_faces_the_robot(world: World) -> None:
    graph = SceneGraph()
    graph.add_object("table", "table")
    graph.add_object("rack", "rack", (0.22, 0.40, 0.13))
    graph.add_relation("on", "rack", "table")
    graph.add_object("milk", "box", None, "beyondworkspace")
    graph.add_relation("on", "milk", "rack")
    for seed in range(3):
        generate_scene(world, graph, np.random.default_rng(seed))
        assert _long_axis_off_bearing(world, "rack") > np.pi / 2 - 0.4


# ------------------------------------------------------------------- classifiers


def test_classifiers_read_a_hand_built_scene(world: World) -> None:
    world.reset(seed=0)
    rack = default_size("rack")
    create_object(world, "rack", "rack", rack, (0.45, 0.0, rack[2] / 2))
    create_object(world, "salt", "can", None, (0.45, 0.05, 0.051))
    create_object(world, "sugar", "box", None, (0.45, -0.35, 0.051))
    create_object(world, "cream", "box", None, (0.45, -0.35, 0.142))
    create_object(world, "milk", "box", None, (0.45, -0.26, 0.0485))
    create_object(world, "yogurt", "box", None, (0.9, 0.1, 0.036))
    world.settle()
    assert under(world, "salt", "rack") and on(world, "salt", "table")
    assert not under(world, "sugar", "rack") and not under(world, "cream", "rack")
    assert on(world, "cream", "sugar") and not on(world, "cream", "table")
    assert on(world, "rack", "table") and not on(world, "table", "rack")
    assert nextto(world, "milk", "sugar") and nextto(world, "sugar", "milk")
    assert not nextto(world, "cream", "milk")  # the cream is stacked, not on the table
    assert not nextto(world, "salt", "rack")  # what is under the rack is beside nothing
    assert inworkspace(world, "salt") and not beyondworkspace(world, "salt")
    assert beyondworkspace(world, "yogurt") and not inworkspace(world, "yogurt")
    assert not inworkspace(world, "rack") and not beyondworkspace(world, "rack")
    graph = perceive(world)
    assert graph.workspace("rack") is None and graph.size("table") == TABLE_SIZE
    assert graph.targets("on", "cream") == ("sugar",)


def test_an_object_fallen_below_the_workspace_is_beyond_it(world: World) -> None:
    # The table is a slab with nothing under it, so what falls off keeps falling; straight
    # below the workspace it is still out of the arm's reach.
    world.reset(seed=0)
    create_object(world, "salt", "can", None, (0.45, 0.05, 0.051))
    create_object(world, "milk", "box", None, (0.45, -0.2, -0.4))
    assert not off_table(world, "salt") and off_table(world, "milk")
    assert inworkspace(world, "salt")
    assert beyondworkspace(world, "milk") and not inworkspace(world, "milk")
    assert perceive(world).workspace("milk") == "beyondworkspace"


def test_scene_mismatches_names_what_differs() -> None:
    requested = scene(("on", "salt", "table"), ("on", "milk", "table"), ("nextto", "salt", "milk"))
    perceived = scene(("on", "salt", "milk"), ("on", "milk", "table"))
    problems = scene_mismatches(requested, perceived)
    assert "(on salt table) requested but not perceived" in problems
    assert "(on salt milk) perceived but not requested" in problems
    assert "(nextto milk salt) requested but not perceived" in problems


# ------------------------------------------------------------------ point clouds


@pytest.fixture
def salt_scene(world: World) -> World:
    generate_scene(world, start_scene(REPO / "problems" / "salt_in_container.pddl"),
                   np.random.default_rng(0))
    return world


def test_point_clouds_have_a_fixed_shape_and_lie_on_their_objects(salt_scene: World) -> None:
    camera = Camera.from_context(EnvironmentContext())
    start = time.perf_counter()
    clouds = segmented_point_clouds(salt_scene, camera, 128, np.random.default_rng(0))
    print(f"point clouds rendered in {(time.perf_counter() - start) * 1e3:.1f} ms")
    assert set(clouds) == {"table", *salt_scene.objects}
    for name, points in clouds.items():
        assert points.shape == (128, 3)
        assert clouds.visible[name] and clouds.pixels[name] > 0
        if name == "table":
            continue
        low, high = salt_scene.aabb(name)
        inside = np.all((points >= low - 0.01) & (points <= high + 0.01), axis=1)
        assert inside.mean() >= 0.95, name


def test_point_noise_changes_the_clouds(salt_scene: World) -> None:
    clean = segmented_point_clouds(salt_scene, Camera.from_context(EnvironmentContext()), 64,
                                   np.random.default_rng(5))
    noisy_context = EnvironmentContext(point_noise=0.01)
    noisy = segmented_point_clouds(salt_scene, Camera.from_context(noisy_context), 64,
                                   np.random.default_rng(5))
    for name in clean:
        difference = noisy[name] - clean[name]
        assert 0.007 < difference.std() < 0.013, name
    again = segmented_point_clouds(salt_scene, Camera.from_context(noisy_context), 64,
                                   np.random.default_rng(5))
    assert all(np.array_equal(again[name], noisy[name]) for name in noisy)


def test_an_unseen_object_gets_a_zero_cloud(salt_scene: World) -> None:
    # A camera looking up at the sky sees nothing.
    context = EnvironmentContext(camera_position=(0.5, 0.0, 1.5), camera_target=(0.5, 0.0, 3.0))
    clouds = segmented_point_clouds(salt_scene, Camera.from_context(context), 32)
    for name, points in clouds.items():
        assert not clouds.visible[name]
        assert points.shape == (32, 3) and not points.any()
