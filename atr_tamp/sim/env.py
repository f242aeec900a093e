"""Each registered skill as a one-step ``gymnasium.Env``.

``reset(seed=..., options={"task": w})`` builds the task ``w`` (a
:class:`~atr_tamp.sim.tasks.SkillTask`; without one, a feasible task is drawn with
:func:`~atr_tamp.sim.tasks.sample_task`) and returns the observation; ``step(action)``
runs the skill once (``Skill.execute``: the action clipped into its bounds, then its
primitive, on perception's view of the scene that the observation was taken from),
returns reward 1.0 on success and 0.0 otherwise
(:func:`~atr_tamp.sim.success.check`), and always terminates.

The observation is a ``Dict`` space of :func:`~atr_tamp.sim.observation.skill_observation`'s
``points``, ``mask``, ``targets`` and ``scene`` (see that module).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from atr_tamp.scene_graph import SceneGraph, TaskVectorLayout
from atr_tamp.sim.control import ControlConfig, Panda
from atr_tamp.sim.generate import InfeasibleScene, generate_scene
from atr_tamp.sim.handles import SkillWorld
from atr_tamp.sim.layout import PHYSICS_HZ
from atr_tamp.sim.observation import POINT_LIMIT, SCENE_LIMIT, skill_observation
from atr_tamp.sim.recording import Recorder, RecordingWorld
from atr_tamp.sim.success import check
from atr_tamp.sim.tasks import SkillTask, sample_task
from atr_tamp.skill import get_skill
from atr_tamp.vocabulary import MAX_OBJECTS

#: Sampled tasks whose scene cannot be built are drawn again, at most this often.
_MAX_DRAWS = 20


class SkillEnv(gymnasium.Env):
    """One skill as a single-step environment; see the module docstring.

    Args:
        skill: The name of a registered skill.
        points_per_object: Points in each object's cloud.
        render_mode: ``"rgb_array"`` to allow :meth:`render`, or ``None``.
        record_every: When set, keep a rendered frame every this many physics steps
            of :meth:`step` in :attr:`frames` (needs ``render_mode="rgb_array"``).
        gui: Open PyBullet's GUI.
        physics_hz: The world's physics rate (``World``'s ``physics_hz``).
        control: The arm's controller settings; ``ControlConfig()`` when omitted.
        layout: The task-vector layout of the observation's ``scene`` (one skill
            context); the registry's when omitted.

    Raises:
        SkillError: If the skill is not registered (or its plugin failed to load).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 12}

    def __init__(self, skill: str, points_per_object: int = 128,
                 render_mode: str | None = None, record_every: int | None = None,
                 gui: bool = False, physics_hz: int = PHYSICS_HZ,
                 control: ControlConfig | None = None,
                 layout: TaskVectorLayout | None = None) -> None:
        self.plugin = get_skill(skill)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.skill = skill
        self.render_mode = render_mode
        self.points_per_object = points_per_object
        self.layout = TaskVectorLayout(max_skill_contexts=1) if layout is None else layout
        bounds = self.plugin.bounds
        self.action_space = spaces.Box(np.array(bounds.low, dtype=np.float32),
                                       np.array(bounds.high, dtype=np.float32),
                                       dtype=np.float32)
        self.observation_space = spaces.Dict({
            "points": spaces.Box(-POINT_LIMIT, POINT_LIMIT,
                                 (MAX_OBJECTS, points_per_object, 3), np.float32),
            "mask": spaces.MultiBinary(MAX_OBJECTS),
            "targets": spaces.MultiDiscrete([MAX_OBJECTS, MAX_OBJECTS]),
            "scene": spaces.Box(-SCENE_LIMIT, SCENE_LIMIT, (self.layout.length,),
                                np.float32),
        })
        self.world = RecordingWorld(gui=gui, physics_hz=physics_hz)
        self.arm = Panda(self.world, control)
        self.task: SkillTask | None = None
        self._before: SceneGraph | None = None
        self._scene: SceneGraph | None = None
        self.view: SkillWorld | None = None
        """Perception's view of the scene the last observation saw: what the skill acts on."""
        self.frames: list[np.ndarray] = []
        self.record_every = record_every
        self._recorder = Recorder(self.world, every=record_every)
        self._rng = np.random.default_rng()

    # -- episodes ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        """Build a task and return its observation and ``info`` (``task``, ``draws``)."""
        super().reset(seed=seed)
        self._rng = np.random.default_rng(int(self.np_random.integers(2**63)))
        self.world.reset(seed=int(self._rng.integers(2**63)))
        task = (options or {}).get("task")
        if task is not None and task.skill != self.skill:
            raise ValueError(f"the task is for {task.skill}, this environment runs {self.skill}")
        draws = 0
        while True:
            draws += 1
            current = task if task is not None else sample_task(self.skill, self._rng)
            try:
                generate_scene(self.world, current.scene, self._rng)
                break
            except InfeasibleScene:
                if task is not None or draws >= _MAX_DRAWS:
                    raise
        self.task = current
        self.frames = []
        observation = self._observation()
        self._before = self._scene  # what held before the skill runs
        return observation, {"task": current, "draws": draws}

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        """Run the primitive once; return the observation, reward, True, False and ``info``.

        ``info`` holds ``clipped``, ``message``, ``steps``, ``completed``, ``success`` and
        ``reasons`` (why the success check failed).
        """
        reward, info = self.execute(action)
        return self._observation(), reward, True, False, info

    def execute(self, action: np.ndarray) -> tuple[float, dict]:
        """Run the primitive once and check success; return the reward and ``info``.

        :meth:`step` without the final observation, which a one-step episode's learner
        never reads (rendering and segmenting it took 5.5 ms of a 110-ms place-onto
        episode at 120 Hz).
        """
        if self.task is None:
            raise RuntimeError("call reset() before step()")
        task = self.task
        recording = bool(self.record_every) and self.render_mode == "rgb_array"
        self._recorder.frames = self.frames
        if recording:
            self._recorder.__enter__()
        try:
            outcome = self.plugin.execute(self.world, self.arm, task.i, task.j,
                                          np.asarray(action, dtype=float), self.view)
            verdict = check(self.world, self.skill, task.i, task.j, before=self._before)
        finally:
            if recording:
                self._recorder.__exit__(None, None, None)
        info = {"clipped": outcome.clipped, "message": outcome.message,
                "steps": outcome.steps, "completed": outcome.completed,
                "success": verdict.success, "reasons": verdict.reasons}
        return float(verdict.success), info

    def render(self) -> np.ndarray | None:
        """Return an RGB frame (height, width, 3) uint8 from the viewer camera."""
        if self.render_mode != "rgb_array":
            return None
        return self._recorder.frame()

    def close(self) -> None:
        """Disconnect the simulator."""
        self.world.close()

    # -- observation ---------------------------------------------------------------------
    def _observation(self) -> dict[str, np.ndarray]:
        assert self.task is not None
        task = self.task
        observation, self._scene, self.view = skill_observation(
            self.world, self.skill, task.i, task.j, task.env_context,
            self.points_per_object, self._rng, self.layout)
        return observation

    def scripted_action(self) -> np.ndarray:
        """Return the skill's scripted action (an oracle's) for the task, on this view.

        Raises:
            SkillError: If the skill has no scripted policy.
            RuntimeError: Before :meth:`reset`.
        """
        if self.task is None or self.view is None:
            raise RuntimeError("call reset() before scripted_action()")
        return self.plugin.scripted_action(self.world, self.task.i, self.task.j, self.view)
