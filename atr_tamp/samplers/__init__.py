"""Task samplers: where the training tasks of a skill come from.

Every sampler implements :class:`TaskSampler` (``propose(n)`` and ``update(experience)``)
and is built the same way, ``cls(skill, rng, config=None, layout=None)``, with its
config dataclass as ``cls.Config``. Samplers are found through the entry-point group
``atr_tamp.samplers`` (the built-in six register there too), so a package of a user's
can bring its own: declare ``my-sampler = "my_package.module:MySampler"`` under
``[project.entry-points."atr_tamp.samplers"]``. :data:`SAMPLERS` maps the names the
command line uses to the classes; :func:`make_sampler` builds one by name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from importlib import metadata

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

#: The entry-point group that task samplers register under.
ENTRY_POINT_GROUP = "atr_tamp.samplers"


class SamplerError(KeyError):
    """A sampler that is unknown, fails to load or breaks the sampler contract."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def _checked(entry: metadata.EntryPoint) -> type[TaskSampler]:
    origin = f"task sampler '{entry.name}' ({entry.value})"
    try:
        cls = entry.load()
    except Exception as error:  # noqa: BLE001 - any import failure is the plugin's
        raise SamplerError(f"{origin} failed to load: {type(error).__name__}: "
                           f"{error}") from error
    if not (isinstance(cls, type) and issubclass(cls, TaskSampler)):
        raise SamplerError(f"{origin} is not a TaskSampler subclass")
    config = getattr(cls, "Config", None)
    if not (isinstance(config, type) and dataclasses.is_dataclass(config)):
        raise SamplerError(f"{origin} has no Config dataclass")
    return cls


def available_samplers() -> tuple[dict[str, type[TaskSampler]], dict[str, str]]:
    """Return the installed samplers by name, and why each that failed to load failed."""
    found: dict[str, type[TaskSampler]] = {}
    failures: dict[str, str] = {}
    for entry in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        try:
            found[entry.name] = _checked(entry)
        except SamplerError as error:
            failures[entry.name] = str(error)
    return found, failures


class _Samplers(Mapping[str, type[TaskSampler]]):
    """The installed samplers by name (read from the entry points at each look-up)."""

    def _found(self) -> dict[str, type[TaskSampler]]:
        return available_samplers()[0]

    def __getitem__(self, name: str) -> type[TaskSampler]:
        found, failures = available_samplers()
        if name in failures:
            raise SamplerError(failures[name])
        if name not in found:
            raise SamplerError(f"unknown task sampler {name!r}; known samplers: "
                               f"{', '.join(found)} (samplers register through the "
                               f"'{ENTRY_POINT_GROUP}' entry-point group)")
        return found[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._found())

    def __len__(self) -> int:
        return len(self._found())

    def __contains__(self, name: object) -> bool:
        return name in self._found()

    def __repr__(self) -> str:
        return f"SAMPLERS({', '.join(self)})"


#: The samplers by name: every class registered in the ``atr_tamp.samplers`` group.
SAMPLERS: Mapping[str, type[TaskSampler]] = _Samplers()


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
        SamplerError: If no sampler has that name, or its plugin failed to load.
        TypeError: If ``config`` is not the sampler's config class.
    """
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
    "ENTRY_POINT_GROUP",
    "DiversityOnlyConfig",
    "DiversityOnlySampler",
    "Experience",
    "FeasibilityOnlyConfig",
    "FeasibilityOnlySampler",
    "PLRConfig",
    "PLRSampler",
    "SamplerError",
    "Scores",
    "TaskSampler",
    "UniformConfig",
    "UniformSampler",
    "VDSConfig",
    "VDSSampler",
    "available_samplers",
    "make_sampler",
]
