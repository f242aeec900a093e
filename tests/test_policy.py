import numpy as np
import pytest
import torch
from conftest import BUILTIN_SKILLS

from atr_tamp.policy import CheckpointMismatch, PointCloudPolicy, PolicyConfig, load_policy
from atr_tamp.skill import get_skill
from atr_tamp.train import TrainConfig

pytestmark = pytest.mark.usefixtures("torch_single_thread")
SMALL = PolicyConfig(point_widths=(16, 32), object_width=32, scene_width=16,
                     head_widths=(64,))


def _obs(rng, points=16, length=None):
    length = PointCloudPolicy("place-onto", points).scene_length if length is None else length
    mask = np.array([1, 1, 1, 0, 0, 0], dtype=np.int8)
    cloud = rng.normal(0, 0.1, (6, points, 3)).astype(np.float32) * mask[:, None, None]
    return {"points": cloud, "mask": mask, "targets": np.array([1, 2]),
            "scene": rng.normal(0, 1, length).astype(np.float32)}


def _policy(skill="place-onto", points=16):
    torch.manual_seed(0)
    return PointCloudPolicy(skill, points, SMALL)


def test_shapes_and_bounds():
    rng = np.random.default_rng(0)
    for skill in BUILTIN_SKILLS:
        bounds = get_skill(skill).bounds
        policy = _policy(skill)
        gen = torch.Generator().manual_seed(0)
        for deterministic in (True, False):
            for _ in range(20):
                action = policy.act(_obs(rng), deterministic=deterministic, generator=gen)
                assert action.shape == (6,)
                assert bounds.contains(action)
    from atr_tamp.policy import batch_observations

    batch = batch_observations([_obs(rng) for _ in range(4)])
    mean, log_std = _policy()(batch)
    assert mean.shape == log_std.shape == (4, 6)
    assert _policy().log_prob(batch, torch.zeros(4, 6)).shape == (4,)


def test_empty_slots_do_not_change_the_output():
    from atr_tamp.policy import batch_observations

    rng = np.random.default_rng(3)
    observations = [_obs(rng) for _ in range(3)]
    for obs in observations:
        obs["mask"][4:] = 0
        obs["points"][4:] = 0.0
    batch = batch_observations(observations)
    noisy = dict(batch, points=batch["points"].clone())
    noisy["points"][:, 4:] = torch.randn_like(noisy["points"][:, 4:])
    policy = _policy()
    for clean, filled in zip(policy(batch), policy(noisy), strict=True):
        torch.testing.assert_close(clean, filled, rtol=0, atol=0)


def test_pooled_features_have_the_dense_max_pools_values_and_gradients():
    """The learning step back-propagates through each feature's winning point only."""
    # In float64: the two backward passes sum the same terms in another order, which in
    # float32 differs by up to 1e-5 relative on some CPUs (seen on an AMD EPYC).
    policy = _policy().double()
    clouds = torch.randn(7, 16, 6, generator=torch.Generator().manual_seed(4),
                         dtype=torch.float64)

    def dense() -> torch.Tensor:
        return policy.point_mlp(clouds).max(dim=1).values

    def gradients(features: torch.Tensor) -> list[torch.Tensor]:
        policy.zero_grad()
        (features * torch.arange(features.numel()).view_as(features)).sum().backward()
        return [parameter.grad.clone() for parameter in policy.point_mlp.parameters()]

    expected = dense()
    pooled = policy._pooled_features(clouds)
    torch.testing.assert_close(pooled, expected)
    for got, want in zip(gradients(pooled), gradients(dense()), strict=True):
        assert want.abs().max() > 0
        torch.testing.assert_close(got, want)
    with torch.no_grad():
        torch.testing.assert_close(policy._pooled_features(clouds), expected)


def test_bf16_winner_search_pools_a_float32_feature_of_a_nearly_winning_point():
    policy = _policy()
    clouds = torch.randn(40, 64, 6, generator=torch.Generator().manual_seed(5))
    with torch.no_grad():
        per_point = policy.point_mlp(clouds)  # (M, P, F) in float32
    policy.winner_search = "bfloat16"
    pooled = policy._pooled_features(clouds)
    assert pooled.dtype == torch.float32 and pooled.requires_grad
    best = per_point.max(dim=1).values
    # Each value is one of the cloud's own points' float32 features ...
    gaps = (per_point - pooled.detach()[:, None, :]).abs().min(dim=1).values
    assert gaps.max() < 1e-6
    # ... the winner's, or within bf16 rounding of it.
    assert (pooled.detach() <= best + 1e-6).all()
    torch.testing.assert_close(pooled.detach(), best, rtol=2e-2, atol=1e-2)
    assert (pooled.detach() == best).float().mean() > 0.9
    with torch.no_grad():  # acting searches in float32
        torch.testing.assert_close(policy._pooled_features(clouds), best)


