import numpy as np
import pytest
import torch

from atr_tamp.policy import CheckpointMismatch, PointCloudPolicy, PolicyConfig, load_policy
from atr_tamp.sim.primitives import ACTION_BOUNDS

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
    for skill, bounds in ACTION_BOUNDS.items():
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
