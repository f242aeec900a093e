"""The four built-in skills as ``Skill`` objects, assembled from the simulation modules.

The plugin modules in ``skills/`` (package ``atr_tamp_skills``) each expose one of these
through the ``atr_tamp.skills`` entry-point group, exactly as a third-party plugin would.
"""

from __future__ import annotations

from pathlib import Path

from atr_tamp.scene_graph import SceneGraph
from atr_tamp.sim import primitives, scripted, success
from atr_tamp.sim.world import World
from atr_tamp.skill import Skill


def builtin_skill(name: str, description: str, checkpoint: Path | None = None) -> Skill:
    """Return the built-in skill ``name`` (one of ``vocabulary.BUILTIN_SKILLS``)."""

    def succeeded(before: SceneGraph | None, world: World, i: str, j: str) -> bool:
        return success.check(world, name, i, j, before=before).success

    return Skill(
        name=name,
        primitive=primitives.PRIMITIVES[name],
        succeeded=succeeded,
        bounds=primitives.ACTION_BOUNDS[name],
        scripted_policy=scripted.SCRIPTED_POLICIES[name],
        checkpoint=checkpoint if checkpoint is not None and checkpoint.is_file() else None,
        description=description,
    )
