"""Training episodes: one episode from a job, in this process or in a worker process.

A :class:`Job` holds everything an episode needs besides the policy: the task, the seed
of its scene, whether the scripted heuristic acts (the warm-up) and the seed of the
action noise. :func:`run_episode` runs one on a :class:`~atr_tamp.sim.env.SkillEnv` and
returns an :class:`Episode`. :class:`CollectorProcess` runs jobs in a second process
with its own simulator and a copy of the policy, so that the next episode is collected
while the training loop learns from the last one (``TrainConfig.collect_workers``).
"""

from __future__ import annotations

import multiprocessing
import time
import traceback
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from atr_tamp.policy import PointCloudPolicy, PolicyConfig
from atr_tamp.sim.layout import PHYSICS_HZ


@dataclass
class Job:
    """One training episode to collect."""

    task: Any
    """The :class:`~atr_tamp.sim.tasks.SkillTask` to build."""
    env_seed: int
    """Seed of ``SkillEnv.reset``."""
    warm: bool
    """Whether the scripted heuristic acts instead of the policy (warm-up)."""
    action_seed: int | None = None
    """Seed of the policy's action noise in a worker; None in this process, where the
    caller passes its own generator."""


@dataclass
class Episode:
    """What one collected episode gave."""

    obs: dict[str, np.ndarray] | None
    """The observation the action was chosen on; None when the scene could not be built."""
    action: np.ndarray | None
    """The action taken, inside the skill's bounds."""
    reward: float
    """1.0 on success, else 0.0."""
    error: str = ""
    """Why the primitive could not act on the targets at all, or ''."""
    env_seconds: float = 0.0
    """Time in ``reset`` and ``step``."""
    act_seconds: float = 0.0
    """Time choosing the action."""


def run_episode(env: Any, policy: PointCloudPolicy, job: Job,
                generator: torch.Generator | None = None) -> Episode:
    """Build the job's task in ``env``, act once (policy or warm-up heuristic), and report.

    A scene that cannot be built gives an episode without observation; a primitive that
    cannot act on its targets (a prior task asking to pick up the table) a failed one
    with ``error`` set.
    """
    from atr_tamp.sim.generate import InfeasibleScene
    from atr_tamp.sim.primitives import ACTION_BOUNDS
    from atr_tamp.sim.scripted import SCRIPTED_POLICIES

    clock = time.perf_counter()
    try:
        obs, _ = env.reset(seed=job.env_seed, options={"task": job.task})
    except InfeasibleScene:
        return Episode(None, None, 0.0, env_seconds=time.perf_counter() - clock)
    env_seconds = time.perf_counter() - clock
    clock = time.perf_counter()
    action = None
    if job.warm:
        try:
            scripted = SCRIPTED_POLICIES[env.skill](env.world, env.task.i, env.task.j)
            action = ACTION_BOUNDS[env.skill].clip(scripted)[0]
        except (KeyError, ValueError):
            pass  # the heuristic has no answer (i is the table): the policy acts
    if action is None:
        action = policy.act(obs, generator=generator)
    act_seconds = time.perf_counter() - clock
    clock = time.perf_counter()
    error = ""
    try:
        reward, _ = env.execute(action)
    except (KeyError, ValueError) as failure:
        reward = 0.0
        error = (f"the primitive failed on ({env.task.i}, {env.task.j}): "
                 f"{type(failure).__name__}: {failure}")
    env_seconds += time.perf_counter() - clock
    return Episode(obs, np.asarray(action, dtype=np.float32), float(reward), error,
                   env_seconds, act_seconds)


def policy_weights(policy: PointCloudPolicy) -> dict[str, np.ndarray]:
    """Return the policy's parameters and buffers as numpy copies, to send to a worker."""
    return {name: value.detach().cpu().numpy().copy()
            for name, value in policy.state_dict().items()}


def _serve(connection: Any, skill: str, points_per_object: int,
           config: PolicyConfig, physics_hz: int) -> None:
    """The worker: run the jobs that arrive on ``connection`` until it sends None."""
    from atr_tamp.sim.env import SkillEnv

    torch.set_num_threads(1)
    env = SkillEnv(skill, points_per_object=points_per_object, physics_hz=physics_hz)
    policy = PointCloudPolicy(skill, points_per_object, config)
    try:
        while (message := connection.recv()) is not None:
            job, weights = message
            try:
                if weights is not None:
                    policy.load_state_dict({name: torch.from_numpy(value)
                                            for name, value in weights.items()})
                generator = torch.Generator().manual_seed(int(job.action_seed or 0))
                connection.send(("episode", run_episode(env, policy, job, generator)))
            except Exception:  # noqa: BLE001 - the parent re-raises it with the traceback
                connection.send(("error", traceback.format_exc()))
    finally:
        env.close()


class CollectorProcess:
    """A worker process that collects one episode at a time with a copy of the policy.

    Submit a job (with the policy's weights when they changed since the last job), do
    other work, then take its :class:`Episode` with :meth:`result`. Jobs are served in
    order and one at a time, so a run that submits the same jobs with the same weights
    gets the same episodes. Use it as a context manager, or call :meth:`close`.

    Args:
        skill: the skill whose episodes it collects.
        points_per_object: points in each object's cloud.
        config: the policy's architecture (its weights come with the jobs).
        physics_hz: the physics rate of the worker's world.
    """

    def __init__(self, skill: str, points_per_object: int, config: PolicyConfig,
                 physics_hz: int = PHYSICS_HZ) -> None:
        context = multiprocessing.get_context("spawn")
        self._connection, child = context.Pipe()
        self._process = context.Process(target=_serve, daemon=True,
                                         args=(child, skill, points_per_object, config,
                                               physics_hz))
        self._process.start()
        child.close()
        self._in_flight = False

    def submit(self, job: Job, weights: dict[str, np.ndarray] | None = None) -> None:
        """Start collecting ``job``; ``weights`` replace the worker's policy first."""
        if self._in_flight:
            raise RuntimeError("take the last job's result() before submitting another")
        try:
            self._connection.send((job, weights))
        except (BrokenPipeError, OSError) as error:
            raise RuntimeError(
                f"the collector process died (exit code {self._process.exitcode}); a "
                f"script that trains with collect_workers must guard its entry point with "
                f"'if __name__ == \"__main__\":' (workers are spawned)") from error
        self._in_flight = True

    def result(self) -> Episode:
        """Wait for the submitted job's episode.

        Raises:
            RuntimeError: if no job is in flight, or the worker failed or died.
        """
        if not self._in_flight:
            raise RuntimeError("no job was submitted")
        self._in_flight = False
        try:
            kind, payload = self._connection.recv()
        except EOFError as error:
            raise RuntimeError(f"the collector process died (exit code "
                               f"{self._process.exitcode})") from error
        if kind == "error":
            raise RuntimeError(f"the collector process failed:\n{payload}")
        return payload

    def close(self) -> None:
        """Stop the worker and wait for it."""
        if self._process.is_alive():
            try:
                if self._in_flight:
                    self._connection.recv()
                self._connection.send(None)
            except (BrokenPipeError, EOFError, OSError):
                pass
            self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join()
        self._connection.close()

    def __enter__(self) -> CollectorProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["CollectorProcess", "Episode", "Job", "policy_weights", "run_episode"]
