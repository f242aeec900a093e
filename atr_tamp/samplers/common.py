"""What the samplers share: a skill's prior, the tasks seen with their rewards, encoders."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from atr_tamp.checkpoints import as_array
from atr_tamp.samplers.base import Experience, TaskSampler
from atr_tamp.scene_graph import TaskVectorLayout
from atr_tamp.task import PriorConfig, TaskPrior, to_vectors
from atr_tamp.task_encoder import EncoderConfig, TaskEncoder


@dataclass
class ValueLearningConfig:
    """How a sampler's task encoder and value head learn, and the prior it draws from.

    The fields every learning sampler (ATR, its ablations, VDS, PLR) shares; ATR's values.
    """

    gradient_steps: int = 1
    """Gradient steps on phi and V per call of update(), i.e. per trained task, like the
    policy's one step per iteration (5 steps made ATR's update 35 ms of an iteration,
    measured). VDS takes them for each of its networks."""
    learning_rate: float = 3e-4
    """Adam learning rate of phi and V."""
    train_batch_size: int = 128
    """Minibatch size, drawn with replacement from all stored (task, reward) pairs."""
    prior: PriorConfig = field(default_factory=PriorConfig)
    """The prior p(w) the tasks are drawn from."""
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    """Layer widths of the task encoder phi and value head V."""


class TaskHistory:
    """Every (task vector, reward) pair a sampler was told about, in the order it was told.

    The arrays grow geometrically, so storing one task per training iteration stays cheap.
    """

    def __init__(self, length: int) -> None:
        self._vectors = np.zeros((0, length), dtype=np.float64)
        self._rewards = np.zeros(0, dtype=np.float64)
        self.count = 0

    def vectors(self) -> np.ndarray:
        """Return the stored task vectors, shape ``(count, length)`` (a view)."""
        return self._vectors[: self.count]

    def rewards(self) -> np.ndarray:
        """Return the stored rewards, shape ``(count,)`` (a view)."""
        return self._rewards[: self.count]

    def add(self, vectors: np.ndarray, rewards: np.ndarray) -> None:
        """Append task vectors ``(n, length)`` with their rewards ``(n,)``."""
        needed = self.count + len(vectors)
        if needed > len(self._vectors):
            capacity = max(needed, 2 * len(self._vectors), 64)
            grown = np.zeros((capacity, self._vectors.shape[1]), dtype=np.float64)
            grown[: self.count] = self._vectors[: self.count]
            self._vectors = grown
            grown_rewards = np.zeros(capacity, dtype=np.float64)
            grown_rewards[: self.count] = self._rewards[: self.count]
            self._rewards = grown_rewards
        self._vectors[self.count : needed] = vectors
        self._rewards[self.count : needed] = rewards
        self.count = needed

    def minibatch(self, rng: np.random.Generator, size: int) -> tuple[np.ndarray, np.ndarray]:
        """Return ``size`` stored pairs drawn with replacement: vectors and rewards."""
        batch = rng.integers(self.count, size=size)
        return self._vectors[batch], self._rewards[batch]

    def state_dict(self) -> dict[str, np.ndarray]:
        """Return copies of the stored vectors and rewards."""
        return {"vectors": self.vectors().copy(), "rewards": self.rewards().copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Replace the stored pairs with those of a :meth:`state_dict`."""
        self.count = 0
        self.add(as_array(state["vectors"]), as_array(state["rewards"]))


def seeded_encoder(layout: TaskVectorLayout, config: EncoderConfig,
                   rng: np.random.Generator) -> TaskEncoder:
    """Return a new task encoder whose initial weights come from ``rng``.

    Torch's global generator is left as it was, so a seeded ``rng`` makes the sampler
    reproducible on its own.
    """
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(rng.integers(2**63 - 1)))
        return TaskEncoder(layout, config)


def skill_prior(skill: str, rng: np.random.Generator, config: PriorConfig,
                layout: TaskVectorLayout | None) -> TaskPrior:
    """Return the prior a sampler for ``skill`` draws from.

    Raises:
        KeyError: naming the known skills, if the layout has no ``skill``.
    """
    prior = TaskPrior(rng, config, layout)
    if skill not in prior.layout.skills:
        raise KeyError(f"unknown skill {skill!r}; known skills: "
                       f"{', '.join(prior.layout.skills)}")
    return prior


def experience_arrays(experience: Experience, layout: TaskVectorLayout
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Return the task vectors ``(n, length)`` and rewards ``(n,)`` of ``experience``."""
    pairs = list(experience)
    vectors = to_vectors([task for task, _ in pairs], layout)
    return vectors, np.asarray([float(reward) for _, reward in pairs], dtype=np.float64)


def check_state(state: dict[str, Any], skill: str, layout: TaskVectorLayout) -> None:
    """Raise ``ValueError`` if a sampler state belongs to another skill or layout."""
    if state["skill"] != skill or state["layout"] != layout.to_dict():
        raise ValueError(
            f"the sampler state is for skill {state['skill']!r} with layout "
            f"{state['layout']!r}; this sampler is for {skill!r} with {layout.to_dict()!r}"
        )


class PriorSampler(TaskSampler):
    """A sampler whose tasks come from the prior of one skill; subclasses set ``Config``.

    It keeps ``skill``, ``rng`` (all of the sampler's randomness), ``config`` (the
    ``Config`` defaults when None), ``prior`` and its task-vector ``layout``.

    Raises:
        KeyError: naming the known skills, if the layout has no ``skill``.
    """

    Config: type

    def __init__(self, skill: str, rng: np.random.Generator, config: Any = None,
                 layout: TaskVectorLayout | None = None) -> None:
        self.skill = skill
        self.rng = rng
        self.config = self.Config() if config is None else config
        self.prior = skill_prior(skill, rng, self.config.prior, layout)
        self.layout = self.prior.layout
