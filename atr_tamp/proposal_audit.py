"""Measure what a task sampler proposes: its feasibility, V's ranking, its diversity.

A measurement, never an input: the audit reads simulator truth (it builds each task in
a world of its own and lets the scripted oracle try it), draws with a random generator
of its own, and hands nothing back to training, so a run trains identically with the
audit on or off. Per evaluation window (the proposals since the last evaluation) it
reports:

* ``proposal_feasible``: the share of the audited proposals that are feasible (a
  reservoir sample of ``audit_proposals`` of them): the scene builds, the skill's action
  applies, its goal does not hold already, and the scripted policy succeeds in one
  attempt (blank for a skill without a scripted policy);
* ``value_auc``: the ROC-AUC of the sampler's V against feasibility on a fixed, seeded
  set of ``audit_auc_draws`` prior draws (default ``AUC_PRIOR_DRAWS``), topped up with
  the feasible-task generator's to a sixth feasible where the prior has too few; blank
  for a sampler without V (Uniform, PLR);
* over ``DIVERSITY_SAMPLE`` of the window's feasible audited proposals (blank with
  fewer): ``proposal_structures``, the distinct symbolic structures (types and facts up
  to renaming), ``proposal_type_sets``, the distinct multisets of object types, and
  ``proposal_knn``, the mean distance of each to its nearest other in the task-vector
  space scaled per dimension by the fixed AUC set's spread (an embedding that does not
  train).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from atr_tamp.task import PriorConfig, TaskParams, TaskPrior

#: Prior draws in the fixed set ``value_auc`` is measured on, unless a run sets its own;
#: the set is topped up with generator tasks to a sixth feasible (at most two thirds as
#: many draws again).
AUC_PRIOR_DRAWS = 300
#: Feasible proposals per window the diversity figures are computed over.
DIVERSITY_SAMPLE = 10
#: The curve's columns the audit fills.
AUDIT_COLUMNS = ("proposal_feasible", "value_auc", "proposal_structures",
                 "proposal_type_sets", "proposal_knn")


def roc_auc(scores: np.ndarray, labels: np.ndarray) -> float | None:
    """Return the ROC-AUC of ``scores`` for binary ``labels``; None if a class is empty.

    Ties count half (average ranks).
    """
    scores, labels = np.asarray(scores, dtype=float), np.asarray(labels, dtype=bool)
    positives, negatives = int(labels.sum()), int((~labels).sum())
    if not positives or not negatives:
        return None
    order = np.argsort(scores, kind="mergesort")
    ranks = np.empty(len(scores))
    ordered = scores[order]
    start = 0
    while start < len(ordered):  # average ranks over runs of equal scores
        stop = start
        while stop + 1 < len(ordered) and ordered[stop + 1] == ordered[start]:
            stop += 1
        ranks[order[start:stop + 1]] = (start + stop) / 2 + 1
        start = stop + 1
    return float((ranks[labels].sum() - positives * (positives + 1) / 2)
                 / (positives * negatives))


def structure_key(task: TaskParams) -> tuple:
    """Return a task's symbolic structure, the same for tasks equal up to renaming."""
    from atr_tamp.skill_action import canonical_renaming

    objects = task.scene.objects()
    facts = frozenset(task.scene.to_propositions())
    renaming = canonical_renaming(objects, facts)
    return (tuple(sorted((renaming[name], type_) for name, type_ in objects.items())),
            frozenset((fact[0], *(renaming[name] for name in fact[1:])) for fact in facts),
            (renaming[task.i], renaming[task.j]))


def type_set(task: TaskParams) -> tuple[str, ...]:
    """Return the sorted object types of a task's scene."""
    return tuple(sorted(task.scene.objects().values()))


