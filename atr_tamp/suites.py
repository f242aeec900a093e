"""The evaluation suites of a skill: which tasks, under which seeds, an evaluation runs.

* ``default``: feasible tasks of the generator (:func:`~atr_tamp.sim.tasks.sample_task`),
  one per episode, drawn by the environment from the episode's seed;
* ``problems``: the skill's single-step problems (``Skill.problems``, else
  ``problems/single_step/<skill>``), cycled;
* ``wide``: feasible tasks whose object sizes span each type's whole range
  (``SIZE_RANGES``: large and small containers, short and long hooks, tall and flat
  boxes), kept only where the skill's scripted policy succeeds in one attempt, so every
  task is one the action space can solve. It is a fixed list, the same for every policy:
  candidates are drawn from a seed, and the indices of those kept are cached
  (``cache_dir()``; a fingerprint of the first candidates and of the skill's code
  invalidates a stale list).

An episode is a task (or None: the environment draws one) and the seed of the
environment's ``reset``, which places the objects.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from atr_tamp.files import atomic_write

#: The suites by name.
SUITES = ("default", "wide", "problems")
#: The seed the wide suite's candidates are drawn from.
WIDE_SEED = 70_000
#: Most candidates tried per task the wide suite keeps.
WIDE_TRIES_PER_TASK = 25
#: Candidates whose content fingerprints a cached list.
_FINGERPRINT_CANDIDATES = 3
#: Points per object's cloud the wide suite's scripted policy perceives while the list is
#: built: an evaluation's (``SkillEnv``'s default). The scripted actions' offsets are
#: taken from the perceived references, so a list built from sparser clouds kept tasks
#: that the scripted policy, evaluated, failed (push-under: 1 of 50 built from 16 points).
WIDE_POINTS_PER_OBJECT = 128


@dataclass(frozen=True)
class SuiteEpisode:
    """One episode of a suite: the task (None: the environment draws one) and its seed."""

    task: Any
    seed: int


def cache_dir() -> Path:
    """Return the folder of atr-tamp's caches: ``$ATR_TAMP_CACHE``, else the user's cache."""
    if os.environ.get("ATR_TAMP_CACHE"):
        return Path(os.environ["ATR_TAMP_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "atr-tamp"


def problem_folder(skill: str) -> Path:
    """Return the folder of a skill's single-step problems."""
    from atr_tamp.resources import single_step_dir
    from atr_tamp.skill import get_skill

    own = get_skill(skill).problems
    return Path(own) if own is not None else single_step_dir(skill)


def problem_files(skill: str) -> list[Path]:
    """Return a skill's single-step problem files, sorted (none when it has no folder)."""
    folder = problem_folder(skill)
    return sorted(folder.glob("*.pddl")) if folder.is_dir() else []


def suite_episodes(skill: str, suite: str, episodes: int, seed: int = 0,
                   physics_hz: int | None = None,
                   progress: Callable[[str], None] | None = None) -> list[SuiteEpisode]:
    """Return ``episodes`` episodes of ``suite`` for ``skill``.

    ``seed`` is the first episode's reset seed (the next ones count up); the wide suite's
    tasks are fixed, and its seeds are theirs.

    Raises:
        ValueError: For an unknown suite, a skill without problems (``problems``) or
            without a scripted policy (``wide``), or too few wide tasks found.
    """
    if suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r}; suites: {', '.join(SUITES)}")
    if suite == "default":
        return [SuiteEpisode(None, seed + k) for k in range(episodes)]
    if suite == "problems":
        from atr_tamp.sim.tasks import task_from_problem

        files = problem_files(skill)
        if not files:
            raise ValueError(f"{skill} has no single-step problems ({problem_folder(skill)})")
        tasks = [task_from_problem(path, skill) for path in files]
        return [SuiteEpisode(tasks[k % len(tasks)], seed + k) for k in range(episodes)]
    return wide_episodes(skill, episodes, physics_hz=physics_hz, progress=progress)


def _candidate(skill: str, index: int, seed: int) -> SuiteEpisode:
    from atr_tamp.sim.tasks import sample_task

    task = sample_task(skill, np.random.default_rng([seed, index]), wide=True)
    return SuiteEpisode(task, seed + index)


