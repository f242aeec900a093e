"""Task samplers: where the training tasks of a skill come from.

Every sampler implements :class:`TaskSampler` (``propose(n)`` and ``update(experience)``)
and is built the same way, ``cls(skill, rng, config=None, layout=None)``, with its
config dataclass as ``cls.Config``. :data:`SAMPLERS` maps the names the command line
uses to the classes; :func:`make_sampler` builds one by name.
"""

from __future__ import annotations

import numpy as np

from atr_tamp.samplers.atr import (
    ATRConfig,
    ATRSampler,
    DiversityOnlyConfig,
    DiversityOnlySampler,
    FeasibilityOnlyConfig,
    FeasibilityOnlySampler,
    Scores,
)
from atr_tamp.samplers.base import Experience, TaskSampler
from atr_tamp.samplers.plr import PLRConfig, PLRSampler
from atr_tamp.samplers.uniform import UniformConfig, UniformSampler
from atr_tamp.samplers.vds import VDSConfig, VDSSampler
from atr_tamp.scene_graph import TaskVectorLayout

#: The samplers by name.
SAMPLERS: dict[str, type[TaskSampler]] = {
    "uniform": UniformSampler,
    "atr": ATRSampler,
    "vds": VDSSampler,
    "plr": PLRSampler,
    "feasibility-only": FeasibilityOnlySampler,
    "diversity-only": DiversityOnlySampler,
}


def make_sampler(
    name: str,
    skill: str,
    rng: np.random.Generator,
    config: object | None = None,
    layout: TaskVectorLayout | None = None,
) -> TaskSampler:
    """Return a new sampler ``name`` for ``skill``.

    Args:
        name: A key of :data:`SAMPLERS`.
        skill: The skill the sampler proposes tasks for.
        rng: The generator all of the sampler's randomness comes from.
        config: An instance of the sampler's ``Config``; ``None`` means the defaults.
        layout: The task-vector layout; ``None`` means ``TaskVectorLayout()``.

    Raises:
        KeyError: If no sampler has that name.
        TypeError: If ``config`` is not the sampler's config class.
    """
    if name not in SAMPLERS:
        raise KeyError(f"unknown task sampler {name!r}; known samplers: {', '.join(SAMPLERS)}")
    cls = SAMPLERS[name]
    expected = cls.Config  # type: ignore[attr-defined]
    if config is not None and not isinstance(config, expected):
        raise TypeError(
            f"sampler {name!r} takes a {expected.__name__}, got {type(config).__name__}"
        )
    return cls(skill, rng, config, layout)  # type: ignore[call-arg]


__all__ = [
    "SAMPLERS",
    "ATRConfig",
    "ATRSampler",
    "DiversityOnlyConfig",
    "DiversityOnlySampler",
    "Experience",
    "FeasibilityOnlyConfig",
    "FeasibilityOnlySampler",
    "PLRConfig",
    "PLRSampler",
    "Scores",
    "TaskSampler",
    "UniformConfig",
    "UniformSampler",
    "VDSConfig",
    "VDSSampler",
    "make_sampler",
]
