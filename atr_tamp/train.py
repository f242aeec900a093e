"""The training loop of one skill: collect with the policy, learn from successes.

Every iteration (the paper collects one environment step per iteration):

1. the task sampler proposes one task ``w`` (``sampler.propose(1)``);
2. ``w.to_skill_task()`` is built in PyBullet (``SkillEnv.reset``); a task whose scene
   cannot be built gets reward 0 without an environment step and goes back to the
   sampler as infeasible (it is not stored in the replay buffer: it has no observation);
3. the policy samples an action (or, during the optional scripted warm-up, the scripted
   heuristic picks it) and the primitive runs once: reward 1 on success, else 0;
4. ``(observation, action, reward, task vector)`` goes into the replay buffer;
5. one gradient step (``gradient_steps``; at most ``updates_per_success`` per stored
   success over the run, when set) maximises the mean log-likelihood of a
   minibatch of *successful* pairs, once the buffer holds ``learning_starts`` of them
   (fitting the Gaussian to one or two successes collapses it onto their actions,
   which serve those two tasks only: measured, an untrained place-onto policy at 0.97
   on feasible tasks fell to 0.10-0.17 after imitating its one success);
6. ``sampler.update([(w, reward)])`` (ATR trains its task encoder and value head).

Every ``eval_every`` iterations (and after the last) the policy is evaluated with
deterministic actions on the skill's single-step problems (``problems/single_step/
<skill>/``) and on feasible tasks from :func:`~atr_tamp.sim.tasks.sample_task`; the
success rates go to ``learning_curve.csv`` and ``learning_curve.png``, and a
checkpoint (policy, optimiser, sampler state, replay buffer, every RNG state) goes to
``checkpoint.pt`` together with the policy alone in ``policy.pt``. ``train(...,
resume=True)`` continues from ``checkpoint.pt`` and gives the same result as a run that
was never interrupted.

All randomness flows from ``TrainConfig.seed`` through :func:`seed_everything` and a
few named generators whose states are checkpointed; evaluation draws from a generator
seeded afresh each time, so that evaluating does not change what training does and
every evaluation of a run sees the same episodes.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import random
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from atr_tamp.checkpoints import CheckpointError, as_array, load_checkpoint, save_checkpoint
from atr_tamp.collect import CollectorProcess, Episode, Job, policy_weights, run_episode
from atr_tamp.files import atomic_write
from atr_tamp.memory import keep_freed_memory
from atr_tamp.policy import WINNER_SEARCHES, PointCloudPolicy, PolicyConfig
from atr_tamp.progress import Status, TrainingProgress
from atr_tamp.proposal_audit import AUDIT_COLUMNS, ProposalAudit
from atr_tamp.sim.layout import PHYSICS_HZ
from atr_tamp.vocabulary import MAX_OBJECTS

#: Files a run writes into its output folder.
CONFIG_FILE = "config.yaml"
CURVE_CSV = "learning_curve.csv"
CURVE_PNG = "learning_curve.png"
CHECKPOINT_FILE = "checkpoint.pt"
POLICY_FILE = "policy.pt"
SUMMARY_FILE = "summary.json"
#: Columns of the learning-curve CSV.
CURVE_COLUMNS = ("iteration", "problem_success", "sampled_success", "wide_success",
                 "train_success", "successes_stored", "seconds", *AUDIT_COLUMNS)
#: What a run's checkpoint holds.
RUN_CHECKPOINT_KEYS = ("config", "iteration", "policy", "optimizer", "replay", "sampler", "rng",
                       "curve", "train_successes", "infeasible", "recent")
#: Config fields that may differ between a run and its resumption.
RESUMABLE_FIELDS = frozenset({"iterations", "eval_every", "eval_episodes",
                              "eval_sampled_episodes", "eval_wide_episodes",
                              "checkpoint_every", "log_every", "audit_proposals"})


@dataclass
class TrainConfig:
    """Hyperparameters of one training run (the paper's values are the defaults)."""

    skill: str = ""
    """The skill to train: a registered skill's name (required)."""
    sampler: str = "atr"
    """The task sampler, a key of ``atr_tamp.samplers.SAMPLERS``."""
    iterations: int = 10000
    """Training iterations; each collects one environment step."""
    learning_rate: float = 3e-4
    """Adam learning rate of the policy."""
    batch_size: int = 128
    """Successful (s, a) pairs per gradient step, drawn with replacement."""
    gradient_steps: int = 1
    """Policy gradient steps per iteration (once the buffer holds ``learning_starts``
    successes)."""
    learning_starts: int = 16
    """Successful transitions the replay buffer must hold before the policy learns."""
    updates_per_success: float | None = None
    """Most policy gradient steps per stored success, over the run (an update-to-data
    cap); None takes ``gradient_steps`` every iteration, as the paper does. A deviation
    for budgets with few successes: one step of 128 every iteration replays each of a
    few dozen successes hundreds of times, and the mean then fits their exploration
    noise and acts as noisily as the exploration (see ``docs/benchmarks.md``)."""
    eval_every: int = 1000
    """Evaluate (and checkpoint) every this many iterations, and after the last."""
    eval_episodes: int = 50
    """Deterministic episodes on the skill's single-step problems, cycled, per evaluation."""
    eval_sampled_episodes: int = 50
    """Deterministic episodes on feasible tasks from sample_task per evaluation."""
    eval_wide_episodes: int = 0
    """Deterministic episodes on the first tasks of the ``wide`` suite per evaluation
    (:mod:`atr_tamp.suites`: sizes over each type's whole range, kept where the scripted
    policy succeeds; the same tasks and seeds at every evaluation and for every run).
    0 (the default) leaves them out; a skill without a scripted policy has no wide suite.
    Building a skill's list the first time takes minutes (it is cached)."""
    audit_proposals: int = 50
    """Proposals per evaluation window whose feasibility the curve reports (a reservoir
    sample, checked in a world of its own with the scripted oracle; see
    :mod:`atr_tamp.proposal_audit`): a measurement, never fed to training. 0 turns the
    audit off."""
    audit_auc_draws: int | None = None
    """Prior draws in the fixed set the audit's value_auc is measured on (labelled once per
    run by the oracle); None means the audit's default, 300."""
    checkpoint_every: int | None = None
    """Write the resumable checkpoint every this many iterations; None means eval_every."""
    sampler_batch: int = 64
    """Candidate tasks a scoring sampler (ATR, its ablations, VDS) scores per proposal;
    uniform and plr draw no candidates."""
    sampler_options: dict[str, Any] = field(default_factory=dict)
    """The sampler's own hyperparameters: fields of ``SAMPLERS[sampler].Config`` (ATR's
    ``beta``, ``k_nearest``, ``neighbour_subset``, ``epsilon``; PLR's
    ``replay_probability``; ``encoder`` as a mapping), except ``prior`` and
    ``batch_size``, which the prior's fields here (``typed_targets`` ...) and
    ``sampler_batch`` set. Missing fields keep the sampler's defaults; the
    ``config.yaml`` a run writes lists them all (:meth:`resolved`)."""
    typed_targets: bool = True
    """Let the prior draw i and j among the objects whose types fit the skill's PDDL
    parameters (see PriorConfig; the default)."""
    applicable_targets: bool = False
    """Let the prior draw only tasks whose skill action applies (see
    ``PriorConfig.applicable_targets``: domain information, not an aid)."""
    p_generator: float = 0.0
    """Chance that the prior draws a feasible task of ``sample_task`` instead (see
    ``PriorConfig.p_generator``; 0, the default, is the paper's prior)."""
    generator_container_chance: float | None = None
    """Chance that those feasible tasks' scenes hold a container (see
    ``PriorConfig.generator_container_chance``); None keeps the generator's own."""
    generator_beside_rack_chance: float | None = None
    """Chance that an object of those scenes with a rack stands next to it (see
    ``PriorConfig.generator_beside_rack_chance``); None keeps the generator's own."""
    seed: int = 0
    """Seed of random, numpy, torch and every generator the run uses."""
    points_per_object: int = 128
    """Points in each object's segmented cloud."""
    physics_hz: int = PHYSICS_HZ
    """Physics steps per simulated second of the training and evaluation worlds (see
    ``World(physics_hz=...)``); the shipped checkpoints were trained at 120 Hz, the
    default, except push-under's, at 240 Hz (``docs/training.md`` says why)."""
    scripted_warmup_iterations: int = 0
    """Data bootstrap: during the first this many iterations, some episodes act with the
    scripted heuristic instead of the policy (0, the default, follows the paper)."""
    scripted_fraction: float = 0.5
    """Chance that a warm-up iteration acts with the scripted heuristic."""
    replay_capacity: int | None = None
    """Most transitions kept in the replay buffer (oldest dropped); None keeps all."""
    problems_dir: str | None = None
    """Folder of single-step problems to evaluate on; None means the skill's own
    (``Skill.problems``), else problems/single_step/<skill>."""
    log_every: int = 10
    """Refresh the progress bar's success rate and counts every this many iterations (0
    shows no bar, only the evaluations' lines)."""
    collect_workers: int = 0
    """Worker processes that collect episodes beside learning: 0 collects in the training
    process, one step after the other, as the paper's loop does; 1 collects in a second
    process while this one learns from the last episode and proposes the next task (two
    cores). The sampler's proposals then lag one iteration behind the episodes and the
    acting policy two (one without ``collect_ahead``), so a run's result depends on this
    setting (and not on anything else: the worker's episodes are as seeded as the
    loop's)."""
    collect_ahead: bool = True
    """With a collector, queue the next job before learning from the last episode, so
    that the worker need not wait for that learning (the acting policy lags two
    iterations); False queues it after, as runs before 2026-12-18 did (a lag of one).
    The shipped push-under recipe keeps False, so that its command still reproduces its
    checkpoint."""
    winner_search: str = "float32"
    """Precision of the learning step's search for each max-pool's winning point
    (``PointCloudPolicy.winner_search``): ``"float32"``, which every shipped checkpoint
    used, or ``"bfloat16"``, about a quarter faster a step where the CPU has bf16
    matrix units (AMX) and slower where it has not. The winners' values and the
    gradients stay float32; near-ties may go the other way, so a run differs."""
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    """Layer widths of the point-cloud policy."""

    def validate(self) -> None:
        """Raise ValueError naming the first field that is out of range."""
        from atr_tamp.samplers import SAMPLERS
        from atr_tamp.skill import REGISTRY

        if not self.skill:
            raise ValueError(f"no skill to train: set skill (--skill); registered skills: "
                             f"{', '.join(REGISTRY.names())}")
        skill = REGISTRY.get(self.skill)  # SkillError, a ValueError, names the skills
        if self.eval_wide_episodes and skill.scripted_policy is None:
            raise ValueError(f"eval_wide_episodes: {self.skill} has no scripted policy, so "
                             "no wide suite (its tasks are those the scripted policy solves)")
        if self.sampler not in SAMPLERS:
            raise ValueError(f"unknown sampler {self.sampler!r}; known samplers: "
                             f"{', '.join(SAMPLERS)}")
        for name in ("iterations", "eval_every", "batch_size", "points_per_object",
                     "sampler_batch", "gradient_steps", "learning_starts", "physics_hz"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        for name in ("eval_episodes", "eval_sampled_episodes", "eval_wide_episodes",
                     "scripted_warmup_iterations", "log_every"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must not be negative, got {getattr(self, name)}")
        if not 0.0 <= self.p_generator <= 1.0:
            raise ValueError(f"p_generator must be in [0, 1], got {self.p_generator}")
        for name in ("generator_container_chance", "generator_beside_rack_chance"):
            chance = getattr(self, name)
            if chance is not None and not 0.0 <= chance <= 1.0:
                raise ValueError(f"{name} must be in [0, 1] or null, got {chance}")
        if not 0.0 <= self.scripted_fraction <= 1.0:
            raise ValueError(f"scripted_fraction must be in [0, 1], got {self.scripted_fraction}")
        if self.learning_rate <= 0:
            raise ValueError(f"learning_rate must be positive, got {self.learning_rate}")
        if self.updates_per_success is not None and self.updates_per_success <= 0:
            raise ValueError(f"updates_per_success must be positive or null, got "
                             f"{self.updates_per_success}")
        if self.winner_search not in WINNER_SEARCHES:
            raise ValueError(f"winner_search must be one of {', '.join(WINNER_SEARCHES)}, "
                             f"got {self.winner_search!r}")
        if self.collect_workers not in (0, 1):
            raise ValueError(f"collect_workers must be 0 or 1, got {self.collect_workers}")
        for name in ("checkpoint_every", "replay_capacity", "audit_auc_draws"):
            value = getattr(self, name)
            if value is not None and value < 1:
                raise ValueError(f"{name} must be at least 1 or null, got {value}")
        self.sampler_config()

    def aids(self) -> list[dict[str, Any]]:
        """Return the aids this run uses: simulator truth that chooses what the learner sees.

        Each is ``{"name": ..., "value": ...}``; none is on by default (``[]``: the
        paper's regime). ``p_generator`` draws tasks from the feasible-task generator (a
        feasibility oracle), ``scripted_warmup_iterations`` lets the scripted heuristic
        (which reads true poses and sizes) act, with ``scripted_fraction``. What the
        policy observes and the frames its actions are taken in come from perception
        (segmented point clouds) in every run.
        """
        aids: list[dict[str, Any]] = []
        if self.p_generator > 0:
            aids.append({"name": "p_generator", "value": self.p_generator})
        if self.scripted_warmup_iterations > 0 and self.scripted_fraction > 0:
            aids.append({"name": "scripted_warmup_iterations",
                         "value": self.scripted_warmup_iterations})
            aids.append({"name": "scripted_fraction", "value": self.scripted_fraction})
        return aids

    def sampler_config(self) -> Any:
        """Return the sampler's own config (``SAMPLERS[sampler].Config``) for this run.

        Raises:
            ValueError: If ``sampler_options`` is not a mapping, names a field the
                sampler's config lacks or one this config sets, or a value out of range.
        """
        from atr_tamp.samplers import SAMPLERS
        from atr_tamp.task import PriorConfig

        if not isinstance(self.sampler_options, dict):
            raise ValueError(f"sampler_options must be a mapping of {self.sampler}'s "
                             f"config fields, got {self.sampler_options!r}")
        set_here = sorted(set(self.sampler_options) & set(SAMPLER_FIELDS_SET_HERE))
        if set_here:
            raise ValueError(f"sampler_options may not set {', '.join(set_here)}: "
                             + "; ".join(f"{name} comes from {SAMPLER_FIELDS_SET_HERE[name]}"
                                         for name in set_here))
        config_class = SAMPLERS[self.sampler].Config  # type: ignore[attr-defined]
        known = [f.name for f in dataclasses.fields(config_class)
                 if f.name not in SAMPLER_FIELDS_SET_HERE]
        unknown = sorted(set(self.sampler_options) - set(known))
        if unknown:
            raise ValueError(f"sampler_options of {self.sampler}: unknown field(s) "
                             f"{', '.join(unknown)}; known: {', '.join(known)}")
        options = _from_dict(config_class, self.sampler_options,
                             f"sampler_options of {self.sampler}")
        prior = PriorConfig(typed_targets=self.typed_targets,
                            applicable_targets=self.applicable_targets,
                            p_generator=self.p_generator,
                            generator_container_chance=self.generator_container_chance,
                            generator_beside_rack_chance=self.generator_beside_rack_chance)
        changes: dict[str, Any] = {"prior": prior}
        if "batch_size" in {f.name for f in dataclasses.fields(config_class)}:
            changes["batch_size"] = self.sampler_batch
        return dataclasses.replace(options, **changes)

    def resolved(self) -> TrainConfig:
        """Return a copy whose ``sampler_options`` list every field of the sampler's config."""
        options = _plain(dataclasses.asdict(self.sampler_config()))
        for name in SAMPLER_FIELDS_SET_HERE:
            options.pop(name, None)
        return dataclasses.replace(self, sampler_options=options)

    def to_dict(self) -> dict[str, Any]:
        """Return the config as plain data (tuples as lists), for YAML and checkpoints."""
        return _plain(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, data: dict[str, Any], origin: str = "the config") -> TrainConfig:
        """Return a config from plain data; unknown keys raise ValueError naming them."""
        return _from_dict(cls, data, origin)

    @classmethod
    def from_saved(cls, data: dict[str, Any], origin: str = "the run's config") -> TrainConfig:
        """Return the config a run saved (its ``config.yaml`` or checkpoint) as it ran.

        A run saves its sampler's every option (:meth:`resolved`), so an option missing
        from a saved config is one the sampler gained later: it takes the value the run
        ran with (``SAMPLER_OPTIONS_BEFORE``), not today's default.

        Raises:
            ValueError: For a field TrainConfig does not have, or a value out of range.
        """
        from atr_tamp.samplers import SAMPLERS

        options, sampler = data.get("sampler_options"), SAMPLERS.get(data.get("sampler", "atr"))
        if isinstance(options, dict) and options and sampler is not None:
            known = {f.name for f in dataclasses.fields(sampler.Config)}
            before = {name: value for name, value in SAMPLER_OPTIONS_BEFORE.items()
                      if name in known and name not in options}
            data = {**data, "sampler_options": {**options, **before}}
        return cls.from_dict(data, origin)

    @classmethod
    def from_yaml(cls, path: str | Path, saved: bool = False) -> TrainConfig:
        """Read a config from a YAML file (a mapping of field names; missing ones default).

        ``saved``: the file is a run's own ``config.yaml`` (see :meth:`from_saved`).

        Raises:
            OSError: If the file cannot be read.
            ValueError: If it is not a mapping or names an unknown field.
        """
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError as error:
            raise ValueError(f"{path}: not valid YAML: {error}") from error
        if not isinstance(data, dict):
            raise ValueError(f"{path}: a training config is a mapping of field names")
        return cls.from_saved(data, str(path)) if saved else cls.from_dict(data, str(path))

    def with_settings(self, settings: Sequence[str]) -> TrainConfig:
        """Return a copy with ``KEY=VALUE`` settings applied (``policy.components=4``).

        A dotted key reaches into a nested config; the value is read as YAML (``null``,
        ``true``, ``3e-4``, ``[64, 128]``).

        Raises:
            ValueError: naming the setting that is malformed or names an unknown field.
        """
        data = self.to_dict()
        for setting in settings:
            key, equals, text = setting.partition("=")
            if not equals or not key.strip():
                raise ValueError(f"setting {setting!r} is not KEY=VALUE")
            try:
                value = yaml.safe_load(text)
            except yaml.YAMLError as error:
                raise ValueError(f"setting {setting!r}: the value is not YAML: "
                                 f"{error}") from error
            *parents, name = key.strip().split(".")
            target = data
            # The sampler's options (``sampler_options.encoder.edge_dim``) are checked
            # against its config when the run starts; here they may name new keys.
            open_keys = parents[:1] == ["sampler_options"]
            for parent in parents:
                if open_keys and parent not in target:
                    target[parent] = {}
                if not isinstance(target.get(parent), dict):
                    raise ValueError(f"setting {setting!r}: {parent!r} is not a nested "
                                     f"config of TrainConfig")
                target = target[parent]
            if name not in target and not open_keys:
                raise ValueError(f"setting {setting!r}: unknown field {name!r}; known: "
                                 f"{', '.join(target)}")
            target[name] = value
        return TrainConfig.from_dict(data, "--set")

    def write_yaml(self, path: str | Path) -> Path:
        """Write the config as YAML, atomically."""
        return _atomic_write_text(path, yaml.safe_dump(self.to_dict(), sort_keys=False))


#: Sampler options added after runs were saved without them, with the value those runs
#: ran with (their behaviour before the option existed); see ``TrainConfig.from_saved``.
SAMPLER_OPTIONS_BEFORE: dict[str, Any] = {"diversity": "distance", "diversity_gate": "none"}
#: The fields of a sampler's config that TrainConfig's own fields set.
SAMPLER_FIELDS_SET_HERE = {
    "prior": "typed_targets, applicable_targets, p_generator and the generator chances",
    "batch_size": "sampler_batch",
}


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value


def _from_dict(cls: type, data: dict[str, Any], origin: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ValueError(f"{origin}: unknown {cls.__name__} field(s) {', '.join(unknown)}; "
                         f"known: {', '.join(fields)}")
    values: dict[str, Any] = {}
    for name, value in data.items():
        default = getattr(cls(), name)
        if dataclasses.is_dataclass(default):
            if not isinstance(value, dict):
                raise ValueError(f"{origin}: {name} must be a mapping")
            value = _from_dict(type(default), value, f"{origin}: {name}")
        elif isinstance(default, tuple) or (
                isinstance(value, list) and "tuple" in str(fields[name].type)):
            value = tuple(value)
        elif isinstance(value, str) and str(fields[name].type).startswith("float"):
            # YAML 1.1 reads 1e-4 (no dot) as a string.
            try:
                value = float(value)
            except ValueError as error:
                raise ValueError(f"{origin}: {name} must be a number, got {value!r}") from error
        values[name] = value
    return cls(**values)


def seed_everything(seed: int) -> None:
    """Seed ``random``, ``numpy`` and ``torch``, and run torch on one thread.

    This is the run's single seeding spot. PyBullet has no global seed: every
    ``SkillEnv.reset`` gets an explicit seed drawn from the run's generators. One torch
    thread, because the networks are tiny and more threads only contend (on a two-core
    machine they make a step ~100x slower) and because it keeps results reproducible.
    """
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    torch.set_num_threads(1)


# ----------------------------------------------------------------------------- files


def _atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    return atomic_write(path, lambda stream: stream.write(data))


def _atomic_write_text(path: str | Path, text: str) -> Path:
    return _atomic_write_bytes(path, text.encode())


def write_curve_csv(path: str | Path, rows: list[dict[str, Any]]) -> Path:
    """Write the learning-curve rows as CSV, atomically."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CURVE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: row.get(key, "") for key in CURVE_COLUMNS})
    return _atomic_write_text(path, buffer.getvalue())


def run_title(config: TrainConfig) -> str:
    """Return a run's title for plots and tables: skill, sampler and the aids it used."""
    aids = config.aids()
    used = ", ".join(f"{aid['name']}={aid['value']}" for aid in aids) if aids else "no aids"
    return f"{config.skill}, {config.sampler} ({used})"


def write_curve_png(path: str | Path, rows: list[dict[str, Any]], title: str) -> Path:
    """Plot the evaluation success rates against iterations as a PNG, atomically."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.4, 4.0), dpi=100, layout="constrained")
    axes = figure.subplots()
    series = (("problem_success", "single-step problems", "-"),
              ("sampled_success", "sampled tasks", "-"),
              ("wide_success", "wide-suite tasks", "-"),
              ("train_success", "training (last 100 episodes)", "-"),
              ("proposal_feasible", "proposals feasible (audit)", "--"),
              ("value_auc", "V's ROC-AUC on feasibility (audit)", ":"))
    for key, label, style in series:
        points = [(int(row["iteration"]), float(row[key])) for row in rows
                  if row.get(key) not in (None, "")]
        if points:
            iterations, rates = zip(*points, strict=True)
            axes.plot(iterations, rates, style, marker="o", markersize=3, label=label)
    axes.set(xlabel="iteration", ylabel="rate", ylim=(-0.02, 1.02), title=title)
    axes.grid(alpha=0.3)
    if axes.get_lines():
        axes.legend(loc="lower right", fontsize="small")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return _atomic_write_bytes(path, buffer.getvalue())


# ----------------------------------------------------------------------------- replay


class ReplayBuffer:
    """Every collected transition: observation, action, reward and task vector.

    Arrays grow geometrically; with ``capacity`` set, the oldest transitions are dropped.
    """

    def __init__(self, points_per_object: int, task_length: int,
                 capacity: int | None = None) -> None:
        self.points_per_object = points_per_object
        self.task_length = task_length
        self.capacity = capacity
        self.size = 0
        self._arrays = self._empty(0)

    def _empty(self, n: int) -> dict[str, np.ndarray]:
        from atr_tamp.scene_graph import TaskVectorLayout

        scene_length = TaskVectorLayout(max_skill_contexts=1).length
        return {
            "points": np.zeros((n, MAX_OBJECTS, self.points_per_object, 3), np.float32),
            "mask": np.zeros((n, MAX_OBJECTS), np.int8),
            "targets": np.zeros((n, 2), np.int64),
            "scene": np.zeros((n, scene_length), np.float32),
            "action": np.zeros((n, 6), np.float32),
            "reward": np.zeros(n, np.float32),
            "task": np.zeros((n, self.task_length), np.float32),
        }

    def add(self, obs: dict[str, np.ndarray], action: np.ndarray, reward: float,
            task_vector: np.ndarray) -> None:
        """Append one transition."""
        if self.capacity is not None and self.size >= self.capacity:
            for array in self._arrays.values():
                array[:-1] = array[1:].copy()
            self.size -= 1
        if self.size == len(self._arrays["reward"]):
            grown = self._empty(max(64, 2 * self.size))
            for key, array in self._arrays.items():
                grown[key][: self.size] = array[: self.size]
            self._arrays = grown
        row = self.size
        for key in ("points", "mask", "targets", "scene"):
            self._arrays[key][row] = obs[key]
        self._arrays["action"][row] = action
        self._arrays["reward"][row] = reward
        self._arrays["task"][row] = task_vector
        self.size += 1

    def successes(self) -> np.ndarray:
        """Return the indices of the successful transitions."""
        return np.flatnonzero(self._arrays["reward"][: self.size] > 0.5)

    def batch(self, indices: np.ndarray) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
        """Return the observations and actions at ``indices`` as tensors."""
        a = self._arrays
        obs = {"points": torch.from_numpy(a["points"][indices]),
               "mask": torch.from_numpy(a["mask"][indices].astype(np.float32)),
               "targets": torch.from_numpy(a["targets"][indices]),
               "scene": torch.from_numpy(a["scene"][indices])}
        return obs, torch.from_numpy(a["action"][indices])

    def state_dict(self) -> dict[str, Any]:
        """Return the stored transitions (copies trimmed to ``size``)."""
        return {key: array[: self.size].copy() for key, array in self._arrays.items()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore transitions written by :meth:`state_dict`."""
        self.size = len(state["reward"])
        self._arrays = {key: as_array(state[key]).copy() for key in self._empty(0)}


# ----------------------------------------------------------------------------- run


@dataclass
class TrainResult:
    """What a finished run reports."""

    iterations: int
    """Iterations done (over all resumptions)."""
    curve: list[dict[str, Any]]
    """The learning-curve rows."""
    train_successes: int
    """Successful training episodes."""
    infeasible: int
    """Proposed tasks whose scene could not be built."""
    timings: dict[str, float]
    """Seconds spent this session in setup (from the call to the first iteration: the
    world, the sampler, the networks, the checkpoint of a resumed run), env (reset+step),
    policy acting, learning, sampler, evaluation, and waiting for the collector process
    (with ``collect_workers``; env and acting then run in the worker, overlapping the
    rest)."""
    out_dir: Path
    """Where the files are."""
    aids: list[dict[str, Any]] = field(default_factory=list)
    """The aids the run used (``TrainConfig.aids``)."""

    def to_json(self) -> dict[str, Any]:
        """Return the summary as plain data."""
        final = self.curve[-1] if self.curve else {}
        return {"iterations": self.iterations,
                "aids": self.aids,
                "problem_success": final.get("problem_success"),
                "sampled_success": final.get("sampled_success"),
                "wide_success": final.get("wide_success"),
                "train_successes": self.train_successes,
                "infeasible": self.infeasible,
                "timings": {k: round(v, 3) for k, v in self.timings.items()},
                "out_dir": str(self.out_dir)}


def _problem_tasks(config: TrainConfig) -> list[Any]:
    from atr_tamp.resources import single_step_dir
    from atr_tamp.sim.tasks import task_from_problem
    from atr_tamp.skill import REGISTRY

    shipped = REGISTRY.get(config.skill).problems
    folder = (Path(config.problems_dir) if config.problems_dir is not None
              else Path(shipped) if shipped is not None else single_step_dir(config.skill))
    if not folder.is_dir():
        return []
    return [task_from_problem(path, config.skill) for path in sorted(folder.glob("*.pddl"))]


def _wide_episodes(config: TrainConfig) -> list[Any]:
    """Return the wide-suite episodes a run evaluates on (none unless it asks for them)."""
    from atr_tamp.suites import wide_episodes

    if not config.eval_wide_episodes:
        return []
    return wide_episodes(config.skill, config.eval_wide_episodes, physics_hz=config.physics_hz)


def _evaluate(env: Any, policy: PointCloudPolicy, config: TrainConfig, problems: list[Any],
              wide: list[Any]) -> tuple[float | None, float | None, float | None]:
    """Return the deterministic success rates on the problems, sampled and wide tasks."""
    from atr_tamp.sim.generate import InfeasibleScene

    # The same episodes at every evaluation (independent of the training generators), so
    # that the curve's changes come from the policy, not from drawing other tasks: with
    # 20 fresh tasks per evaluation, the untrained policy's rate alone moved by +-0.1.
    seeds = np.random.default_rng([config.seed, 1])

    def run(task: Any | None, seed: int | None = None) -> float:
        seed = int(seeds.integers(2**31)) if seed is None else seed
        try:
            obs, _ = env.reset(seed=seed, options={"task": task} if task is not None else None)
        except (InfeasibleScene, RuntimeError):
            return 0.0
        reward, _ = env.execute(policy.act(obs, deterministic=True))
        return float(reward)

    problem_rate = sampled_rate = wide_rate = None
    if problems and config.eval_episodes:
        rewards = [run(problems[k % len(problems)]) for k in range(config.eval_episodes)]
        problem_rate = float(np.mean(rewards))
    if config.eval_sampled_episodes:
        rewards = [run(None) for _ in range(config.eval_sampled_episodes)]
        sampled_rate = float(np.mean(rewards))
    if wide:
        # The suite's own seeds, drawn after the others: the other rates stay as they were.
        wide_rate = float(np.mean([run(episode.task, episode.seed) for episode in wide]))
    return problem_rate, sampled_rate, wide_rate


def _allowed_steps(config: TrainConfig, successes: int, updates: int) -> int:
    """Return the policy gradient steps of this iteration (see ``updates_per_success``)."""
    if config.updates_per_success is None:
        return config.gradient_steps
    room = int(config.updates_per_success * successes) - updates
    return max(0, min(config.gradient_steps, room))


def _rng_state(rng: np.random.Generator) -> dict[str, Any]:
    return rng.bit_generator.state


#: The files a run writes (``clear_run`` deletes exactly these).
RUN_FILES = (CONFIG_FILE, CURVE_CSV, CURVE_PNG, CHECKPOINT_FILE, POLICY_FILE, SUMMARY_FILE)


def _remove_partial_writes(out: Path) -> None:
    """Delete the temporary files of a run's atomic writes that a killed process left.

    Called with the folder's lock held, so no live writer owns them.
    """
    for name in RUN_FILES:
        for partial in out.glob(f".{name}.*.tmp"):
            partial.unlink(missing_ok=True)


def clear_run(out: str | Path) -> list[str]:
    """Delete a run's files from ``out`` (other files stay); return the names deleted."""
    deleted = []
    for name in RUN_FILES:
        path = Path(out) / name
        if path.is_file():
            path.unlink()
            deleted.append(name)
    return deleted


def _run_layout(state: dict[str, Any], path: Path) -> Any:
    """Return the task-vector layout a checkpointed run used (its skill codes).

    Runs record it; runs written before did so only in their sampler's state.

    Raises:
        CheckpointError: If the checkpoint records no layout at all.
    """
    from atr_tamp.scene_graph import SceneGraphError, TaskVectorLayout

    sampler_state = state.get("sampler")
    plain = state.get("layout") or (sampler_state.get("layout")
                                    if isinstance(sampler_state, dict) else None)
    if plain is None:
        raise CheckpointError(f"{path}: the run does not record the skill codes of its task "
                              f"vectors (written before runs recorded them), so it cannot "
                              f"be resumed; start a new run")
    try:
        return TaskVectorLayout.from_dict(plain)
    except SceneGraphError as error:
        raise CheckpointError(f"{path}: its task-vector layout is invalid: {error}") from error


def changed_fields(saved: TrainConfig, wanted: TrainConfig) -> list[str]:
    """Return the fields in which ``wanted`` may not resume a run made with ``saved``.

    Both are compared resolved (every sampler option listed); ``RESUMABLE_FIELDS`` may
    differ.
    """
    before, after = saved.resolved().to_dict(), wanted.resolved().to_dict()
    return [name for name in before if name not in RESUMABLE_FIELDS
            and before[name] != after[name]]


def _saved_state(config: TrainConfig, path: Path) -> dict[str, Any]:
    """Return the checkpoint of the run in ``path``'s folder, checked against ``config``.

    Raises:
        FileNotFoundError: If there is no checkpoint.
        CheckpointError: If it cannot be read or is not a run's checkpoint.
        ValueError: If it was written with another config (beyond ``RESUMABLE_FIELDS``).
    """
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no checkpoint to resume from; start the run "
                                f"without --resume")
    state = load_checkpoint(path, RUN_CHECKPOINT_KEYS)
    changed = changed_fields(TrainConfig.from_saved(state["config"], str(path)), config)
    if changed:
        raise ValueError(f"{path}: the run was started with other {', '.join(changed)}; "
                         f"resume with the same config (only "
                         f"{', '.join(sorted(RESUMABLE_FIELDS))} may change)")
    return state


class _Run:
    """One training run: its networks, buffers, generators and counters, and its loop.

    The parts are built in a fixed order from the seed (the sampler, then the policy),
    so that a resumed run, which then overwrites them from its checkpoint, and a run
    that was never interrupted go on identically.
    """

    def __init__(self, config: TrainConfig, out: Path, state: dict[str, Any] | None,
                 progress: Callable[[str], None] | None) -> None:
        from atr_tamp.samplers import make_sampler
        from atr_tamp.scene_graph import TaskVectorLayout

        self.config, self.out = config, out
        self.checkpoint_path = out / CHECKPOINT_FILE
        seed_everything(config.seed)
        # Named generators, each checkpointed: the sampler's, the collection loop's (env
        # seeds, warm-up coins, minibatches) and torch's for action noise.
        self.sampler_rng = np.random.default_rng([config.seed, 0])
        self.loop_rng = np.random.default_rng([config.seed, 2])
        self.action_gen = torch.Generator().manual_seed(config.seed)
        self.layout = (_run_layout(state, self.checkpoint_path) if state is not None
                       else TaskVectorLayout(max_skill_contexts=1))
        self.sampler = make_sampler(config.sampler, config.skill, self.sampler_rng,
                                    config.sampler_config(), self.layout)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(config.seed)
            self.policy = PointCloudPolicy(config.skill, config.points_per_object,
                                           config.policy, layout=self.layout)
        self.policy.winner_search = config.winner_search
        self.policy.aids = config.aids()
        self.optimizer = torch.optim.Adam(self.policy.parameters(), lr=config.learning_rate)
        self.replay = ReplayBuffer(config.points_per_object, self.layout.length,
                                   config.replay_capacity)
        self.audit = (ProposalAudit(config.skill, config.sampler_config().prior,
                                    self.layout, config.seed, config.audit_proposals,
                                    config.physics_hz, config.audit_auc_draws)
                      if config.audit_proposals else None)
        self.start, self.curve = 0, []
        self.train_successes = self.infeasible = self.step_errors = self.updates = 0
        self.recent: list[float] = []
        self.loss = float("nan")
        if state is not None:
            self._restore(state)
        self.timings = {"setup": 0.0, "env": 0.0, "act": 0.0, "learn": 0.0, "sampler": 0.0,
                        "eval": 0.0, "audit": 0.0, "wait": 0.0}
        self.label = f"{config.skill}/{config.sampler}"
        self.bar = TrainingProgress(self.label, config.iterations, self.start,
                                    config.log_every, progress)
        # The curve's seconds count the whole run, across resumptions (up to its last row).
        self.seconds_before = float(self.curve[-1]["seconds"]) if self.curve else 0.0
        self.env: Any = None
        self.collector: CollectorProcess | None = None

    # -- checkpoints ---------------------------------------------------------------------

    def _restore(self, state: dict[str, Any]) -> None:
        """Overwrite every part with the checkpoint's."""
        try:
            self.policy.load_state_dict(state["policy"])
            self.optimizer.load_state_dict(state["optimizer"])
            self.replay.load_state_dict(state["replay"])
            self.sampler_rng.bit_generator.state = state["rng"]["sampler"]
            self.loop_rng.bit_generator.state = state["rng"]["loop"]
            self.action_gen.set_state(state["rng"]["action"])
            if state["sampler"] is not None:
                self.sampler.load_state_dict(state["sampler"])  # type: ignore[attr-defined]
            random.setstate(state["rng"]["python"])
            np.random.set_state(state["rng"]["numpy"])
            torch.set_rng_state(state["rng"]["torch"])
            self.start, self.curve = int(state["iteration"]), list(state["curve"])
            self.train_successes = int(state["train_successes"])
            self.infeasible = int(state["infeasible"])
            self.recent = list(state["recent"])
            self.updates = int(state.get("updates", 0))
            if self.audit is not None and state.get("audit") is not None:
                self.audit.load_state_dict(state["audit"])
        except (KeyError, TypeError, ValueError, RuntimeError, IndexError) as error:
            raise CheckpointError(f"{self.checkpoint_path}: does not fit this run's policy, "
                                  f"optimiser, replay buffer or sampler: {error}") from error

    def write_checkpoint(self, iteration: int) -> None:
        """Write ``checkpoint.pt`` (everything to resume from) and ``policy.pt``."""
        sampler = self.sampler
        save_checkpoint({
            "config": self.config.to_dict(),
            "aids": self.config.aids(),
            "layout": self.layout.to_dict(),
            "iteration": iteration,
            "policy": self.policy.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "replay": self.replay.state_dict(),
            "sampler": (sampler.state_dict()  # type: ignore[attr-defined]
                        if hasattr(sampler, "state_dict") else None),
            "rng": {"sampler": _rng_state(self.sampler_rng),
                    "loop": _rng_state(self.loop_rng),
                    "action": self.action_gen.get_state(), "python": random.getstate(),
                    "numpy": np.random.get_state(), "torch": torch.get_rng_state()},
            "curve": self.curve, "train_successes": self.train_successes,
            "infeasible": self.infeasible, "recent": self.recent, "updates": self.updates,
            "audit": None if self.audit is None else self.audit.state_dict(),
        }, self.checkpoint_path)
        self.policy.save(self.out / POLICY_FILE)

    # -- the steps of an iteration ---------------------------------------------------------

    def evaluate(self, iteration: int, episodes: tuple[list[Any], list[Any]],
                 began: float) -> None:
        """Evaluate the policy on (problems, wide episodes), add the curve's row, write it."""
        config = self.config
        clock = time.perf_counter()
        problem_rate, sampled_rate, wide_rate = _evaluate(self.env, self.policy, config,
                                                          *episodes)
        self.timings["eval"] += time.perf_counter() - clock
        clock = time.perf_counter()
        audited = {} if self.audit is None else self.audit.close_window(self.sampler)
        self.timings["audit"] += time.perf_counter() - clock
        recent = self.recent
        self.curve.append({"iteration": iteration, "problem_success": problem_rate,
                           "sampled_success": sampled_rate, "wide_success": wide_rate,
                           "train_success": float(np.mean(recent)) if recent else None,
                           "successes_stored": len(self.replay.successes()),
                           "seconds": round(self.seconds_before + time.perf_counter() - began,
                                            2), **audited})
        write_curve_csv(self.out / CURVE_CSV, self.curve)
        write_curve_png(self.out / CURVE_PNG, self.curve, run_title(config))
        wide = "" if wide_rate is None else f", wide {_rate(wide_rate)}"
        self.bar.say(f"[{self.label}] eval at {iteration}: problems "
                     f"{_rate(problem_rate)}, sampled {_rate(sampled_rate)}{wide}")

    def prepare(self, iteration: int) -> tuple[Any, Job]:
        """Propose the iteration's task and draw its episode's seeds."""
        config = self.config
        clock = time.perf_counter()
        task = self.sampler.propose(1)[0]
        self.timings["sampler"] += time.perf_counter() - clock
        if self.audit is not None:
            self.audit.add(task)
        env_seed = int(self.loop_rng.integers(2**31))
        warm = (iteration <= config.scripted_warmup_iterations
                and self.loop_rng.random() < config.scripted_fraction)
        job = Job(task.to_skill_task(), env_seed, warm)
        if self.collector is not None:
            job.action_seed = int(self.loop_rng.integers(2**31))
        return task, job

    def record(self, iteration: int, task: Any, episode: Episode) -> None:
        """Store an episode and count it."""
        self.timings["env"] += episode.env_seconds
        self.timings["act"] += episode.act_seconds
        if episode.obs is None:
            self.infeasible += 1
        else:
            if episode.error:
                self.step_errors += 1
                if self.step_errors <= 3:
                    self.bar.say(f"[{self.config.skill}] iteration {iteration}: "
                                 f"{episode.error}")
            self.replay.add(episode.obs, episode.action, episode.reward,
                            task.to_vector(self.layout))
            self.train_successes += int(episode.reward > 0.5)
        self.recent = (self.recent + [episode.reward])[-100:]

    def learn(self) -> None:
        """Take the iteration's gradient steps on the stored successes."""
        config, policy = self.config, self.policy
        clock = time.perf_counter()
        wins = self.replay.successes()
        if len(wins) >= config.learning_starts:
            for _ in range(_allowed_steps(config, len(wins), self.updates)):
                picks = wins[self.loop_rng.integers(len(wins), size=config.batch_size)]
                batch_obs, actions = self.replay.batch(picks)
                objective = -policy.log_prob(batch_obs, actions).mean()
                self.optimizer.zero_grad()
                objective.backward()
                self.optimizer.step()
                self.loss = float(objective.detach())
                self.updates += 1
        self.timings["learn"] += time.perf_counter() - clock

    def update_sampler(self, task: Any, episode: Episode) -> None:
        """Hand the episode's reward to the sampler."""
        clock = time.perf_counter()
        self.sampler.update([(task, episode.reward)])
        self.timings["sampler"] += time.perf_counter() - clock

    def absorb(self, iteration: int, task: Any, episode: Episode) -> None:
        """Store an episode, learn from the successes, and update the sampler."""
        self.record(iteration, task, episode)
        self.learn()
        self.update_sampler(task, episode)

    def status(self) -> Status:
        """Return the progress bar's status: the live success rate and the counts."""
        recent = self.recent
        return Status(float(np.mean(recent)) if recent else 0.0, len(recent),
                      self.train_successes, self.infeasible, self.loss)

    # -- the loop ----------------------------------------------------------------------------

    def run(self, entered: float) -> None:
        """Run the iterations from the checkpoint's (or 0) to ``config.iterations``."""
        from atr_tamp.sim.env import SkillEnv

        config = self.config
        self.env = SkillEnv(config.skill, points_per_object=config.points_per_object,
                            physics_hz=config.physics_hz, layout=self.layout)
        episodes = (_problem_tasks(config), _wide_episodes(config))
        checkpoint_every = config.checkpoint_every or config.eval_every
        began = time.perf_counter()
        if config.collect_workers:
            self.collector = CollectorProcess(config.skill, config.points_per_object,
                                              config.policy, config.physics_hz,
                                              layout=self.layout)
        threads = torch.get_num_threads()
        if self.collector is not None:
            torch.set_num_threads(1)  # the worker has the other core
        step = (self._in_process if self.collector is None
                else _CollectorSteps(self).step)
        self.timings["setup"] = time.perf_counter() - entered
        try:
            if self.start == 0:
                # The untrained policy's rates: where the learning curve starts from.
                self.evaluate(0, episodes, began)
            for iteration in range(self.start + 1, config.iterations + 1):
                last = iteration == config.iterations
                boundary = (iteration % config.eval_every == 0 or last
                            or iteration % checkpoint_every == 0)
                step(iteration, boundary)
                self.bar.advance(iteration, self.status() if self.bar.due(iteration) else None)
                if iteration % config.eval_every == 0 or last:
                    self.evaluate(iteration, episodes, began)
                if iteration % checkpoint_every == 0 or last:
                    self.write_checkpoint(iteration)
        finally:
            self.bar.close()
            if self.collector is not None:
                self.collector.close()
                torch.set_num_threads(threads)
            self.env.close()
            if self.audit is not None:
                self.audit.close()

    def _in_process(self, iteration: int, boundary: bool) -> None:
        """Collect the iteration's episode here, then learn from it."""
        task, job = self.prepare(iteration)
        self.absorb(iteration, task, run_episode(self.env, self.policy, job, self.action_gen))


class _CollectorSteps:
    """The iterations of a run whose episodes a collector process collects.

    While the worker collects an iteration's episode this process learns from the last
    one and proposes the next task, with the sampler updated on the last episode. With
    ``collect_ahead`` the next job is sent at once, carrying the weights learned before
    the last episode, and waits in the worker's queue (two jobs in flight); without, it
    is sent at the next iteration, after that learning.
    """

    def __init__(self, run: _Run) -> None:
        self.run = run
        self.in_flight: deque[Any] = deque()  # the tasks of the jobs submitted, oldest first
        self.pending: tuple[int, Any, Episode] | None = None  # collected, not learned from
        self.prepared: tuple[Any, Job] | None = None  # proposed, not yet sent
        self.sent_updates = -1

    def send(self, task: Any, job: Job) -> None:
        """Submit a job, with the policy's weights when they changed since the last."""
        run = self.run
        assert run.collector is not None
        run.collector.submit(job, policy_weights(run.policy)
                             if run.updates != self.sent_updates else None)
        self.sent_updates = run.updates
        self.in_flight.append(task)

    def step(self, iteration: int, boundary: bool) -> None:
        """Run one iteration; at a boundary, end it with nothing in flight."""
        run, ahead = self.run, self.run.config.collect_ahead
        assert run.collector is not None
        if self.prepared is not None:  # proposed last iteration (not collect_ahead)
            self.send(*self.prepared)
            self.prepared = None
        elif not self.in_flight:  # the run's first iteration, or the first after a boundary
            self.send(*run.prepare(iteration))
        if self.pending is not None:
            run.record(*self.pending)
            if not ahead:
                run.learn()
            run.update_sampler(*self.pending[1:])
        if not boundary:
            upcoming = run.prepare(iteration + 1)
            if ahead:
                self.send(*upcoming)
            else:
                self.prepared = upcoming
        if self.pending is not None and ahead:
            run.learn()
        clock = time.perf_counter()
        self.pending = (iteration, self.in_flight.popleft(), run.collector.result())
        run.timings["wait"] += time.perf_counter() - clock
        if boundary:
            # Nothing is in flight at an evaluation or a checkpoint, so that a resumed
            # run goes on exactly as this one does.
            run.absorb(*self.pending)
            self.pending = None


def train(config: TrainConfig, out_dir: str | Path, resume: bool = False,
          progress: Callable[[str], None] | None = None, fresh: bool = False,
          overwrite: bool = False) -> TrainResult:
    """Train ``config.skill``'s policy, writing curve, config and checkpoints to ``out_dir``.

    The run holds the folder's lock (``atr_tamp.runlock``) from start to end: a second
    run into it is refused.

    Args:
        config: The run's hyperparameters.
        out_dir: The output folder (created if missing).
        resume: Continue from ``out_dir/checkpoint.pt`` up to ``config.iterations``.
        progress: Where progress lines go (a status line every ``config.log_every``
            iterations, and the evaluations); ``None`` draws a progress bar on stderr
            instead, with the evaluations printed above it.
        fresh: Refuse a folder that holds files (unless ``overwrite``), as ``atr-train``
            does without ``--resume``.
        overwrite: With ``fresh``, delete an earlier run's files (``RUN_FILES``) first.

    Raises:
        ValueError: If the config is invalid or does not match the run being resumed
            (``CheckpointError``, a ValueError, when the checkpoint cannot be read), the
            folder is in use (``RunLocked``) or, with ``fresh``, not empty.
        FileNotFoundError: If ``resume`` is set and there is no checkpoint.
    """
    from atr_tamp.runlock import LOCK_FILE, RunLock

    entered = time.perf_counter()
    config.validate()
    config = config.resolved()
    keep_freed_memory()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out} is a file, not a folder")
    with RunLock(out):
        _remove_partial_writes(out)
        held = sorted(path.name for path in out.iterdir() if path.name != LOCK_FILE)
        if fresh and held:
            if not overwrite:
                shown = ", ".join(held[:5]) + (", ..." if len(held) > 5 else "")
                raise ValueError(f"{out} is not empty (it holds {shown}); continue its run "
                                 f"with --resume, start over in it with --overwrite, or "
                                 f"give another folder")
            clear_run(out)
        state = _saved_state(config, out / CHECKPOINT_FILE) if resume else None
        run = _Run(config, out, state, progress)
        del state
        config.write_yaml(out / CONFIG_FILE)
        run.run(entered)
        result = TrainResult(max(config.iterations, run.start), run.curve,
                             run.train_successes, run.infeasible, run.timings, out,
                             config.aids())
        _atomic_write_text(out / SUMMARY_FILE, json.dumps(result.to_json(), indent=2) + "\n")
    return result


def _rate(rate: float | None) -> str:
    return "n/a" if rate is None else f"{rate:.2f}"


__all__ = [
    "RUN_FILES",
    "ReplayBuffer",
    "TrainConfig",
    "TrainResult",
    "changed_fields",
    "clear_run",
    "seed_everything",
    "train",
    "write_curve_csv",
    "write_curve_png",
]
