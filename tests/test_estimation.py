"""Perception's estimates of the objects: from the segmented points, near the truth."""

import math

import numpy as np
import pytest

from atr_tamp.sim.env import SkillEnv
from atr_tamp.sim.estimation import estimate_object
from atr_tamp.sim.objects import bbox_pose, create_object
from atr_tamp.sim.perception import Camera, segmented_point_clouds
from atr_tamp.sim.world import World


@pytest.fixture(scope="module")
def estimates():
    """Estimates against the truth on 12 generated scenes of each skill (seeded)."""
    rows = []
    for skill in ("place-onto", "push-under", "pull-with"):
        env = SkillEnv(skill, points_per_object=16)
        try:
            for seed in range(12):
                env.reset(seed=seed)
                for name, obj in env.world.objects.items():
                    if name not in env.view.objects:
                        continue
                    centre, rotation = bbox_pose(env.world, name)
                    seen_centre, seen_rotation = env.view.frame(name)
                    rows.append((obj.type, obj.size, env.view.objects[name].size,
                                 centre, seen_centre, rotation, seen_rotation))
        finally:
            env.close()
    return rows


def _yaw(rotation):
    return math.atan2(rotation[1, 0], rotation[0, 0])


def test_centres_and_sizes_are_within_a_centimetre(estimates):
    errors = np.array([np.linalg.norm(seen - centre) for _, _, _, centre, seen, _, _ in estimates])
    assert len(estimates) > 60
    assert np.median(errors) < 0.006 and np.percentile(errors, 90) < 0.01
    footprint, height = [], []
    for type_, size, seen_size, *_ in estimates:
        if type_ in ("box", "container", "rack"):  # a box's x and y may come swapped
            footprint.append(np.abs(np.subtract(sorted(seen_size[:2]), sorted(size[:2]))).max())
        else:
            footprint.append(np.abs(np.subtract(seen_size[:2], size[:2])).max())
        height.append(abs(seen_size[2] - size[2]))
    # An object partly hidden behind another is seen smaller: 9 in 10 within 1 cm.
    assert np.percentile(footprint, 90) < 0.01 and np.percentile(height, 90) < 0.006


def test_a_hook_s_frame_is_its_own_handle_toward_its_head(estimates):
    hooks = [(rotation, seen) for type_, _, _, _, _, rotation, seen in estimates
             if type_ == "hook"]
    assert hooks
    for rotation, seen in hooks:
        # Whole turns count: the head's side is told apart from the handle's free end.
        assert abs(math.remainder(_yaw(seen) - _yaw(rotation), 2 * math.pi)) < math.radians(3)


def test_box_headings_are_within_a_few_degrees_modulo_a_quarter_turn(estimates):
    errors = [abs(math.remainder(_yaw(seen) - _yaw(rotation), math.pi / 2))
              for type_, _, _, _, _, rotation, seen in estimates
              if type_ in ("box", "rack", "container")]
    assert np.median(errors) < math.radians(2) and np.percentile(errors, 90) < math.radians(5)


def test_an_object_stacked_on_another_stands_on_its_estimated_top():
    with World(seed=0) as world:
        create_object(world, "sugar", "box", (0.08, 0.05, 0.10), (0.5, 0.0, 0.05), 0.3)
        create_object(world, "cream", "box", (0.05, 0.05, 0.08), (0.5, 0.0, 0.14), 0.3)
        world.settle()
        clouds = segmented_point_clouds(world, Camera(), 16)
        below = estimate_object("sugar", "box", clouds.pixel_points["sugar"], 0.0)
        top = below.centre[2] + below.size[2] / 2
        above = estimate_object("cream", "box", clouds.pixel_points["cream"], top)
        assert above.centre[2] - above.size[2] / 2 == pytest.approx(top)
        assert above.size[2] == pytest.approx(0.08, abs=0.006)
        assert estimate_object("nothing", "box", np.zeros((3, 3)), 0.0) is None


def test_the_skill_acts_on_perception_not_on_the_simulator():
    env = SkillEnv("place-onto", points_per_object=16)
    try:
        observation, _ = env.reset(seed=5)
        assert env.view.perceived
        # The task vector's sizes are the estimates, not the simulator's.
        scene = env._scene
        for name in env.view.objects:
            assert scene.size(name) == env.view.objects[name].size
            assert scene.size(name) != env.world.objects[name].size
        assert env.view.truth.objects[env.task.i].size == env.world.objects[env.task.i].size
    finally:
        env.close()
