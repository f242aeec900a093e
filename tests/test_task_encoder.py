"""The relational task encoder phi and value head V."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import BUILTIN_SKILLS

from atr_tamp.scene_graph import SceneGraph, TaskVectorLayout
from atr_tamp.task import TaskParams, TaskPrior, to_vectors
from atr_tamp.task_encoder import EncoderConfig, TaskEncoder

pytestmark = pytest.mark.usefixtures("torch_single_thread")


def _data(seed: int, n: int) -> tuple[list[TaskParams], np.ndarray]:
    prior = TaskPrior(np.random.default_rng(seed))
    tasks = [prior.sample(BUILTIN_SKILLS[k % len(BUILTIN_SKILLS)]) for k in range(n)]
    return tasks, to_vectors(tasks)


def _box_rule(tasks: list[TaskParams]) -> np.ndarray:
    return np.array([task.objects[task.i] == "box" for task in tasks], dtype=np.float64)


def test_shapes_and_determinism():
    _, vectors = _data(0, 32)
    torch.manual_seed(3)
    encoder = TaskEncoder()
    embeddings, values = encoder(vectors)
    assert embeddings.shape == (32, EncoderConfig().embedding_dim)
    assert values.shape == (32,) and bool(((values > 0) & (values < 1)).all())
    torch.manual_seed(3)
    again = TaskEncoder()
    assert torch.equal(again.embed(vectors), embeddings.detach())
    assert encoder.predict(vectors[0]).shape == (1,)
    with pytest.raises(ValueError, match="shape"):
        encoder(np.zeros((2, 5)))


def test_batch_rows_are_independent():
    # Vectorised decoding must not mix rows: each row embeds as it does alone.
    _, vectors = _data(1, 16)
    torch.manual_seed(0)
    encoder = TaskEncoder()
    batch = encoder.embed(vectors)
    single = torch.cat([encoder.embed(vector) for vector in vectors])
    assert torch.allclose(batch, single, atol=1e-5)


def test_scenes_without_edges_still_count_their_objects():
    layout = TaskVectorLayout()
    vectors = []
    for count in (1, 2, 3):
        scene = SceneGraph()
        scene.add_object("table", "table", (0.9, 1.2, 0.05))
        for k in range(count):
            scene.add_object(f"box_{k}", "box", (0.05, 0.05, 0.05), "inworkspace")
        task = TaskParams(scene, (("place-onto", "box_0", "table"),))
        vectors.append(task.to_vector(layout))
    torch.manual_seed(0)
    embeddings = TaskEncoder(layout).embed(np.stack(vectors))
    assert torch.isfinite(embeddings).all()
    assert torch.cdist(embeddings, embeddings)[np.triu_indices(3, 1)].min() > 1e-4


def test_value_learns_a_synthetic_rule():
    tasks, vectors = _data(2, 1200)
    rewards = _box_rule(tasks)
    train, test = slice(0, 1000), slice(1000, None)
    torch.manual_seed(0)
    encoder = TaskEncoder()
    optimizer = torch.optim.Adam(encoder.parameters(), lr=3e-3)
    rng = np.random.default_rng(0)
    losses = []
    for _ in range(200):
        batch = rng.integers(1000, size=128)
        losses.append(encoder.fit_step(vectors[train][batch], rewards[train][batch], optimizer))
    correct = (encoder.predict(vectors[test]) > 0.5) == rewards[test]
    positives = rewards[test] == 1
    # Boxes are a minority, so check both classes, not only the overall accuracy.
    on_positives, on_negatives = correct[positives].mean(), correct[~positives].mean()
    print(f"rule accuracy {correct.mean():.3f} (boxes {on_positives:.3f} of "
          f"{positives.sum()}, others {on_negatives:.3f}), loss {losses[0]:.4f} -> "
          f"{losses[-1]:.6f}")
    assert correct.mean() > 0.9 and on_positives > 0.9 and on_negatives > 0.9
    assert losses[-1] < losses[0] / 10
    with pytest.raises(ValueError, match="rewards"):
        encoder.fit_step(vectors[:4], rewards[:3], optimizer)
