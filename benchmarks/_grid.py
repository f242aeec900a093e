"""The config of one skill's runs in a benchmark grid, from a file shared by its skills."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import yaml

from atr_tamp.train import TrainConfig


def skill_config(path: Path | None, skill: str, iterations: int,
                 settings: Sequence[str] = ()) -> TrainConfig:
    """Return ``skill``'s config: the file's shared fields, its ``skills:`` entry, ``settings``.

    The file's top-level fields go to every skill's runs and ``skills: {SKILL: {...}}``
    adds each skill's own (a nested mapping such as ``policy`` replaces the shared one);
    ``settings`` are ``KEY=VALUE`` as ``atr-train --set`` takes them. No file: the
    defaults. The runs log nothing while they train (``log_every`` 0).

    Raises:
        ValueError: For a field TrainConfig does not have, or a value out of range.
    """
    data = (yaml.safe_load(path.read_text()) or {}) if path is not None else {}
    own = (data.pop("skills", None) or {}).get(skill, {})
    merged = {**data, **own, "skill": skill, "iterations": iterations, "log_every": 0}
    return TrainConfig.from_dict(merged).with_settings(list(settings))
