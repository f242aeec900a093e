"""The procedural objects of atr_tamp.sim.objects: shapes, sizes, ranges, dynamics."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from atr_tamp.sim import layout
from atr_tamp.sim.objects import (
    DEFAULT_SIZES,
    KNOWN_OBJECTS,
    SIZE_RANGES,
    bbox_pose,
    create_object,
    default_size,
    sample_size,
)
from atr_tamp.sim.perception import on, perceive
from atr_tamp.sim.world import World
from atr_tamp.vocabulary import OBJECT_TYPES

BUILDABLE = ("rack", "container", "hook", "box", "can")


@pytest.fixture
def empty(world: World) -> World:
    world.reset(seed=0)
    return world


def in_range(type_: str, size) -> bool:
    low, high = SIZE_RANGES[type_]
    return all(lo - 1e-9 <= v <= hi + 1e-9 for lo, v, hi in zip(low, size, high, strict=True))


@pytest.mark.parametrize("type_", BUILDABLE)
def test_every_type_builds_with_its_bounding_box(empty: World, type_: str) -> None:
    size = default_size(type_)
    obj = create_object(empty, type_, type_, size, (0.5, 0.1, size[2] / 2), yaw=0.0)
    assert empty.objects[type_] is obj
    assert obj.type == type_ and obj.size == size
    low, high = empty.aabb(type_)
    np.testing.assert_allclose(high - low, size, atol=1e-6)
    center, _ = bbox_pose(empty, type_)
    np.testing.assert_allclose(center, (0.5, 0.1, size[2] / 2), atol=1e-9)


def test_yaw_turns_the_bounding_box(empty: World) -> None:
    create_object(empty, "pasta", "box", None, (0.5, 0.0, 0.1), yaw=np.pi / 2)
    low, high = empty.aabb("pasta")
    x, y, z = default_size("box", "pasta")
    np.testing.assert_allclose(high - low, (y, x, z), atol=1e-6)


def test_default_and_sampled_sizes_lie_in_their_ranges() -> None:
    assert set(SIZE_RANGES) == set(OBJECT_TYPES) == set(DEFAULT_SIZES)
    for type_, size in DEFAULT_SIZES.items():
        assert in_range(type_, size), type_
    for name, (type_, size) in KNOWN_OBJECTS.items():
        assert default_size(type_, name) == size
        assert default_size(type_, f"{name}_2") == size
        assert in_range(type_, size), name
    assert default_size("box", "unknown") == DEFAULT_SIZES["box"]
    rng = np.random.default_rng(0)
    for type_ in OBJECT_TYPES:
        for _ in range(50):
            size = sample_size(type_, rng)
            assert in_range(type_, size), (type_, size)
            if type_ == "can":
                assert size[0] == size[1]


def test_ranges_reach_infeasible_sizes() -> None:
    # A box can be too tall to pass under the default rack's plate ...
    _, box_high = SIZE_RANGES["box"]
    assert box_high[2] > DEFAULT_SIZES["rack"][2] - 0.02
    # ... and a hook too short to reach across the band beyond the workspace.
    hook_low, _ = SIZE_RANGES["hook"]
    assert hook_low[0] < layout.BEYOND_RADIUS[1] - layout.WORKSPACE.max_radius


def test_rack_is_fixed(empty: World) -> None:
    rack = create_object(empty, "rack", "rack", None, (0.5, 0.0, 0.065), yaw=0.3)
    assert pybullet.getDynamicsInfo(rack.body, -1, physicsClientId=empty.client)[0] == 0.0
    before = empty.pose("rack")
    create_object(empty, "milk", "box", None, (0.5, 0.0, 0.30))
    empty.step(240)
    after = empty.pose("rack")
    np.testing.assert_allclose(after[0], before[0], atol=1e-9)
    np.testing.assert_allclose(after[1], before[1], atol=1e-9)
    assert on(empty, "milk", "rack") and on(empty, "rack", "table")


def test_boxes_weigh_a_grocery_weight(empty: World) -> None:
    for name, (type_, size) in KNOWN_OBJECTS.items():
        obj = create_object(empty, name, type_, size, (0.5, 0.0, 1.0))
        mass = pybullet.getDynamicsInfo(obj.body, -1, physicsClientId=empty.client)[0]
        assert 0.1 <= mass <= 0.4, name


def test_container_interior_is_open(empty: World) -> None:
    size = DEFAULT_SIZES["container"]
    create_object(empty, "container", "container", size, (0.5, 0.0, size[2] / 2 + 0.001))
    create_object(empty, "cream", "box", None, (0.5, 0.02, 0.2), yaw=0.4)
    empty.settle(max_seconds=2.0)
    low, high = empty.aabb("cream")
    container_low, container_high = empty.aabb("container")
    assert np.all(low[:2] > container_low[:2]) and np.all(high[:2] < container_high[:2])
    assert low[2] < container_low[2] + 0.02
    graph = perceive(empty)
    assert graph.has("on", "cream", "container")
    assert graph.has("on", "container", "table")


def test_hook_has_a_handle_and_a_head(empty: World) -> None:
    hook = create_object(empty, "hook", "hook", (0.3, 0.15, 0.02), (0.5, 0.0, 0.011))
    assert set(hook.parts) == {"handle", "head"}
    assert hook.properties["handle_length"] == 0.3 and hook.properties["head_length"] == 0.15
    client = empty.client
    low, high = (np.array(v) for v in pybullet.getAABB(hook.body, hook.parts["handle"],
                                                        physicsClientId=client))
    np.testing.assert_allclose(high - low, (0.3, 0.02, 0.02), atol=1e-6)
    low, high = (np.array(v) for v in pybullet.getAABB(hook.body, hook.parts["head"],
                                                        physicsClientId=client))
    np.testing.assert_allclose(high - low, (0.02, 0.13, 0.02), atol=1e-6)
    # The head sits at the handle's +x end and reaches towards +y.
    assert low[0] == pytest.approx(0.5 + 0.15 - 0.02)
    empty.settle(max_seconds=1.0)
    assert perceive(empty).has("on", "hook", "table")


def test_create_object_rejects_bad_requests(empty: World) -> None:
    with pytest.raises(ValueError, match="table is part of the world"):
        create_object(empty, "table", "table", None, (0, 0, 0))
    with pytest.raises(ValueError, match="round"):
        create_object(empty, "salt", "can", (0.05, 0.06, 0.1), (0.5, 0, 0.05))
    with pytest.raises(ValueError, match="thickness"):
        create_object(empty, "hook", "hook", (0.3, 0.03, 0.04), (0.5, 0, 0.05))
    with pytest.raises(ValueError, match="positive"):
        create_object(empty, "sugar", "box", (0.05, 0.0, 0.1), (0.5, 0, 0.05))
    create_object(empty, "sugar", "box", None, (0.5, 0, 0.05))
    with pytest.raises(ValueError, match="already holds"):
        create_object(empty, "sugar", "box", None, (0.6, 0, 0.05))
    with pytest.raises(ValueError, match="unknown object type"):
        default_size("bowl")


def test_sample_size_draws_the_numbers_a_uniform_draw_over_the_range_gives():
    for type_, (low, high) in SIZE_RANGES.items():
        ours, theirs = np.random.default_rng(3), np.random.default_rng(3)
        for _ in range(200):
            expected = np.round(theirs.uniform(low, high), 3)
            if type_ == "can":
                expected[1] = expected[0]
            assert sample_size(type_, ours) == tuple(float(v) for v in expected)
