"""The ``plr`` baseline: Prioritized Level Replay (Jiang et al., 2021) over tasks.

:class:`PLRSampler` keeps a buffer of the tasks it has seen, each with a score of its
learning potential and the episode it was last run in. Once ``min_replayable`` tasks are
in it, each proposal replays a buffered task with probability ``replay_probability``
and otherwise draws a new one from the prior ``p(w)``. A replayed task is picked from

    P = (1 - staleness_coef) * P_S + staleness_coef * P_C,

where ``P_S`` ranks the tasks by score, ``P_S(i) ~ (1 / rank(i)) ** (1 / temperature)``,
and ``P_C(i) ~ episodes - last_run(i)`` favours tasks not run for a while, so that old
scores get refreshed.

The score is PLR's value loss for a one-step task with a binary reward: the gap between
the reward and a learned value ``V(phi(w))`` (the relational task encoder and value
head of :mod:`atr_tamp.task_encoder`, trained online on every (task, reward) pair like
ATR's), taken just before ``V`` learns from it. ``"positive_value_loss"`` (PLR's
default) keeps only ``max(reward - V, 0)``: successes the value did not expect;
``"value_loss"`` keeps ``|reward - V|``. A full buffer takes a new task in place of its
lowest-scoring one, and only if the new one scores higher.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from atr_tamp.checkpoints import as_array
from atr_tamp.samplers.base import Experience
from atr_tamp.samplers.common import (
    PriorSampler,
    TaskHistory,
    ValueLearningConfig,
    check_state,
    experience_arrays,
    seeded_encoder,
)
from atr_tamp.scene_graph import TaskVectorLayout
from atr_tamp.task import TaskParams

#: How a run task's score follows from its reward and the value predicted for it.
SCORES = {
    "positive_value_loss": lambda reward, value: np.maximum(reward - value, 0.0),
    "value_loss": lambda reward, value: np.abs(reward - value),
}


@dataclass
class PLRConfig(ValueLearningConfig):
    """Hyperparameters of :class:`PLRSampler` (PLR's published values by default)."""

    replay_probability: float = 0.5
    """Chance that a proposal replays a buffered task, once enough are buffered."""
    min_replayable: int = 16
    """Buffered tasks needed before any proposal replays one."""
    capacity: int = 4000
    """Most tasks the buffer holds."""
    temperature: float = 0.1
    """Temperature of the rank prioritisation P_S."""
    staleness_coef: float = 0.1
    """Weight of the staleness distribution P_C in the replay distribution."""
    score: str = "positive_value_loss"
    """The learning-potential score, a key of ``SCORES``."""

    def __post_init__(self) -> None:
        if self.score not in SCORES:
            raise ValueError(f"unknown PLR score {self.score!r}; known: {', '.join(SCORES)}")
        if not 0.0 <= self.replay_probability <= 1.0 or not 0.0 <= self.staleness_coef <= 1.0:
            raise ValueError("replay_probability and staleness_coef must lie in [0, 1]")
        if self.temperature <= 0 or self.capacity < 1 or self.min_replayable < 1:
            raise ValueError("temperature must be positive and capacity and "
                             "min_replayable at least 1")


class PLRSampler(PriorSampler):
    """The PLR task sampler for one skill; all randomness comes from ``rng``."""

    Config = PLRConfig

    def __init__(
        self,
        skill: str,
        rng: np.random.Generator,
        config: PLRConfig | None = None,
        layout: TaskVectorLayout | None = None,
    ) -> None:
        super().__init__(skill, rng, config, layout)
        self.encoder = seeded_encoder(self.layout, self.config.encoder, rng)
        self.optimizer = torch.optim.Adam(self.encoder.parameters(),
                                          lr=self.config.learning_rate)
        self.history = TaskHistory(self.layout.length)
        capacity = self.config.capacity
        self._vectors = np.zeros((capacity, self.layout.length), dtype=np.float64)
        self._scores = np.zeros(capacity, dtype=np.float64)
        self._last_run = np.zeros(capacity, dtype=np.int64)
        self._slots: dict[bytes, int] = {}
        self.buffered = 0
        """The number of tasks in the buffer."""
        self.episodes = 0
        """The number of (task, reward) pairs seen."""
        #: For each task of the last :meth:`propose`: whether it was a replay.
        self.last_replayed: tuple[bool, ...] = ()
        #: The loss of the last gradient step of :meth:`update` (``None`` before any).
        self.last_loss: float | None = None

    # -- the buffer --------------------------------------------------------------------

    def buffer(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the buffered task vectors, their scores and last episodes (views)."""
        n = self.buffered
        return self._vectors[:n], self._scores[:n], self._last_run[:n]

    def replay_distribution(self) -> np.ndarray:
        """Return the probability of replaying each buffered task."""
        _, scores, last_run = self.buffer()
        ranks = np.empty(len(scores))
        ranks[np.argsort(-scores, kind="stable")] = np.arange(1, len(scores) + 1)
        prioritised = (1.0 / ranks) ** (1.0 / self.config.temperature)
        prioritised /= prioritised.sum()
        staleness = (self.episodes - last_run).astype(np.float64)
        staleness = (staleness / staleness.sum() if staleness.sum() > 0
                     else np.full(len(scores), 1.0 / len(scores)))
        rho = self.config.staleness_coef
        return (1.0 - rho) * prioritised + rho * staleness

    def _record(self, vector: np.ndarray, score: float) -> None:
        """Put a run task's new score into the buffer (in place of an older entry)."""
        key = vector.tobytes()
        slot = self._slots.get(key)
        if slot is None:
            if self.buffered < self.config.capacity:
                slot = self.buffered
                self.buffered += 1
            else:
                slot = int(np.argmin(self._scores))
                if self._scores[slot] >= score:
                    return
                del self._slots[self._vectors[slot].tobytes()]
            self._vectors[slot] = vector
            self._slots[key] = slot
        self._scores[slot] = score
        self._last_run[slot] = self.episodes

    # -- the sampler interface ---------------------------------------------------------

    def propose(self, n: int) -> list[TaskParams]:
        """Return ``n`` tasks, each a replay or a new draw from the prior; see the module."""
        replay = (self.rng.random(n) < self.config.replay_probability
                  if self.buffered >= self.config.min_replayable else np.zeros(n, dtype=bool))
        tasks = []
        if replay.any():
            p = self.replay_distribution()
            picks = self.rng.choice(self.buffered, size=int(replay.sum()), p=p)
            replays = iter(TaskParams.from_vector(self._vectors[slot], self.layout)
                           for slot in picks)
        new = iter(self.prior.sample_batch(self.skill, int(np.count_nonzero(~replay))))
        for replayed in replay:
            tasks.append(next(replays) if replayed else next(new))
        self.last_replayed = tuple(bool(flag) for flag in replay)
        return tasks

    def update(self, experience: Experience) -> None:
        """Score the tasks just run, buffer them, store their rewards and train ``V``."""
        vectors, rewards = experience_arrays(experience, self.layout)
        if not len(rewards):
            return
        self.encoder.eval()
        scores = SCORES[self.config.score](rewards, self.encoder.predict(vectors))
        for vector, score in zip(vectors, scores, strict=True):
            self.episodes += 1
            self._record(vector, float(score))
        self.history.add(vectors, rewards)
        for _ in range(self.config.gradient_steps):
            batch_vectors, targets = self.history.minibatch(self.rng,
                                                            self.config.train_batch_size)
            self.last_loss = self.encoder.fit_step(batch_vectors, targets, self.optimizer)

    # -- checkpoints -------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Return everything needed to resume: encoder, optimizer, pairs and the buffer."""
        vectors, scores, last_run = self.buffer()
        return {
            "skill": self.skill,
            "layout": self.layout.to_dict(),
            "encoder": self.encoder.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            **self.history.state_dict(),
            "buffer": {"vectors": vectors.copy(), "scores": scores.copy(),
                       "last_run": last_run.copy(), "episodes": self.episodes},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a state written by :meth:`state_dict`.

        Raises:
            ValueError: If the state belongs to another skill or layout, or its buffer
                holds more tasks than this sampler's capacity.
        """
        check_state(state, self.skill, self.layout)
        buffer = state["buffer"]
        count = len(buffer["scores"])
        if count > self.config.capacity:
            raise ValueError(f"the sampler state buffers {count} tasks; this sampler's "
                             f"capacity is {self.config.capacity}")
        self.encoder.load_state_dict(state["encoder"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.history.load_state_dict(state)
        self._vectors[:count] = as_array(buffer["vectors"])
        self._scores[:count] = as_array(buffer["scores"])
        self._last_run[:count] = as_array(buffer["last_run"])
        self.buffered = count
        self.episodes = int(buffer["episodes"])
        self._slots = {self._vectors[slot].tobytes(): slot for slot in range(count)}
