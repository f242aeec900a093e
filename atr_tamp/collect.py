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
from pathlib import Path
from typing import Any

import numpy as np
import torch

from atr_tamp.policy import PointCloudPolicy, PolicyConfig
from atr_tamp.scene_graph import TaskVectorLayout
from atr_tamp.sim.layout import PHYSICS_HZ

try:
    import fcntl
except ImportError:  # Windows has no fcntl; pipes keep their size there
    fcntl = None  # type: ignore[assignment]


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
            action = env.scripted_action()
        except (KeyError, ValueError):
            pass  # no heuristic, or it has no answer (i is the table): the policy acts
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


def _serve(jobs: Any, results: Any, skill: str, points_per_object: int,
           config: PolicyConfig, physics_hz: int, layout: dict[str, Any]) -> None:
    """The worker: run the jobs arriving on ``jobs`` until None; send episodes on ``results``."""
    from atr_tamp.scene_graph import TaskVectorLayout
    from atr_tamp.sim.env import SkillEnv

    torch.set_num_threads(1)
    task_layout = TaskVectorLayout.from_dict(layout)
    env = SkillEnv(skill, points_per_object=points_per_object, physics_hz=physics_hz,
                   layout=task_layout)
    policy = PointCloudPolicy(skill, points_per_object, config, layout=task_layout)
    try:
        while (message := jobs.recv()) is not None:
            job, weights = message
            try:
                if weights is not None:
                    policy.load_state_dict({name: torch.from_numpy(value)
                                            for name, value in weights.items()})
                generator = torch.Generator().manual_seed(int(job.action_seed or 0))
                results.send(("episode", run_episode(env, policy, job, generator)))
            except Exception:  # noqa: BLE001 - the parent re-raises it with the traceback
                results.send(("error", traceback.format_exc()))
    finally:
        env.close()


def _enlarge_pipe(connection: Any) -> None:
    """Make the pipe under ``connection`` hold as much as the system lets one pipe hold.

    A job with the policy's weights is some 700 kB, more than a pipe's default 64 kB:
    sent while the worker runs an episode, it would block its sender until the episode
    ends. Linux lets a pipe grow to ``/proc/sys/fs/pipe-max-size`` (1 MB by default);
    elsewhere, or where that is less, a send blocks until the worker reads.
    """
    if fcntl is None or not hasattr(fcntl, "F_SETPIPE_SZ"):
        return
    try:
        limit = int(Path("/proc/sys/fs/pipe-max-size").read_text())
        fcntl.fcntl(connection.fileno(), fcntl.F_SETPIPE_SZ, limit)
    except (OSError, ValueError):
        pass


class CollectorProcess:
    """A worker process that collects episodes, in the order submitted, with a copy of the policy.

    Submit a job (with the policy's weights when they changed since the last job), do
    other work, then take its :class:`Episode` with :meth:`result`. Up to ``depth`` jobs
    may be in flight: the worker starts the next one as soon as it finishes the last,
    and each job runs with the weights sent with it or before it, so a run that submits
    the same jobs with the same weights gets the same episodes. Use it as a context
    manager, or call :meth:`close`.

    Args:
        skill: the skill whose episodes it collects.
        points_per_object: points in each object's cloud.
        config: the policy's architecture (its weights come with the jobs).
        physics_hz: the physics rate of the worker's world.
        depth: the most jobs submitted and not yet taken.
        layout: the task-vector layout of the observations (one skill context); the
            registry's when None. The worker is a new process: its skills are those of
            the installed plugins (``register_skill`` in this process does not reach it).
    """

    def __init__(self, skill: str, points_per_object: int, config: PolicyConfig,
                 physics_hz: int = PHYSICS_HZ, depth: int = 2,
                 layout: TaskVectorLayout | None = None) -> None:
        if depth < 1:
            raise ValueError(f"depth must be at least 1, got {depth}")
        layout = TaskVectorLayout(max_skill_contexts=1) if layout is None else layout
        context = multiprocessing.get_context("spawn")
        worker_jobs, self._jobs = context.Pipe(duplex=False)
        self._results, worker_results = context.Pipe(duplex=False)
        _enlarge_pipe(self._jobs)
        self._process = context.Process(target=_serve, daemon=True,
                                         args=(worker_jobs, worker_results, skill,
                                               points_per_object, config, physics_hz,
                                               layout.to_dict()))
        self._process.start()
        worker_jobs.close()
        worker_results.close()
        self.depth = depth
        self.in_flight = 0
        """Jobs submitted whose episodes were not taken yet."""

    def submit(self, job: Job, weights: dict[str, np.ndarray] | None = None) -> None:
        """Queue ``job``; ``weights`` replace the worker's policy before it runs."""
        if self.in_flight >= self.depth:
            raise RuntimeError(f"{self.depth} jobs are in flight; take a result() before "
                               f"submitting another")
        try:
            self._jobs.send((job, weights))
        except (BrokenPipeError, OSError) as error:
            raise RuntimeError(
                f"the collector process died (exit code {self._process.exitcode}); a "
                f"script that trains with collect_workers must guard its entry point with "
                f"'if __name__ == \"__main__\":' (workers are spawned)") from error
        self.in_flight += 1

    def result(self) -> Episode:
        """Wait for the episode of the oldest job in flight.

        Raises:
            RuntimeError: if no job is in flight, or the worker failed or died.
        """
        if not self.in_flight:
            raise RuntimeError("no job was submitted")
        self.in_flight -= 1
        try:
            kind, payload = self._results.recv()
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
                for _ in range(self.in_flight):
                    self._results.recv()
                self.in_flight = 0
                self._jobs.send(None)
            except (BrokenPipeError, EOFError, OSError):
                pass
            self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join()
        self._jobs.close()
        self._results.close()

    def __enter__(self) -> CollectorProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["CollectorProcess", "Episode", "Job", "policy_weights", "run_episode"]