def skill_code_digest(skill: str) -> str:
    """Return a digest of the code that decides what a skill's actions achieve.

    That is the source of the modules of its primitive and scripted policy and of the
    success check (:mod:`atr_tamp.sim.success`). What the scripted policy solves, what
    counts as success, and where a constant's search starts change with that code: a
    cache computed with other code is stale. A function whose source cannot be read
    (built in C, say) counts by its qualified name.
    """
    import inspect

    from atr_tamp.sim.success import check
    from atr_tamp.skill import get_skill

    found = get_skill(skill)
    sources: dict[str, None] = {}  # in order, each module once (both are mostly in one)
    for function in (found.primitive, found.scripted_policy, check):
        if function is None:
            continue
        module = inspect.getmodule(function)
        try:
            text = inspect.getsource(module) if module is not None else ""
        except (OSError, TypeError):
            text = ""
        sources[text or getattr(function, "__qualname__", repr(function))] = None
    return hashlib.sha256("\0".join(sources).encode()).hexdigest()[:16]


def _fingerprint(skill: str, seed: int, physics_hz: int) -> str:
    """Return a digest of the first candidates and of the skill's code (stale if changed)."""
    parts = [skill, str(seed), str(physics_hz), str(WIDE_POINTS_PER_OBJECT),
             skill_code_digest(skill)]
    for index in range(_FINGERPRINT_CANDIDATES):
        task = _candidate(skill, index, seed).task
        parts.append(repr((sorted(task.scene.to_propositions()), sorted(task.scene.sizes().items()),
                           task.i, task.j, task.env_context)))
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]


def wide_episodes(skill: str, count: int, seed: int = WIDE_SEED, physics_hz: int | None = None,
                  progress: Callable[[str], None] | None = None) -> list[SuiteEpisode]:
    """Return the first ``count`` tasks of the wide suite (see the module docstring).

    Raises:
        ValueError: If the skill has no scripted policy, or ``count`` tasks are not found
            in ``WIDE_TRIES_PER_TASK * count`` candidates.
    """
    from atr_tamp.sim.layout import PHYSICS_HZ
    from atr_tamp.skill import get_skill

    physics_hz = PHYSICS_HZ if physics_hz is None else physics_hz
    if get_skill(skill).scripted_policy is None:
        raise ValueError(f"{skill} has no scripted policy: the wide suite keeps the tasks "
                         f"it solves")
    path = cache_dir() / "suites" / f"wide-{skill}-{physics_hz}hz-seed{seed}.json"
    fingerprint = _fingerprint(skill, seed, physics_hz)
    kept, tried = [], 0
    if path.is_file():
        try:
            saved = json.loads(path.read_text())
            if saved.get("fingerprint") == fingerprint:
                kept, tried = list(saved["kept"]), int(saved["tried"])
        except (ValueError, KeyError, TypeError):
            pass  # an unreadable cache is rebuilt
    if len(kept) < count:
        kept, tried = _extend(skill, seed, physics_hz, kept, tried, count, progress)
        text = json.dumps({"skill": skill, "physics_hz": physics_hz, "seed": seed,
                           "fingerprint": fingerprint, "kept": kept, "tried": tried})
        atomic_write(path, lambda stream: stream.write(text.encode()))
    return [_candidate(skill, index, seed) for index in kept[:count]]


def _extend(skill: str, seed: int, physics_hz: int, kept: list[int], tried: int, count: int,
            progress: Callable[[str], None] | None) -> tuple[list[int], int]:
    """Run the scripted policy on more candidates until ``count`` of them succeeded."""
    from atr_tamp.sim.env import SkillEnv
    from atr_tamp.sim.generate import InfeasibleScene

    env = SkillEnv(skill, points_per_object=WIDE_POINTS_PER_OBJECT, physics_hz=physics_hz)
    try:
        while len(kept) < count:
            if tried >= WIDE_TRIES_PER_TASK * count:
                raise ValueError(f"only {len(kept)} of {tried} wide {skill} tasks were solved "
                                 f"by its scripted policy; {count} were asked for")
            episode = _candidate(skill, tried, seed)
            try:
                env.reset(seed=episode.seed, options={"task": episode.task})
            except (InfeasibleScene, RuntimeError):
                tried += 1
                continue
            reward, _ = env.execute(env.scripted_action())
            if reward > 0:
                kept.append(tried)
            tried += 1
            if progress is not None and tried % 10 == 0:
                progress(f"wide suite of {skill}: {len(kept)} of {count} tasks after {tried}")
    finally:
        env.close()
    return kept, tried


__all__ = ["SUITES", "WIDE_SEED", "SuiteEpisode", "cache_dir", "problem_files", "problem_folder",
           "suite_episodes", "wide_episodes"]