def test_sampling_is_reproducible_with_a_generator():
    obs = _obs(np.random.default_rng(1))
    policy = _policy()
    a = policy.act(obs, generator=torch.Generator().manual_seed(3))
    b = policy.act(obs, generator=torch.Generator().manual_seed(3))
    np.testing.assert_array_equal(a, b)


def test_log_prob_rises_when_fitting_a_target_action():
    from atr_tamp.policy import batch_observations

    rng = np.random.default_rng(2)
    policy = _policy()
    batch = batch_observations([_obs(rng) for _ in range(16)])
    target = torch.tensor([[0.05, -0.02, 0.03, 0.1, -0.2, 0.2]]).repeat(16, 1)
    optimizer = torch.optim.Adam(policy.parameters(), lr=3e-3)
    before = policy.log_prob(batch, target).mean().item()
    for _ in range(150):
        loss = -policy.log_prob(batch, target).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    after = policy.log_prob(batch, target).mean().item()
    assert after > before + 5
    action = policy.act(_obs(rng), deterministic=True)
    np.testing.assert_allclose(action, target[0].numpy(), atol=0.03)


def test_checkpoint_round_trip(tmp_path):
    policy = _policy()
    path = policy.save(tmp_path / "p.pt")
    loaded = PointCloudPolicy.load(path, "place-onto", points_per_object=16)
    obs = _obs(np.random.default_rng(4))
    np.testing.assert_array_equal(policy.act(obs, deterministic=True),
                                  loaded.act(obs, deterministic=True))
    assert not list(tmp_path.glob(".*.tmp"))


def test_checkpoint_mismatch_names_the_field(tmp_path):
    path = _policy().save(tmp_path / "p.pt")
    with pytest.raises(CheckpointMismatch, match="skill is 'place-onto', expected 'pull-with'"):
        load_policy(path, "pull-with")
    with pytest.raises(CheckpointMismatch, match="points_per_object is 16, expected 64"):
        load_policy(path, "place-onto", points_per_object=64)
    data = torch.load(path, weights_only=True)
    data["metadata"]["package_version"] = "0.0.1"
    data["metadata"]["task_vector_length"] = 3
    torch.save(data, path)
    with pytest.raises(CheckpointMismatch, match="task_vector_length.*package_version"):
        load_policy(path, "place-onto")
    torch.save({"weights": 1}, path)
    with pytest.raises(CheckpointMismatch, match="not an atr-tamp policy checkpoint"):
        load_policy(path, "place-onto")


def _framed_policy(skill, points, frame):
    """Return a tiny seeded policy that predicts in ``frame``."""
    torch.manual_seed(0)
    return PointCloudPolicy(skill, points, PolicyConfig(
        point_widths=(8,), object_width=8, scene_width=0, head_widths=(8,),
        action_frame=frame))


def _posed_obs(bearing, axis, points=16):
    """Target i at ``bearing`` from the base; j a bar along ``axis``, denser at its +end."""
    obs = _obs(np.random.default_rng(0), points)
    obs["points"][1] = [0.5 * np.cos(bearing), 0.5 * np.sin(bearing), 0.05]
    along = np.concatenate([np.linspace(-0.15, 0.15, points - 6), np.full(6, 0.14)])
    obs["points"][2] = np.stack([0.4 + along * np.cos(axis), along * np.sin(axis),
                                 np.full(points, 0.01)], axis=1)
    return obs


