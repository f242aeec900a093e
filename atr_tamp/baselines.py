"""The baselines a learned policy must beat: the untrained policy and the best constant.

Both are :class:`~atr_tamp.policy.PointCloudPolicy` objects, so they act in exactly the
parametrization a learned policy of the same ``PolicyConfig`` does: the same action
frame, heights and reference points, mapped to the world by the same observation.

* :func:`untrained_policy`: a freshly initialised network (seeded), acting with its mean;
* :func:`constant_policy`: a network whose mean is one fixed point ``u`` of the
  normalised action box, whatever it observes (in a frame other than ``world``, the
  world action still follows the targets' clouds);
* :func:`best_constant`: the ``u`` a cross-entropy search finds best on generated tasks
  of a suite, on seeds disjoint from every evaluation seed (``SEARCH_SEED``), cached in
  a file keyed by the skill, its bounds, the frame, the heights, the physics rate, the
  suite (for ``problems``, the problem files' contents too) and the source of the
  skill's primitive and scripted policy (``suites.skill_code_digest``: the search starts
  from the scripted actions); the first call runs the search: minutes.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch

from atr_tamp.files import atomic_write
from atr_tamp.policy import ACTION_DIM, PointCloudPolicy, PolicyConfig, batch_observations
from atr_tamp.scene_graph import TaskVectorLayout

#: First reset seed of the search's tasks: far from every evaluation's.
SEARCH_SEED = 5_000_000
#: Largest magnitude of a normalised action the search proposes (tanh stays finite).
U_LIMIT = 0.995


@dataclass(frozen=True)
class ConstantSearch:
    """Settings of the cross-entropy search for the best constant action."""

    tasks: int = 24
    """Tasks every candidate is scored on (the same ones for all)."""
    population: int = 16
    """Candidates per round (the round's mean is one of them)."""
    elites: int = 4
    """Best candidates the next round's Gaussian is fitted to."""
    rounds: int = 5
    """Rounds of the search."""
    initial_std: float = 0.5
    """Standard deviation of the first round, in normalised action units."""
    min_std: float = 0.03
    """Floor of the standard deviation."""
    scripted_start: bool = True
    """Start at the median of the scripted policy's actions on the search's tasks, in the
    policy's frame and units (an oracle's actions: a baseline only measures), besides the
    bounds' middle; where the skill has no scripted policy, at the middle alone."""


def untrained_policy(skill: str, config: PolicyConfig, points_per_object: int = 128,
                     layout: TaskVectorLayout | None = None, seed: int = 0
                     ) -> PointCloudPolicy:
    """Return a freshly initialised policy (torch seeded with ``seed``)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return PointCloudPolicy(skill, points_per_object, config, layout=layout)


def constant_policy(skill: str, u: np.ndarray, config: PolicyConfig,
                    points_per_object: int = 128, layout: TaskVectorLayout | None = None
                    ) -> PointCloudPolicy:
    """Return a policy whose mean is the normalised action ``u`` (6,) for every observation."""
    single = PolicyConfig(**{**asdict(config), "components": 1})
    policy = PointCloudPolicy(skill, points_per_object, single, layout=layout)
    u = np.clip(np.asarray(u, dtype=np.float64), -U_LIMIT, U_LIMIT)
    with torch.no_grad():
        policy.mean_out.weight.zero_()
        policy.mean_out.bias.copy_(torch.as_tensor(np.arctanh(u), dtype=torch.float32))
    return policy


def _key(skill: str, config: PolicyConfig, suite: str, physics_hz: int,
         search: ConstantSearch) -> str:
    from atr_tamp.skill import get_skill
    from atr_tamp.suites import skill_code_digest

    bounds = get_skill(skill).bounds
    parts = [skill, repr(bounds.low), repr(bounds.high), config.action_frame, config.heights,
             str(physics_hz), suite, repr(asdict(search)), skill_code_digest(skill)]
    if suite == "problems":
        parts.append(_problems_digest(skill))
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]


def _problems_digest(skill: str) -> str:
    """Return a digest of the skill's single-step problem files (names and contents).

    The problems suite's constant is searched on those files: an edited problem is a new
    suite, and its cached constant would be stale.
    """
    from atr_tamp.suites import problem_files

    digest = hashlib.sha256()
    for path in problem_files(skill):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def best_constant(skill: str, config: PolicyConfig, suite: str = "default",
                  physics_hz: int | None = None, search: ConstantSearch | None = None,
                  progress: Callable[[str], None] | None = None,
                  ) -> tuple[np.ndarray, float]:
    """Return the best constant normalised action for ``skill`` and its search score.

    Cached (see the module docstring); ``progress`` receives a line per round of a search.

    Raises:
        ValueError: For a suite the skill cannot have (see ``suite_episodes``).
    """
    from atr_tamp.sim.layout import PHYSICS_HZ
    from atr_tamp.suites import cache_dir

    physics_hz = PHYSICS_HZ if physics_hz is None else physics_hz
    search = search or ConstantSearch()
    key = _key(skill, config, suite, physics_hz, search)
    path = cache_dir() / "constants" / f"{skill}-{key}.json"
    if path.is_file():
        try:
            saved = json.loads(path.read_text())
            return np.asarray(saved["u"], dtype=np.float64), float(saved["score"])
        except (ValueError, KeyError, TypeError):
            pass  # an unreadable cache is searched again
    u, score = _search(skill, config, suite, physics_hz, search, progress)
    text = json.dumps({"skill": skill, "action_frame": config.action_frame,
                       "heights": config.heights, "physics_hz": physics_hz, "suite": suite,
                       "search": asdict(search), "u": [float(v) for v in u], "score": score})
    atomic_write(path, lambda stream: stream.write(text.encode()))
    return u, score


def _search(skill: str, config: PolicyConfig, suite: str, physics_hz: int,
            search: ConstantSearch, progress: Callable[[str], None] | None
            ) -> tuple[np.ndarray, float]:
    """Run the cross-entropy search (see :class:`ConstantSearch`)."""
    from atr_tamp.sim.env import SkillEnv
    from atr_tamp.sim.generate import InfeasibleScene
    from atr_tamp.suites import WIDE_SEED, suite_episodes, wide_episodes

    if suite == "wide":
        # The wide suite's own candidates from another seed, kept as it keeps them.
        episodes = wide_episodes(skill, search.tasks, seed=WIDE_SEED + SEARCH_SEED,
                                 physics_hz=physics_hz, progress=progress)
    else:
        episodes = suite_episodes(skill, suite, search.tasks, SEARCH_SEED, physics_hz)
    rng = np.random.default_rng(SEARCH_SEED)
    env = SkillEnv(skill, points_per_object=64, physics_hz=physics_hz)

    def reset(episode):
        options = {"task": episode.task} if episode.task is not None else None
        return env.reset(seed=episode.seed, options=options)[0]

    try:
        usable = []
        for episode in episodes:
            try:
                reset(episode)
            except (InfeasibleScene, RuntimeError):
                continue
            usable.append(episode)

        def score(u: np.ndarray) -> float:
            policy = constant_policy(skill, u, config, 64, env.layout)
            wins = sum(env.execute(policy.act(reset(episode), deterministic=True))[0]
                       for episode in usable)
            return wins / max(len(usable), 1)

        starts = [np.zeros(ACTION_DIM)]
        if search.scripted_start:
            starts = _scripted_median(skill, config, env, usable, reset) + starts
        mean = starts[0]
        std = np.full(ACTION_DIM, search.initial_std)
        best_u, best = mean.copy(), -1.0
        for round_ in range(search.rounds):
            fixed = starts if round_ == 0 else [mean.copy()]
            candidates = fixed + [
                np.clip(mean + std * rng.standard_normal(ACTION_DIM), -U_LIMIT, U_LIMIT)
                for _ in range(search.population - len(fixed))]
            scores = [score(u) for u in candidates]
            order = np.argsort(scores)[::-1]
            if scores[order[0]] > best:
                best_u, best = candidates[order[0]], float(scores[order[0]])
            elites = np.array([candidates[k] for k in order[:search.elites]])
            mean, std = elites.mean(0), np.maximum(elites.std(0), search.min_std)
            if progress is not None:
                progress(f"constant {skill} ({suite}): round {round_ + 1}/{search.rounds}, "
                         f"best {best:.2f}")
    finally:
        env.close()
    return best_u, best


def _scripted_median(skill: str, config: PolicyConfig, env: Any, episodes: list,
                     reset: Callable[[Any], dict]) -> list[np.ndarray]:
    """Return ``[u]``: the scripted policy's actions' median in ``config``'s units.

    The median is over ``episodes``, each action mapped into a policy of ``config``'s
    frames and normalised units; ``[]`` for a skill without a scripted policy.
    """
    from atr_tamp.skill import get_skill

    if get_skill(skill).scripted_policy is None or not episodes:
        return []
    policy = constant_policy(skill, np.zeros(ACTION_DIM), config, 64, env.layout)
    units = []
    for episode in episodes:
        obs = reset(episode)
        action = torch.as_tensor(env.scripted_action(), dtype=torch.float32)[None]
        with torch.no_grad():
            units.append(policy.to_units(batch_observations([obs]), action)[0].numpy())
    return [np.clip(np.median(np.stack(units), axis=0), -U_LIMIT, U_LIMIT)]


__all__ = ["SEARCH_SEED", "ConstantSearch", "best_constant", "constant_policy",
           "untrained_policy"]
