"""The ``uniform`` baseline: tasks straight from the prior ``p(w)``."""

from __future__ import annotations

from dataclasses import dataclass, field

from atr_tamp.samplers.base import Experience
from atr_tamp.samplers.common import PriorSampler
from atr_tamp.task import PriorConfig, TaskParams


@dataclass
class UniformConfig:
    """Hyperparameters of :class:`UniformSampler`."""

    prior: PriorConfig = field(default_factory=PriorConfig)
    """The prior ``p(w)`` the tasks are drawn from."""


class UniformSampler(PriorSampler):
    """Propose tasks drawn independently from the prior; learn nothing."""

    Config = UniformConfig

    def propose(self, n: int) -> list[TaskParams]:
        """Return ``n`` tasks drawn from the prior."""
        return self.prior.sample_batch(self.skill, n)

    def update(self, experience: Experience) -> None:
        """Do nothing: the uniform sampler does not adapt."""