def sampler_values(sampler: Any, vectors: np.ndarray) -> np.ndarray | None:
    """Return the sampler's V for task vectors, None for a sampler without V.

    Reads V only: nothing of the sampler's random state or training moves. An ensemble's
    (VDS's) V is its members' mean.
    """
    if not hasattr(sampler, "values"):
        return None
    values = np.asarray(sampler.values(vectors), dtype=float)
    return values.mean(axis=0) if values.ndim == 2 else values


@dataclass(frozen=True)
class DiversityFigures:
    """The diversity of one set of tasks (see :func:`diversity_figures`)."""

    structures: int
    """Distinct symbolic structures (types and facts up to renaming, and the targets)."""
    type_sets: int
    """Distinct multisets of object types."""
    knn: float
    """Mean distance of each task to its nearest other in the scaled task-vector space."""


def diversity_figures(tasks: Sequence[TaskParams], layout: Any,
                      spread: np.ndarray) -> DiversityFigures:
    """Return the diversity of ``tasks`` (at least two), their vectors scaled by ``spread``.

    ``spread`` is the per-dimension spread of a fixed set of task vectors (an embedding
    that does not train), so that figures over different sets of tasks compare.
    """
    if len(tasks) < 2:
        raise ValueError(f"diversity needs at least two tasks, got {len(tasks)}")
    scaled = np.stack([task.to_vector(layout) for task in tasks]) / (spread + 1e-6)
    distances = np.linalg.norm(scaled[:, None] - scaled[None], axis=-1)
    np.fill_diagonal(distances, np.inf)
    return DiversityFigures(len({structure_key(task) for task in tasks}),
                            len({type_set(task) for task in tasks}),
                            float(distances.min(axis=1).mean()))


@dataclass
class _Window:
    """The reservoir sample of one window's proposals (their task vectors)."""

    vectors: list[np.ndarray]
    seen: int = 0