def test_object_frames_follow_the_targets_and_rotate_the_action():
    from atr_tamp.policy import batch_observations

    policy = _framed_policy("pull-with", 16, "objects")
    for bearing, axis in ((0.3, -0.5), (-0.7, 2.0), (1.2, -2.9)):
        yaw = policy.frames(batch_observations([_posed_obs(bearing, axis)]))[0]
        difference = (yaw - torch.tensor([bearing, axis]) + np.pi) % (2 * np.pi) - np.pi
        assert difference.abs().max() < 1e-4
    # A constant action in the frames: turning j turns p_j with it and leaves p_i alone.
    with torch.no_grad():
        policy.mean_out.weight.zero_()
        policy.mean_out.bias.copy_(torch.tensor([0.0, 0.0, 0.0, -0.3, 0.0, 0.0]))
    a = policy.act(_posed_obs(0.0, 0.0), deterministic=True)
    b = policy.act(_posed_obs(0.0, np.pi / 2), deterministic=True)
    np.testing.assert_allclose(a[:3], b[:3], atol=1e-6)
    np.testing.assert_allclose(np.hypot(*a[3:5]), np.hypot(*b[3:5]), atol=1e-5)
    assert abs(a[4]) < 1e-6 and abs(b[3]) < 1e-6 and a[3] < 0 and b[4] < 0
    # log_prob reads world actions: the sampled action is likelier than a turned one.
    batch = batch_observations([_posed_obs(0.0, np.pi / 2)])
    near = policy.log_prob(batch, torch.tensor(b[None], dtype=torch.float32))
    far = policy.log_prob(batch, torch.tensor(a[None], dtype=torch.float32))
    assert near > far


