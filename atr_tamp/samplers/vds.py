"""The ``vds`` baseline: Value Disagreement Sampling (Zhang et al., 2020), upgraded as in ATR.

For each task it proposes, :class:`VDSSampler` draws ``batch_size`` candidates from the
prior ``p(w)`` and scores each by the disagreement of an ensemble of task value
networks: the standard deviation of ``V_e(phi_e(w))`` over the ``ensemble_size``
members. It draws one candidate with probability proportional to that disagreement
(uniformly when every member agrees everywhere), so it favours tasks the ensemble is
uncertain about: epistemic uncertainty as a proxy for the frontier of the skill.

As in the ATR paper's comparison, each member is the relational task encoder and value
head of :mod:`atr_tamp.task_encoder` instead of VDS's plain MLP on goal coordinates.
The members start from different weights and each trains on its own minibatches of
every stored (task, reward) pair (MSE on the binary reward), which keeps them apart
where the data does not pin them down.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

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


@dataclass
class VDSConfig(ValueLearningConfig):
    """Hyperparameters of :class:`VDSSampler` (VDS's ensemble of three by default)."""

    batch_size: int = 64
    """Candidate tasks drawn from the prior and scored for each proposed task."""
    ensemble_size: int = 3
    """Value networks whose disagreement scores a candidate."""

    def __post_init__(self) -> None:
        if self.ensemble_size < 2:
            raise ValueError(f"VDS needs at least two value networks to disagree, "
                             f"got ensemble_size={self.ensemble_size}")


class VDSSampler(PriorSampler):
    """The VDS task sampler for one skill; all randomness comes from ``rng``."""

    Config = VDSConfig

    def __init__(
        self,
        skill: str,
        rng: np.random.Generator,
        config: VDSConfig | None = None,
        layout: TaskVectorLayout | None = None,
    ) -> None:
        super().__init__(skill, rng, config, layout)
        self.members = [seeded_encoder(self.layout, self.config.encoder, rng)
                        for _ in range(self.config.ensemble_size)]
        self.optimizers = [torch.optim.Adam(member.parameters(), lr=self.config.learning_rate)
                           for member in self.members]
        self.history = TaskHistory(self.layout.length)
        #: The mean loss over the members of the last gradient step (``None`` before any).
        self.last_loss: float | None = None

    @property
    def num_stored(self) -> int:
        """Return the number of stored (task, reward) pairs."""
        return self.history.count

    @torch.no_grad()
    def values(self, vectors: np.ndarray | torch.Tensor) -> np.ndarray:
        """Return every member's ``V(phi(w))`` on a batch, shape ``(ensemble_size, batch)``."""
        for member in self.members:
            member.eval()
        return np.stack([member.predict(vectors) for member in self.members])

    def disagreement(self, vectors: np.ndarray | torch.Tensor) -> np.ndarray:
        """Return the members' standard deviation of ``V`` on each task of a batch."""
        return self.values(vectors).std(axis=0)

    def propose(self, n: int) -> list[TaskParams]:
        """Return ``n`` tasks, each drawn from its own batch in proportion to disagreement."""
        if n == 0:
            return []
        size = self.config.batch_size
        candidates, vectors = self.prior.sample_batch_vectors(self.skill, n * size)
        spread = self.disagreement(vectors).reshape(n, size).astype(np.float64)
        tasks = []
        for row, weights in enumerate(spread):
            total = weights.sum()
            p = weights / total if total > 0 else None
            tasks.append(candidates[row * size + int(self.rng.choice(size, p=p))])
        return tasks

    def update(self, experience: Experience) -> None:
        """Store the tasks just run with their rewards, then train every member."""
        vectors, rewards = experience_arrays(experience, self.layout)
        if not len(rewards):
            return
        self.history.add(vectors, rewards)
        for _ in range(self.config.gradient_steps):
            losses = []
            for member, optimizer in zip(self.members, self.optimizers, strict=True):
                batch, targets = self.history.minibatch(self.rng,
                                                        self.config.train_batch_size)
                losses.append(member.fit_step(batch, targets, optimizer))
            self.last_loss = float(np.mean(losses))

    def state_dict(self) -> dict[str, Any]:
        """Return everything needed to resume: the members, their optimizers, the pairs."""
        return {
            "skill": self.skill,
            "layout": self.layout.to_dict(),
            "members": [member.state_dict() for member in self.members],
            "optimizers": [optimizer.state_dict() for optimizer in self.optimizers],
            **self.history.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a state written by :meth:`state_dict`.

        Raises:
            ValueError: If the state belongs to another skill, layout or ensemble size.
        """
        check_state(state, self.skill, self.layout)
        if len(state["members"]) != len(self.members):
            raise ValueError(f"the sampler state has {len(state['members'])} value networks; "
                             f"this sampler has {len(self.members)}")
        for member, saved in zip(self.members, state["members"], strict=True):
            member.load_state_dict(saved)
        for optimizer, saved in zip(self.optimizers, state["optimizers"], strict=True):
            optimizer.load_state_dict(saved)
        self.history.load_state_dict(state)
