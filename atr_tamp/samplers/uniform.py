"""The ``uniform`` baseline: tasks straight from the prior ``p(w)``."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from atr_tamp.samplers.base import Experience, TaskSampler
from atr_tamp.samplers.common import skill_prior
from atr_tamp.scene_graph import TaskVectorLayout
from atr_tamp.task import PriorConfig, TaskParams


@dataclass
class UniformConfig:
    """Hyperparameters of :class:`UniformSampler`."""

    prior: PriorConfig = field(default_factory=PriorConfig)
    """The prior ``p(w)`` the tasks are drawn from."""


class UniformSampler(TaskSampler):
    """Propose tasks drawn independently from the prior; learn nothing."""

    Config = UniformConfig

    def __init__(
        self,
        skill: str,
        rng: np.random.Generator,
        config: UniformConfig | None = None,
        layout: TaskVectorLayout | None = None,
    ) -> None:
        self.skill = skill
        self.config = UniformConfig() if config is None else config
        self.prior = skill_prior(skill, rng, self.config.prior, layout)

    def propose(self, n: int) -> list[TaskParams]:
        """Return ``n`` tasks drawn from the prior."""
        return self.prior.sample_batch(self.skill, n)

    def update(self, experience: Experience) -> None:
        """Do nothing: the uniform sampler does not adapt."""
