"""Who picks a skill's action: the scripted heuristic or a learned checkpoint.

A caller asks for one of ``POLICIES``: ``scripted`` (every skill's heuristic),
``learned`` (every skill's trained checkpoint; a skill without one is an error) or
``auto`` (learned where a skill ships a checkpoint, scripted elsewhere).
:class:`SkillPolicies` holds that choice for a set of skills and maps
``(skill, world, i, j)`` to a 6-D action. A learned policy reads the same observation it
was trained on (:func:`~atr_tamp.sim.observation.skill_observation`) and acts with its
mean action (of the peak component, for a mixture; see ``PointCloudPolicy.forward``), or,
asked to explore (the closed loop's retries), with a seeded sample of its Gaussian.
A skill library other than the shipped checkpoints (``--checkpoint SKILL=FILE`` of
``atr-plan`` and ``atr-eval``) is a registry whose skills carry those checkpoints
(:func:`checkpoint_overrides`, ``SkillRegistry.with_checkpoints``).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from atr_tamp.scene_graph import EnvironmentContext
from atr_tamp.skill import Skill

if TYPE_CHECKING:
    from atr_tamp.policy import PointCloudPolicy
    from atr_tamp.sim.handles import SkillWorld
    from atr_tamp.sim.world import World

#: The policies a caller may ask for.
POLICIES = ("scripted", "learned", "auto")


class PolicyUnavailable(LookupError):
    """Raised when a learned policy is asked for but a skill has no usable checkpoint."""


def checkpoint_overrides(values: Sequence[str]) -> dict[str, Path]:
    """Return ``{skill: checkpoint}`` from ``SKILL=FILE`` values (``--checkpoint``).

    Raises:
        ValueError: for a value without ``=``, an empty side, or a skill named twice.
    """
    overrides: dict[str, Path] = {}
    for value in values:
        skill, sep, file = value.partition("=")
        if not sep or not skill.strip() or not file.strip():
            raise ValueError(f"--checkpoint {value!r}: give SKILL=FILE, e.g. "
                             f"place-onto=runs/place-onto/policy.pt")
        if skill.strip() in overrides:
            raise ValueError(f"--checkpoint names skill {skill.strip()!r} twice")
        overrides[skill.strip()] = Path(file.strip())
    return overrides


def load_skill_policy(skill: Skill) -> PointCloudPolicy:
    """Return the trained policy of ``skill``'s checkpoint.

    Raises:
        PolicyUnavailable: if the skill has no checkpoint, or it cannot be loaded for
            this skill and package version (the message says why).
    """
    from atr_tamp.checkpoints import CheckpointError
    from atr_tamp.policy import load_policy

    if skill.checkpoint is None:
        raise PolicyUnavailable(f"{skill.name} has no learned checkpoint; train one with "
                                f"atr-train or use --policy scripted (or auto)")
    try:
        return load_policy(skill.checkpoint, skill.name)
    except (OSError, CheckpointError) as error:
        raise PolicyUnavailable(f"{skill.name}: cannot load the checkpoint "
                                f"{skill.checkpoint}: {error}") from error


class SkillPolicies:
    """The policy of each skill under one choice of ``POLICIES``.

    Args:
        choice: ``scripted``, ``learned`` or ``auto``.
        skills: the skills that may be asked to act.
        seed: seed of the generator that draws the learned policies' point clouds.

    Raises:
        ValueError: for an unknown choice.
        PolicyUnavailable: for ``learned`` when a skill has no usable checkpoint.
    """

    def __init__(self, choice: str, skills: Iterable[Skill], seed: int = 0) -> None:
        if choice not in POLICIES:
            raise ValueError(f"unknown policy {choice!r}; choose one of {', '.join(POLICIES)}")
        self.choice = choice
        self.learned: dict[str, PointCloudPolicy] = {}
        self.rng = np.random.default_rng(seed)
        for skill in skills:
            if choice == "learned":
                self.learned[skill.name] = load_skill_policy(skill)
            elif choice == "auto" and skill.checkpoint is not None:
                try:
                    self.learned[skill.name] = load_skill_policy(skill)
                except PolicyUnavailable as error:
                    if skill.scripted_policy is None:
                        raise
                    warnings.warn(f"{error}; {skill.name} acts with its scripted policy",
                                  stacklevel=2)

    def source(self, skill: Skill) -> str:
        """Return ``"learned"`` or ``"scripted"``: which policy picks ``skill``'s action."""
        return "learned" if skill.name in self.learned else "scripted"

    def reseed(self, seed: int) -> None:
        """Restart the generator of the learned policies' point clouds from ``seed``."""
        self.rng = np.random.default_rng(seed)

    def __call__(self, skill: Skill, world: World, i: str, j: str,
                 env_context: EnvironmentContext | None = None, *,
                 explore: bool = False) -> np.ndarray:
        """Return the 6-D action of ``skill`` on targets ``(i, j)`` in ``world``.

        See :meth:`act`, which also returns the view the action is meant for.
        """
        return self.act(skill, world, i, j, env_context, explore=explore)[0]

    def act(self, skill: Skill, world: World, i: str, j: str,
            env_context: EnvironmentContext | None = None, *, explore: bool = False,
            view: SkillWorld | None = None, observation: dict[str, np.ndarray] | None = None
            ) -> tuple[np.ndarray, SkillWorld]:
        """Return the 6-D action of ``skill`` on ``(i, j)`` and the view to execute it on.

        One camera image (``env_context``'s; the default ``EnvironmentContext()`` when
        None) gives perception's view of the scene, and a learned policy's observation
        from the same image. The scripted heuristics read the simulator's truth and
        express their offsets from the view's reference points. With ``explore`` a
        learned policy samples its Gaussian (seeded from this object's generator)
        instead of acting with its mean; the scripted heuristics ignore it.

        Args:
            skill: The skill.
            world: The world it acts in.
            i: Its first target.
            j: Its second target.
            env_context: The camera and point noise.
            explore: Sample a learned policy's Gaussian instead of its mean.
            view: An image's view to act on instead of taking one (a scripted policy
                needs only it).
            observation: With ``view``, the observation of the same image for a learned
                policy (its layout and cloud size); taken afresh when None.

        Raises:
            PolicyUnavailable: If the skill has neither a checkpoint nor a scripted policy.
        """
        from atr_tamp.sim.handles import perceived_view

        context = env_context or EnvironmentContext()
        network = self.learned.get(skill.name)
        if network is None:
            if skill.scripted_policy is None:
                raise PolicyUnavailable(f"{skill.name} has neither a learned checkpoint nor a "
                                        f"scripted policy; train one with atr-train and give "
                                        f"the skill its checkpoint")
            view = view if view is not None else perceived_view(world, context, self.rng)
            return np.asarray(skill.scripted_action(world, i, j, view), dtype=float), view
        from atr_tamp.sim.observation import skill_observation

        if observation is None or view is None:
            observation, _, view = skill_observation(
                world, skill.name, i, j, context, network.points_per_object, self.rng,
                network.layout)
        if not explore:
            return network.act(observation, deterministic=True), view
        import torch

        generator = torch.Generator().manual_seed(int(self.rng.integers(2**63)))
        return network.act(observation, deterministic=False, generator=generator), view
