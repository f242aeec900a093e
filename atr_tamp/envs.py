"""Gymnasium ids for every registered skill: ``atr_tamp/<skill>-v0``.

Importing this module registers one id per skill plugin installed (the built-in four
included)::

    import gymnasium
    import atr_tamp.envs
    env = gymnasium.make("atr_tamp/place-onto-v0")

or, without the import, ``gymnasium.make("atr_tamp.envs:atr_tamp/place-onto-v0")``
(Gymnasium imports the module before it looks the id up). Each id makes a
:class:`~atr_tamp.sim.env.SkillEnv`; keyword arguments of ``make`` reach it
(``points_per_object``, ``render_mode``, ``physics_hz``, ...).

Registering imports neither PyBullet nor any plugin: the entry point is the string
``"atr_tamp.sim.env:SkillEnv"`` and the skills' names are those of the installed entry
points, so the simulator loads when an environment is made. A skill registered in a
script with ``atr_tamp.register_skill`` gets its id from :func:`register_envs`, called
after registering it. Plain ``import atr_tamp`` does not import Gymnasium.
"""

from __future__ import annotations

import gymnasium

from atr_tamp.skill import entry_point_names

#: The namespace of the ids.
NAMESPACE = "atr_tamp"
#: The version of every id; bumped when an environment's spaces or dynamics change.
VERSION = 0
#: What every id makes.
ENTRY_POINT = "atr_tamp.sim.env:SkillEnv"


def env_id(skill: str) -> str:
    """Return the Gymnasium id of ``skill``'s environment, e.g. ``atr_tamp/place-onto-v0``."""
    return f"{NAMESPACE}/{skill}-v{VERSION}"


def register_envs(skills: list[str] | None = None) -> list[str]:
    """Register an id for each skill not registered yet; return every skill's id.

    Args:
        skills: The skill names; the registered skills' (without loading any plugin)
            when None.
    """
    names = entry_point_names() if skills is None else skills
    ids = []
    for name in names:
        ident = env_id(name)
        if ident not in gymnasium.registry:
            gymnasium.register(ident, entry_point=ENTRY_POINT, kwargs={"skill": name})
        ids.append(ident)
    return ids


#: The ids registered when the module was imported.
ENV_IDS: tuple[str, ...] = tuple(register_envs())

__all__ = ["ENTRY_POINT", "ENV_IDS", "NAMESPACE", "VERSION", "env_id", "register_envs"]