def test_target_frames_point_from_each_target_to_the_other():
    from atr_tamp.policy import batch_observations

    policy = _framed_policy("push-under", 16, "targets")
    obs = _posed_obs(0.0, 0.0)  # i at (0.5, 0), j's centroid at (0.4 + ~0.02, 0)
    obs["points"][1] = [0.45, 0.25, 0.05]
    centre_j = obs["points"][2][:, :2].mean(axis=0)
    toward_j = np.arctan2(centre_j[1] - 0.25, centre_j[0] - 0.45)
    yaw = policy.frames(batch_observations([obs]))[0].numpy()
    difference = (yaw - [toward_j, toward_j + np.pi] + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(difference).max() < 1e-5
    # A constant "behind i, in front of j" action points along the line between them.
    with torch.no_grad():
        policy.mean_out.weight.zero_()
        policy.mean_out.bias.copy_(torch.tensor([-0.3, 0.0, 0.0, 0.4, 0.0, 0.0]))
    action = policy.act(obs, deterministic=True)
    line = np.array([np.cos(toward_j), np.sin(toward_j)])
    assert action[:2] @ line < 0 and action[3:5] @ line < 0  # p_i behind i, p_j toward i
    across = np.array([-line[1], line[0]])
    assert abs(action[:2] @ across) < 1e-5 and abs(action[3:5] @ across) < 1e-5


def test_the_push_frame_starts_behind_i_whatever_its_depth():
    from atr_tamp.policy import batch_observations

    policy = _framed_policy("push-under", 16, "push")
    with torch.no_grad():
        policy.mean_out.weight.zero_()
        policy.mean_out.bias.zero_()  # one constant mean in the frames
    starts = []
    for depth in (0.05, 0.20):
        obs = _posed_obs(0.0, 0.0)  # j near (0.4, 0)
        # i: a square footprint of side ``depth`` centred at (0.6, 0), so j lies along -x.
        grid = np.linspace(-depth / 2, depth / 2, 4)
        obs["points"][1] = [[0.6 + a, b, 0.05] for a in grid for b in grid]
        action = policy.act(obs, deterministic=True)
        # p_i (x) lies behind i's back face (+x side) by the same amount for both depths.
        starts.append(action[0] - depth / 2)
        np.testing.assert_allclose(action[1], 0.0, atol=1e-5)
        frames = policy.frames(batch_observations([obs]))[0]
        assert abs(abs(float(frames[0])) - np.pi) < 0.1  # p_i's x axis points to -x, at j
    np.testing.assert_allclose(starts[0], starts[1], atol=1e-5)


def test_the_edge_frame_ends_the_push_at_js_edge_whatever_its_depth():
    from atr_tamp.policy import batch_observations

    push, edge = (_framed_policy("push-under", 16, frame) for frame in ("push", "edge"))
    ends = []
    for depth in (0.10, 0.30):
        obs = _posed_obs(0.0, 0.0)
        # j: a footprint of depth ``depth`` along x centred at (0.4, 0); i at (0.7, 0).
        grid = np.linspace(-0.5, 0.5, 4)
        obs["points"][2] = [[0.4 + depth * a, 0.2 * b, 0.1] for a in grid for b in grid]
        obs["points"][1] = [[0.7 + 0.05 * a, 0.05 * b, 0.05] for a in grid for b in grid]
        batch = batch_observations([obs])
        (axes, push_shift), (edge_axes, edge_shift) = (p.transforms(batch) for p in (push, edge))
        torch.testing.assert_close(edge_axes, axes)
        torch.testing.assert_close(edge_shift[:, 0], push_shift[:, 0])
        ends.append(edge_shift[0, 1].numpy())
    # p_j's origin on the +x edge of j (facing i), half the depth from j's middle.
    np.testing.assert_allclose(ends, [[0.05, 0.0], [0.15, 0.0]], atol=1e-5)


def test_the_behind_frame_puts_the_head_beyond_i_and_the_grip_clear_of_it_whatever_its_depth():
    from atr_tamp.policy import batch_observations

    handle, behind = (_framed_policy("pull-with", 128, frame) for frame in ("handle", "behind"))
    hook, _, _ = _hook_cloud(0.4, (0.45, -0.25))
    heads, grips = [], []
    for depth in (0.05, 0.25):
        obs = _obs(np.random.default_rng(0), 128)
        obs["points"][2] = hook
        # i: a square footprint of side ``depth`` centred at bearing 0.5 rad, 0.8 m out.
        bearing = 0.5
        grid = np.linspace(-depth / 2, depth / 2, 8)
        square = np.array([[a, b] for a in grid for b in grid])
        c, s = np.cos(bearing), np.sin(bearing)
        flat = square @ np.array([[c, s], [-s, c]]) + 0.8 * np.array([c, s])
        obs["points"][1] = np.concatenate([np.tile(flat, (2, 1)), np.full((128, 1), 0.05)], 1)
        batch = batch_observations([obs])
        (axes, plain), (behind_axes, shifted) = (p.transforms(batch) for p in (handle, behind))
        torch.testing.assert_close(behind_axes, axes)
        along_bearing = np.array([c, s])
        handle_x = axes[0, 1, :, 0].numpy()
        # p_i's origin is i's far edge along the bearing; p_j's is moved by i's depth along
        # the handle, away from the head.
        heads.append(float(shifted[0, 0].numpy() @ along_bearing))
        grips.append(float((shifted[0, 1] - plain[0, 1]).numpy() @ handle_x))
        np.testing.assert_allclose(shifted[0, 0].numpy() @ [-s, c], 0.0, atol=1e-5)
    np.testing.assert_allclose(heads, [0.025, 0.125], atol=1e-5)
    np.testing.assert_allclose(grips, [-0.025, -0.125], atol=1e-5)


def _beside_obs(yaw, toward, points=64):
    """Return j, a 0.20 x 0.08 footprint turned by ``yaw``, and i, a 0.06 square at ``toward``."""
    rng = np.random.default_rng(0)
    obs = _obs(rng, points)
    grid = rng.uniform(-1.0, 1.0, (points, 2)) * [0.10, 0.04]
    grid[:4] = [[0.10, 0.04], [-0.10, 0.04], [0.10, -0.04], [-0.10, -0.04]]  # the corners
    cos, sin = np.cos(yaw), np.sin(yaw)
    turned = grid @ np.array([[cos, sin], [-sin, cos]])
    obs["points"][2] = np.column_stack([0.45 + turned[:, 0], 0.1 + turned[:, 1],
                                        np.full(points, 0.06)])
    square = rng.uniform(-0.03, 0.03, (points, 2))
    square[:2] = [[0.03, 0.03], [-0.03, -0.03]]
    obs["points"][1] = np.column_stack([toward[0] + square[:, 0], toward[1] + square[:, 1],
                                        np.full(points, 0.04)])
    return obs


def test_beside_frame_puts_a_constant_gap_on_the_side_of_j_that_faces_i():
    from atr_tamp.policy import batch_observations

    policy = _framed_policy("place-nextto", 64, "beside")
    with torch.no_grad():  # a constant: 2 cm of gap, 5 cm along the side, toward i
        policy.mean_out.weight.zero_()
        policy.mean_out.bias.copy_(policy._normalise(
            torch.tensor([0.0, 0.0, 0.02, 0.02, 0.05, 0.08])).atanh())
    for yaw in (0.0, 0.4, -1.1):
        cos, sin = np.cos(yaw), np.sin(yaw)
        long_axis, short_axis = np.array([cos, sin]), np.array([-sin, cos])
        # i beyond j's short side (along its long axis), a little to that side's left.
        for normal, half_j, lateral in ((long_axis, 0.10, short_axis),
                                        (-short_axis, 0.04, long_axis)):
            where = np.array([0.45, 0.1]) + 0.25 * normal + 0.02 * lateral
            obs = _beside_obs(yaw, where)
            batch = batch_observations([obs])
            matrices, shifts = policy.transforms(batch)
            np.testing.assert_allclose(matrices[0, 1, :, 0], normal, atol=0.03)
            # Along the side toward i; i's half extent along the normal is at most 3 cm
            # (the square turned by at most 45 degrees: 0.03 * sqrt 2).
            assert float(matrices[0, 1, :, 1] @ torch.tensor(lateral, dtype=torch.float32)) > 0.99
            reach_i = 0.03 * (abs(normal[0]) + abs(normal[1]))
            np.testing.assert_allclose(shifts[0, 1].numpy(), (half_j + reach_i) * normal,
                                       atol=4e-3)
            action = policy.act(obs, deterministic=True)
            expected = (half_j + reach_i + 0.02) * normal + 0.05 * lateral
            np.testing.assert_allclose(action[3:5], expected, atol=5e-3)
            assert abs(action[5] - 0.08) < 1e-5 and abs(action[2] - 0.02) < 1e-5
            # The frame is a rigid map: into it and back gives the action again, and
            # log_prob scores the action the policy takes above one on the far side.
            local = policy._to_local(torch.tensor(action[None], dtype=torch.float32), batch)
            torch.testing.assert_close(policy._to_world(local, batch)[0],
                                       torch.tensor(action, dtype=torch.float32),
                                       atol=1e-6, rtol=0)
            far = action.copy()
            far[3:5] = -far[3:5]
            assert policy.log_prob(batch, torch.tensor(action[None], dtype=torch.float32)) > \
                policy.log_prob(batch, torch.tensor(far[None], dtype=torch.float32))


def test_corner_frame_puts_i_at_the_end_of_the_side_of_j_nearer_i():
    from atr_tamp.policy import batch_observations

    beside, corner = (_framed_policy("place-nextto", 64, frame) for frame in ("beside", "corner"))
    for yaw in (0.0, 0.4, -1.1):
        lateral = np.array([-np.sin(yaw), np.cos(yaw)])  # j's short axis
        normal = np.array([np.cos(yaw), np.sin(yaw)])  # j's long axis: its 0.08 side
        for side in (1.0, -1.0):
            # i beyond j's short side, a little off its middle toward +-lateral.
            batch = batch_observations([_beside_obs(
                yaw, np.array([0.45, 0.1]) + 0.25 * normal + side * 0.02 * lateral)])
            (axes, origin), (corner_axes, corner_origin) = (
                policy.transforms(batch) for policy in (beside, corner))
            torch.testing.assert_close(corner_axes, axes)
            # On along the side toward i by j's half extent (4 cm) less i's (3 cm or,
            # turned, up to 3 * sqrt 2): i's footprint then ends where j's does.
            moved = (corner_origin[0, 1] - origin[0, 1]).numpy()
            np.testing.assert_allclose(moved @ normal, 0.0, atol=1e-3)
            assert -0.003 < float(moved @ lateral) * side < 0.012


def _box_cloud(centre, size, points):
    """Return ``points`` on the top and sides of an axis-aligned box standing at ``centre``."""
    rng = np.random.default_rng(1)
    half = np.asarray(size) / 2
    cloud = rng.uniform(-1.0, 1.0, (points, 3)) * half
    cloud[: points // 2, 2] = half[2]  # the top face
    side = np.arange(points // 2, points)
    cloud[side[::2], 0] = half[0]  # and two side faces, down to the bottom
    cloud[side[1::2], 1] = -half[1]
    cloud[-1, 2] = -half[2]
    return cloud + centre


def _container_cloud(centre, size, floor, points, far_strip=False):
    """Return ``points`` on a container's rim-high walls and on its floor.

    With ``far_strip`` the floor is seen only along the far (+x) wall, as a camera sees
    a deep container's floor past its near wall.
    """
    rng = np.random.default_rng(2)
    half = np.asarray(size) / 2
    cloud = rng.uniform(-1.0, 1.0, (points, 3)) * half
    walls = np.arange(points // 2)
    cloud[walls[::2], 0] = np.where(walls[::2] % 4, half[0], -half[0])
    cloud[walls[1::2], 1] = np.where(walls[1::2] % 4 == 1, half[1], -half[1])
    cloud[walls[:2], 2] = (half[2], -half[2])  # the rim and the bottom edge
    inside = np.arange(points // 2, points)
    cloud[inside, :2] *= 0.8  # the floor, seen from above
    if far_strip:
        cloud[inside, 0] = rng.uniform(0.7, 0.85, inside.size) * half[0]
    cloud[inside, 2] = floor - half[2]
    return cloud + centre


def test_support_heights_release_i_just_above_a_box_top_or_a_container_floor():
    policy = _framed_policy("place-onto", 64, "objects")
    policy.config.heights = "support"
    with torch.no_grad():  # a constant: grip 2 cm below i's top, let go 1 cm above j's support
        policy.mean_out.weight.zero_()
        policy.mean_out.bias.copy_(policy._normalise(
            torch.tensor([0.0, 0.0, -0.02, 0.0, 0.0, 0.01])).atanh())
    obs = _obs(np.random.default_rng(0), 64)
    obs["points"][1] = _box_cloud([0.4, 0.2, 0.05], (0.05, 0.05, 0.10), 64)  # i, 0.1 high
    turned = _box_cloud([0.0, 0.0, 0.04], (0.12, 0.06, 0.08), 64)
    turned[:, :2] = turned[:, :2] @ np.array([[1.0, 1.0], [-1.0, 1.0]]) / 2**0.5 + [0.5, -0.1]
    for cloud, release in (
            (_box_cloud([0.5, -0.1, 0.04], (0.08, 0.08, 0.08), 64), 0.08 + 0.01 + 0.08),
            # Turned by 45 degrees, its sides cross the middle of its world bounding box.
            (turned, 0.08 + 0.01 + 0.08),
            (_container_cloud([0.5, -0.1, 0.055], (0.16, 0.16, 0.11), 0.012, 64),
             0.012 + 0.01 + 0.08),
            (_container_cloud([0.5, -0.1, 0.055], (0.16, 0.16, 0.11), 0.012, 64, True),
             0.012 + 0.01 + 0.08)):
        obs["points"][2] = cloud
        action = policy.act(obs, deterministic=True)
        # The grip, 2 cm below i's top (8 cm above its bottom), relative to i's middle.
        assert action[2] == pytest.approx(0.03, abs=1e-4)
        # The grasp point 8 cm above where i's bottom is let go, relative to j's middle.
        assert action[5] == pytest.approx(release - float(cloud[:, 2].min() + cloud[:, 2].max())
                                          / 2, abs=1e-4)
        batch = {key: torch.as_tensor(value)[None] for key, value in obs.items()}
        world = torch.as_tensor(action, dtype=torch.float32)[None]
        torch.testing.assert_close(policy._to_world(policy._to_local(world, batch), batch), world)


def test_level_heights_push_level_whatever_the_targets_heights():
    policy = _framed_policy("push-under", 64, "edge")
    policy.config.heights = "level"
    with torch.no_grad():  # a constant: start 1.5 cm above i's middle, push level
        policy.mean_out.weight.zero_()
        policy.mean_out.bias.copy_(policy._normalise(
            torch.tensor([-0.02, 0.0, 0.015, -0.05, 0.0, 0.0])).atanh())
    obs = _obs(np.random.default_rng(0), 64)
    obs["points"][2] = _box_cloud([0.5, -0.1, 0.065], (0.22, 0.4, 0.13), 64)  # rack j
    for height in (0.05, 0.10, 0.02):
        obs["points"][1] = _box_cloud([0.3, 0.2, height / 2], (0.05, 0.05, height), 64)
        action = policy.act(obs, deterministic=True)
        start = height / 2 + action[2]
        assert action[2] == pytest.approx(0.015, abs=1e-4)
        # The end, relative to the rack's middle, is as high above the table as the start.
        assert 0.065 + action[5] == pytest.approx(start, abs=1e-4)
        batch = {key: torch.as_tensor(value)[None] for key, value in obs.items()}
        world = torch.as_tensor(action, dtype=torch.float32)[None]
        torch.testing.assert_close(policy._to_world(policy._to_local(world, batch), batch), world)


def test_ceiling_heights_push_as_high_as_keeps_i_upright_whatever_its_depth():
    from atr_tamp.plugin import FINGER_HOLD, FINGERTIP_DEPTH, TIP_RATIO

    policy = _framed_policy("push-under", 64, "edge")
    policy.config.heights = "ceiling"
    with torch.no_grad():  # a constant: start at the ceiling, push level
        policy.mean_out.weight.zero_()
        policy.mean_out.bias.copy_(policy._normalise(
            torch.tensor([-0.02, 0.0, 0.0, -0.05, 0.0, 0.0])).atanh())
    obs = _obs(np.random.default_rng(0), 64)
    obs["points"][2] = _box_cloud([0.5, -0.1, 0.065], (0.22, 0.4, 0.13), 64)  # rack j
    starts = []
    # A deep tall box, a shallow tall one (tips lower) and a flat one (held below its top).
    for depth, height in ((0.08, 0.10), (0.04, 0.10), (0.08, 0.03)):
        obs["points"][1] = _box_cloud([0.3, 0.2, height / 2], (0.09, depth, height), 64)
        action = policy.act(obs, deterministic=True)
        start = height / 2 + action[2]
        ceiling = min(TIP_RATIO * depth / 2, height - FINGER_HOLD) + FINGERTIP_DEPTH
        # (the cloud's random points span a little less than the box's depth)
        assert start == pytest.approx(ceiling, abs=1e-3)
        assert 0.065 + action[5] == pytest.approx(start, abs=1e-4)  # level
        batch = {key: torch.as_tensor(value)[None] for key, value in obs.items()}
        world = torch.as_tensor(action, dtype=torch.float32)[None]
        torch.testing.assert_close(policy._to_world(policy._to_local(world, batch), batch), world)
        starts.append(start)
    assert starts[1] < starts[0] and starts[2] < starts[1]


def test_unknown_heights_are_refused():
    with pytest.raises(ValueError, match="heights"):
        PointCloudPolicy("place-onto", 16, PolicyConfig(heights="floor"))


def test_object_frame_maps_are_the_rotations_of_their_yaws():
    from atr_tamp.policy import batch_observations

    policy = PointCloudPolicy("pull-with", 16, PolicyConfig(action_frame="objects"))
    batch = batch_observations([_posed_obs(0.3, -0.5), _posed_obs(-0.7, 2.0)])
    matrices, shifts = policy.transforms(batch)
    yaw = policy.frames(batch)
    rotations = torch.stack([torch.stack([yaw.cos(), -yaw.sin()], -1),
                             torch.stack([yaw.sin(), yaw.cos()], -1)], -2)
    torch.testing.assert_close(matrices, rotations)
    assert not shifts.any()
    assert PolicyConfig().action_frame == "world"  # old checkpoints' default stays


def test_unknown_action_frame_is_refused():
    with pytest.raises(ValueError, match="action_frame"):
        PointCloudPolicy("pull-with", 16, PolicyConfig(action_frame="hook"))


def test_a_mixture_keeps_two_clusters_of_actions_apart():
    from atr_tamp.policy import batch_observations

    rng = np.random.default_rng(5)
    obs = batch_observations([_obs(rng)] * 64)
    bounds = get_skill("place-nextto").bounds
    middle = (np.asarray(bounds.low) + np.asarray(bounds.high)) / 2
    # Half the successes put p_j 0.2 m to one side of j, half 0.2 m to the other.
    actions = np.tile(middle, (64, 1))
    actions[:, 3] = np.where(np.arange(64) % 2 == 0, 0.2, -0.2)
    actions = torch.as_tensor(actions, dtype=torch.float32)
    picks = {}
    for components in (1, 2):
        torch.manual_seed(0)
        policy = PointCloudPolicy("place-nextto", 16, PolicyConfig(
            point_widths=(16, 32), object_width=32, scene_width=16, head_widths=(64,),
            components=components))
        optimizer = torch.optim.Adam(policy.parameters(), lr=3e-3)
        for _ in range(300):
            loss = -policy.log_prob(obs, actions).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        picks[components] = policy.act({k: v[0].numpy() for k, v in obs.items()},
                                       deterministic=True)[3]
    assert abs(picks[1]) < 0.05  # one Gaussian lets go between the clusters
    assert abs(abs(picks[2]) - 0.2) < 0.03  # the mixture's mean is one of them


def test_mixture_checkpoints_round_trip(tmp_path):
    rng = np.random.default_rng(6)
    torch.manual_seed(0)
    policy = PointCloudPolicy("place-nextto", 16, PolicyConfig(
        point_widths=(16, 32), object_width=32, scene_width=16, head_widths=(64,),
        components=3))
    loaded = load_policy(policy.save(tmp_path / "mixture.pt"), "place-nextto")
    assert loaded.config.components == 3
    obs = _obs(rng)
    np.testing.assert_allclose(loaded.act(obs, deterministic=True),
                               policy.act(obs, deterministic=True))
    with pytest.raises(ValueError, match="components must be at least 1"):
        PointCloudPolicy("place-nextto", 16, PolicyConfig(components=0))


def test_initial_action_is_the_untrained_mean_in_the_world_frame():
    rng = np.random.default_rng(2)
    start = (0.02, -0.01, -0.02, 0.05, 0.0, 0.02)
    torch.manual_seed(0)
    policy = PointCloudPolicy("place-onto", 16, PolicyConfig(
        point_widths=(16, 32), object_width=32, scene_width=16, head_widths=(64,),
        initial_action=start))
    for _ in range(5):
        action = policy.act(_obs(rng), deterministic=True)
        np.testing.assert_allclose(action, start, atol=0.015)
    middle = _policy().act(_obs(rng), deterministic=True)
    bounds = get_skill("place-onto").bounds
    np.testing.assert_allclose(middle, (np.array(bounds.low) + bounds.high) / 2, atol=0.015)
    with pytest.raises(ValueError, match="outside the place-onto bounds"):
        PointCloudPolicy("place-onto", 16, PolicyConfig(initial_action=(0, 0, 0, 0, 0, 0.5)))
    with pytest.raises(ValueError, match="needs 6 values"):
        PointCloudPolicy("place-onto", 16, PolicyConfig(initial_action=(0.0, 0.0)))


def test_initial_std_per_dimension_sets_the_untrained_spread(tmp_path):
    """Six initial standard deviations explore each dimension by its own (world frame)."""
    rng = np.random.default_rng(3)
    wanted = (0.03, 0.03, 0.01, 0.02, 0.02, 0.005)
    torch.manual_seed(0)
    policy = PointCloudPolicy("place-onto", 16, PolicyConfig(
        point_widths=(16, 32), object_width=32, scene_width=16, head_widths=(64,),
        initial_std=wanted))
    obs = _obs(rng)
    actions = np.array([policy.act(obs, deterministic=False) for _ in range(2000)])
    np.testing.assert_allclose(actions.std(axis=0), wanted, rtol=0.15)
    loaded = load_policy(policy.save(tmp_path / "spread.pt"), "place-onto")
    np.testing.assert_allclose(loaded.config.initial_std, wanted)
    config = TrainConfig.from_dict({"policy": {"initial_std": list(wanted)}})
    assert config.policy.initial_std == wanted
    for wrong in ((0.01, 0.02), (0.01, 0.01, 0.0, 0.01, 0.01, 0.01)):
        with pytest.raises(ValueError, match="initial_std must be one positive value or 6"):
            PointCloudPolicy("place-onto", 16, PolicyConfig(initial_std=wrong))


def _hook_cloud(yaw, centre, handle=0.30, head=0.12, width=0.02, points=128):
    """Return points on the top of an L: a handle along x, the head at its +x end toward +y.

    Returned with the handle's line (world (x, y) of the handle's middle) and its axis.
    """
    rng = np.random.default_rng(4)
    on_handle = rng.random(points) < handle / (handle + head)
    x = np.where(on_handle, rng.uniform(-handle / 2, handle / 2, points),
                 rng.uniform(handle / 2 - width, handle / 2, points))
    y = np.where(on_handle, rng.uniform(-width / 2, width / 2, points),
                 rng.uniform(width / 2, head - width / 2, points))
    c, s = np.cos(yaw), np.sin(yaw)
    flat = np.stack([c * x - s * y, s * x + c * y], axis=1) + centre
    cloud = np.concatenate([flat, np.full((points, 1), width)], axis=1).astype(np.float32)
    cloud[0, 2] = 0.0  # a point of the side, down at the table
    return cloud, np.asarray(centre), np.array([c, s])


def test_handle_frame_runs_along_the_handle_from_its_line():
    """The L fit finds the handle however the hook lies; the origin sits on its line."""
    from atr_tamp.policy import _handle

    for yaw in (0.2, 1.9, -2.6):
        cloud, handle_middle, axis = _hook_cloud(yaw, (0.45, -0.1))
        axes, origin = _handle(torch.tensor(cloud[None]))
        x = axes[0, :, 0].numpy()
        assert x @ axis > 0.999  # along the handle, toward the head
        # The L's bounding box centre (the hook's reference) plus the origin is on the
        # handle's line, near its middle.
        low = cloud[:, :2] @ np.stack([axis, [-axis[1], axis[0]]], axis=1)
        box_centre_local = (low.min(0) + low.max(0)) / 2
        box_centre = box_centre_local @ np.stack([axis, [-axis[1], axis[0]]])
        on_line = box_centre + origin[0].numpy()
        offset = on_line - handle_middle
        across = offset @ np.array([-axis[1], axis[0]])
        assert abs(across) < 0.005, across
