"""The task-sampler interface that every sampler, ATR and baselines alike, implements."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

from atr_tamp.task import TaskParams

#: One trained task and its binary reward (1 when the skill succeeded).
Experience = Sequence[tuple[TaskParams, float]]


class TaskSampler(ABC):
    """Propose training tasks for one skill and learn from how they went.

    The training loop calls :meth:`propose`, runs the skill on each task, then hands
    every ``(task, reward)`` pair back through :meth:`update`; every sampler goes
    through the same loop, so comparisons between them are fair.
    """

    #: The skill the sampler proposes tasks for.
    skill: str

    @abstractmethod
    def propose(self, n: int) -> list[TaskParams]:
        """Return ``n`` tasks to train on next."""

    @abstractmethod
    def update(self, experience: Experience) -> None:
        """Learn from the rewards of the tasks just run."""