class ProposalAudit:
    """The audit of one run's proposals (see the module docstring).

    Args:
        skill: The run's skill.
        prior: The run's prior (the AUC set is drawn from it).
        layout: The run's task-vector layout.
        seed: The run's seed; the audit's generator is its own, ``[seed, 3]``.
        per_window: Proposals audited per window (a reservoir sample).
        physics_hz: The physics rate of the audit's world.
        auc_draws: Prior draws in the AUC set; None means ``AUC_PRIOR_DRAWS``.
    """

    def __init__(self, skill: str, prior: PriorConfig, layout: Any, seed: int,
                 per_window: int, physics_hz: int, auc_draws: int | None = None) -> None:
        from atr_tamp.skill import get_skill

        self.skill, self.prior, self.layout = skill, prior, layout
        self.per_window, self.physics_hz = int(per_window), int(physics_hz)
        self.auc_draws = AUC_PRIOR_DRAWS if auc_draws is None else int(auc_draws)
        self.rng = np.random.default_rng([seed, 3])
        self.checkable = get_skill(skill).scripted_policy is not None
        self.window = _Window([])
        self.auc_vectors: np.ndarray | None = None
        self.auc_labels: np.ndarray | None = None
        self._env: Any = None

    # -- collecting ----------------------------------------------------------------------

    def add(self, task: TaskParams) -> None:
        """Offer one proposal to the window's reservoir sample."""
        window = self.window
        window.seen += 1
        if len(window.vectors) < self.per_window:
            window.vectors.append(task.to_vector(self.layout))
            return
        slot = int(self.rng.integers(window.seen))
        if slot < self.per_window:
            window.vectors[slot] = task.to_vector(self.layout)

    # -- measuring -----------------------------------------------------------------------

    def close_window(self, sampler: Any) -> dict[str, Any]:
        """Return the window's figures (``AUDIT_COLUMNS``) and start the next window."""
        vectors, self.window = self.window.vectors, _Window([])
        row: dict[str, Any] = dict.fromkeys(AUDIT_COLUMNS)
        if not self.checkable:
            return row
        self._ensure_auc_set()
        values = sampler_values(sampler, self.auc_vectors)
        if values is not None:
            auc = roc_auc(values, self.auc_labels)
            row["value_auc"] = None if auc is None else round(auc, 4)
        if not vectors:
            return row
        tasks = [self._decode(vector) for vector in vectors]
        feasible = [task for task in tasks if self.feasible(task)]
        row["proposal_feasible"] = round(len(feasible) / len(tasks), 4)
        row.update(self._diversity(feasible))
        return row

    def feasible(self, task: TaskParams) -> bool:
        """Return whether the task is feasible: it builds, applies, and the oracle solves it."""
        from atr_tamp.sim.generate import InfeasibleScene, check_realisable
        from atr_tamp.skill_action import skill_action

        action = skill_action(task.skill)
        try:
            check_realisable(task.scene)
        except InfeasibleScene:
            return False
        if ((task.i, task.j) not in action.applicable_actions(task.scene)
                or action.goal_held(task.scene, task.i, task.j)):
            return False
        env = self._world()
        try:
            env.reset(seed=int(self.rng.integers(2**31)),
                      options={"task": task.to_skill_task()})
            reward, _ = env.execute(env.scripted_action())
        except (InfeasibleScene, KeyError, ValueError, RuntimeError):
            return False
        return reward > 0.5

    def _diversity(self, feasible: list[TaskParams]) -> dict[str, Any]:
        if len(feasible) < DIVERSITY_SAMPLE:
            return {}
        picks = self.rng.choice(len(feasible), size=DIVERSITY_SAMPLE, replace=False)
        chosen = [feasible[int(k)] for k in picks]
        figures = diversity_figures(chosen, self.layout, self.auc_vectors.std(axis=0))
        return {"proposal_structures": figures.structures,
                "proposal_type_sets": figures.type_sets,
                "proposal_knn": round(figures.knn, 4)}

    def _ensure_auc_set(self) -> None:
        """Draw and label the fixed AUC set once (prior draws, topped up if need be)."""
        if self.auc_vectors is not None:
            return
        prior = TaskPrior(self.rng, self.prior, self.layout)
        tasks = prior.sample_batch(self.skill, self.auc_draws)
        labels = [self.feasible(task) for task in tasks]
        generator = TaskPrior(self.rng, PriorConfig(p_generator=1.0), self.layout)
        for _ in range(self.auc_draws * 2 // 3):
            if sum(labels) >= max(1, self.auc_draws // 6):
                break
            task = generator.sample(self.skill)
            tasks.append(task)
            labels.append(self.feasible(task))
        self.auc_vectors = np.stack([task.to_vector(self.layout) for task in tasks])
        self.auc_labels = np.asarray(labels, dtype=bool)

    def _decode(self, vector: np.ndarray) -> TaskParams:
        return TaskParams.from_vector(vector, self.layout)

    def _world(self) -> Any:
        if self._env is None:
            from atr_tamp.sim.env import SkillEnv

            self._env = SkillEnv(self.skill, physics_hz=self.physics_hz, layout=self.layout)
        return self._env

    def close(self) -> None:
        """Close the audit's world."""
        if self._env is not None:
            self._env.close()
            self._env = None

    # -- checkpoints ---------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Return the audit's state as plain data and arrays (the safe loader reads it)."""
        return {"rng": self.rng.bit_generator.state,
                "window": [vector.tolist() for vector in self.window.vectors],
                "seen": self.window.seen,
                "auc_vectors": None if self.auc_vectors is None else self.auc_vectors.tolist(),
                "auc_labels": None if self.auc_labels is None else self.auc_labels.tolist()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a state written by :meth:`state_dict`."""
        self.rng.bit_generator.state = state["rng"]
        self.window = _Window([np.asarray(v, dtype=np.float64) for v in state["window"]],
                              int(state["seen"]))
        if state["auc_vectors"] is not None:
            self.auc_vectors = np.asarray(state["auc_vectors"], dtype=np.float64)
            self.auc_labels = np.asarray(state["auc_labels"], dtype=bool)
