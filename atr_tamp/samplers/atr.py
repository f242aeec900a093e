"""Active Task Randomization: propose tasks that are feasible for the policy and diverse.

For each task it proposes, :class:`ATRSampler` draws ``batch_size`` candidates ``w``
from the prior ``p(w)``, embeds them with the task encoder ``phi`` and scores them as

    f(w) = value_weight * V(phi(w)) + beta * V(phi(w)) * d(phi(w), phi(w_K))

(the paper's score without the second ``V``, ``diversity_gate: none``: see
:class:`ATRConfig`),

where ``d`` is the Euclidean distance to the ``k_nearest``-th nearest neighbour among
the embeddings of a random subset (``neighbour_subset`` tasks) of the tasks already
trained on (``diversity_space: task_vector`` measures it between scaled task vectors
instead; ``diversity: log_distance`` takes its logarithm, the k-NN estimate of ``-log
p(w)`` up to scale and offset: see :class:`ATRConfig`). With fewer stored tasks than
``k_nearest`` the farthest stored task stands in for ``w_K``, and with none ``d`` is 0.
It then draws one candidate from ``softmax(f / temperature)`` (``selection:
novel_confident`` takes instead the most novel candidate among those V is confident of);
with probability ``epsilon`` it takes a task straight from the prior instead.
:meth:`ATRSampler.update` stores the tasks just run with their rewards and trains
``phi`` and ``V`` jointly for a few gradient steps on minibatches drawn from all stored
pairs (MSE on the binary reward). Embeddings of stored tasks are recomputed with the
current ``phi`` at every proposal, since ``phi`` keeps learning.

``value_weight = 0`` gives the paper's diversity-only ablation and ``beta = 0`` its
feasibility-only one; :class:`DiversityOnlySampler` and :class:`FeasibilityOnlySampler`
are ATR with those defaults, under their own names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import torch

from atr_tamp.samplers.base import Experience
from atr_tamp.samplers.common import (
    PriorSampler,
    TaskHistory,
    ValueLearningConfig,
    as_array,
    check_state,
    experience_arrays,
    seeded_encoder,
)
from atr_tamp.scene_graph import TaskVectorLayout
from atr_tamp.task import TaskParams
from atr_tamp.task_encoder import TaskEncoder

#: Smallest k-NN distance whose logarithm ``diversity: log_distance`` takes (a copy of a
#: stored task is at distance 0).
DISTANCE_FLOOR = 1e-3
#: The ways d enters the score (``ATRConfig.diversity``).
DIVERSITY_TERMS = ("distance", "log_distance")
#: What d is weighted by in the score (``ATRConfig.diversity_gate``).
DIVERSITY_GATES = ("none", "value")
#: How a proposal is picked from its scored batch (``ATRConfig.selection``).
SELECTIONS = ("softmax", "novel_confident")
#: Where d's distances are measured (``ATRConfig.diversity_space``).
DIVERSITY_SPACES = ("embedding", "task_vector")
#: Prior draws whose spread scales the task vectors under ``diversity_space: task_vector``.
SPREAD_DRAWS = 512


@dataclass
class ATRConfig(ValueLearningConfig):
    """Hyperparameters of :class:`ATRSampler`: the paper's, but three (see each).

    ``temperature``, ``diversity_gate`` and ``beta`` differ from the paper's, by
    measurement.
    """

    batch_size: int = 64
    """Candidate tasks drawn from the prior and scored for each proposed task."""
    beta: float = 1.0
    """Weight of the diversity term d(phi(w), phi(w_K)) in the score. The paper's 0.1 is
    for its ungated score (``diversity_gate: none``); with the gate, 1.0 is chosen by
    measurement (``diversity_gate``)."""
    value_weight: float = 1.0
    """Weight of the feasibility term V(phi(w)) in the score."""
    k_nearest: int = 5
    """K: diversity is the distance to the K-th nearest stored task."""
    neighbour_subset: int = 256
    """Stored tasks drawn at random per proposal to search the neighbours among."""
    temperature: float = 0.05
    """Temperature of the softmax over the scores: the scale of f. The paper takes f as
    the logits (1.0); with V in (0, 1) and beta = 0.1 the best of 64 candidates is then
    favoured by at most about e, and ATR proposes little that Uniform would not. 0.05 is
    chosen by measurement (``benchmarks/proposals.py``, docs/benchmarks.md): on place-onto's
    prior, over iterations 1001-2000, 0.53 of its proposals are feasible against Uniform's
    0.06 (0.09 at 1.0, 0.38 at 0.1), though less diverse than Uniform's."""
    epsilon: float = 0.1
    """Chance of taking a task straight from the prior instead of the scored batch."""
    diversity: str = "distance"
    """How d enters f: ``"distance"`` (the paper's), the k-th neighbour's distance, or
    ``"log_distance"``, its logarithm (floored at ``DISTANCE_FLOOR``). The paper defines
    diversity as the entropy ``E[-log p(w)]``, whose k-NN estimate is the log of that
    distance times the embedding's dimension, plus a constant: the log makes d
    independent of the embedding's scale and penalises a near-copy of a stored task
    more than it rewards one far from all of them."""
    diversity_gate: str = "value"
    """What weights d in f: ``"value"``, f = V + beta V d, so that novelty counts only as
    far as V expects success, or ``"none"``, the paper's f = V + beta d. A deviation from
    the paper: on these priors d prefers infeasible tasks (ROC-AUC 0.15-0.25 against
    feasibility in 7 runs, ``benchmarks/atr_terms.py``), since what is far from the tasks
    trained on is mostly what cannot be done. Measured (``docs/benchmarks.md``, "ATR
    with a value-gated diversity"), 2000 iterations, over iterations 1001-2000, the gate
    with beta 1.0 against the paper's score at beta 0.1: more proposals feasible
    (place-onto 0.69 / 0.65 / 0.66 against 0.53 / 0.47 / 0.53 on seeds 0 / 1 / 2,
    pull-with 0.79 against 0.76) and more training successes in all four runs; measured
    on every feasible proposal (``benchmarks/proposal_diversity.py``), farther apart on
    place-onto seed 2 (k-NN 5.26 against 5.12), on pull-with 5.15 against 4.84."""

    diversity_space: str = "embedding"
    """Where d's distances are measured: ``"embedding"`` (the paper's), in phi's learned
    embedding, or ``"task_vector"``, between task vectors scaled per dimension by the
    spread of ``SPREAD_DRAWS`` prior draws taken when the sampler is built (a space that
    does not train: the one the proposal audit's k-NN diversity is measured in)."""

    selection: str = "softmax"
    """How the proposal is picked from its batch: ``"softmax"``, a draw from
    ``softmax(f / temperature)`` (the paper's), or ``"novel_confident"``, the candidate
    with the largest d among those whose V is at least ``confidence`` (feasibility as a
    constraint, diversity as the objective), or the softmax draw when no candidate is
    that confident. ``benchmarks/selection_rules.py`` measures both at a run's V."""
    confidence: float = 0.5
    """The V a candidate needs under ``selection: novel_confident``."""

    def __post_init__(self) -> None:
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, "
                             f"got {self.selection!r}")
        if not 0.0 < self.confidence <= 1.0:
            raise ValueError(f"confidence must be in (0, 1], got {self.confidence!r}")
        if self.diversity_space not in DIVERSITY_SPACES:
            raise ValueError(f"diversity_space must be one of {', '.join(DIVERSITY_SPACES)}, "
                             f"got {self.diversity_space!r}")
        if self.diversity not in DIVERSITY_TERMS:
            raise ValueError(f"diversity must be one of {', '.join(DIVERSITY_TERMS)}, "
                             f"got {self.diversity!r}")
        if self.diversity_gate not in DIVERSITY_GATES:
            raise ValueError(f"diversity_gate must be one of {', '.join(DIVERSITY_GATES)}, "
                             f"got {self.diversity_gate!r}")


class Scores(NamedTuple):
    """The score of each candidate task and its two terms, as numpy arrays."""

    score: np.ndarray
    """f(w) = value_weight * value + beta * diversity (times value, gated by V)."""
    value: np.ndarray
    """V(phi(w)), the estimated success probability."""
    diversity: np.ndarray
    """d(phi(w), phi(w_K)), the distance to the K-th nearest stored task."""


class ATRSampler(PriorSampler):
    """The ATR task sampler for one skill.

    All randomness (candidates, the epsilon coin, the softmax draw, neighbour subsets,
    minibatches and the encoder's initial weights) comes from ``rng``, so a seeded
    generator makes the sampler reproducible without touching torch's global seed.
    """

    Config = ATRConfig

    def __init__(
        self,
        skill: str,
        rng: np.random.Generator,
        config: ATRConfig | None = None,
        layout: TaskVectorLayout | None = None,
        encoder: TaskEncoder | None = None,
    ) -> None:
        super().__init__(skill, rng, config, layout)
        if encoder is None:
            encoder = seeded_encoder(self.layout, self.config.encoder, rng)
        if encoder.layout != self.layout:
            raise ValueError("the encoder was built for another task-vector layout")
        self.encoder = encoder
        #: The per-dimension spread of prior draws (``diversity_space: task_vector``).
        self.spread: np.ndarray | None = None
        if self.config.diversity_space == "task_vector":
            _, draws = self.prior.sample_batch_vectors(skill, SPREAD_DRAWS)
            self.spread = draws.std(axis=0) + 1e-6
        self.optimizer = torch.optim.Adam(encoder.parameters(), lr=self.config.learning_rate)
        self.history = TaskHistory(self.layout.length)
        #: For each task of the last :meth:`propose`: whether it came straight from the prior.
        self.last_from_prior: tuple[bool, ...] = ()
        #: The loss of the last gradient step of :meth:`update` (``None`` before any).
        self.last_loss: float | None = None

    # -- the replay of trained tasks ---------------------------------------------------

    @property
    def num_stored(self) -> int:
        """Return the number of stored (task, reward) pairs."""
        return self.history.count

    def stored(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the stored task vectors ``(M, length)`` and rewards ``(M,)`` (views)."""
        return self.history.vectors(), self.history.rewards()

    # -- scoring -----------------------------------------------------------------------

    def _diversity_points(self, vectors: np.ndarray | torch.Tensor,
                          embeddings: torch.Tensor | None = None) -> torch.Tensor:
        """Return the points d measures distances between: phi's, or scaled task vectors."""
        if self.spread is None:
            return self.encoder.embed(vectors) if embeddings is None else embeddings
        plain = torch.as_tensor(np.asarray(vectors, dtype=np.float64) / self.spread)
        return plain.to(torch.float32)

    @torch.no_grad()
    def diversity_of(self, points: torch.Tensor) -> torch.Tensor:
        """Return ``d(w, w_K)`` for points ``(B, D)`` of d's space; see the module docstring.

        The points are embeddings ``phi(w)``, or under ``diversity_space: task_vector``
        the task vectors scaled by :attr:`spread`.
        """
        count = self.history.count
        if count == 0:
            return torch.zeros(points.shape[0], device=points.device)
        size = min(count, self.config.neighbour_subset)
        subset = self.rng.choice(count, size=size, replace=False)
        reference = self._diversity_points(self.history.vectors()[subset])
        distances = torch.cdist(points, reference)  # (B, size)
        if size < self.config.k_nearest:
            distance = distances.max(dim=1).values
        else:
            distance = distances.kthvalue(self.config.k_nearest, dim=1).values
        if self.config.diversity == "log_distance":
            return distance.clamp_min(DISTANCE_FLOOR).log()
        return distance

    @torch.no_grad()
    def values(self, vectors: np.ndarray | torch.Tensor) -> np.ndarray:
        """Return V(phi(w)) of a batch of task vectors (reads no random state)."""
        self.encoder.eval()
        _, values = self.encoder(vectors)
        return values.cpu().numpy()

    @torch.no_grad()
    def scores(self, vectors: np.ndarray | torch.Tensor) -> Scores:
        """Return the scores ``f(w)`` of a batch of task vectors and their two terms."""
        self.encoder.eval()
        embeddings, values = self.encoder(vectors)
        diversity = self.diversity_of(self._diversity_points(vectors, embeddings))
        novelty = diversity * values if self.config.diversity_gate == "value" else diversity
        score = self.config.value_weight * values + self.config.beta * novelty
        return Scores(score.cpu().numpy(), values.cpu().numpy(), diversity.cpu().numpy())

    # -- the sampler interface ---------------------------------------------------------

    def propose(self, n: int) -> list[TaskParams]:
        """Return ``n`` tasks, each picked from its own scored batch of candidates.

        With probability ``epsilon`` a task comes straight from the prior instead
        (:attr:`last_from_prior` records which did). All scored batches of one call
        share one forward pass and one neighbour subset.
        """
        cfg = self.config
        from_prior = self.rng.random(n) < cfg.epsilon
        scored = int(np.count_nonzero(~from_prior))
        picks: list[TaskParams] = []
        if scored:
            candidates, vectors = self.prior.sample_batch_vectors(
                self.skill, scored * cfg.batch_size)
            for row, p in enumerate(self._pick_distributions(self.scores(vectors), scored)):
                picks.append(candidates[row * cfg.batch_size + int(self.rng.choice(len(p), p=p))])
        tasks: list[TaskParams] = []
        scored_picks = iter(picks)
        for prior_draw in from_prior:
            tasks.append(self.prior.sample(self.skill) if prior_draw else next(scored_picks))
        self.last_from_prior = tuple(bool(flag) for flag in from_prior)
        return tasks

    def _pick_distributions(self, scores: Scores, batches: int) -> np.ndarray:
        """Return each batch's pick distribution ``(batches, batch_size)`` (``selection``)."""
        cfg = self.config
        logits = scores.score.reshape(batches, cfg.batch_size) / cfg.temperature
        logits -= logits.max(axis=1, keepdims=True)
        probabilities = np.exp(logits)
        probabilities /= probabilities.sum(axis=1, keepdims=True)
        if cfg.selection == "novel_confident":
            confident = scores.value.reshape(batches, cfg.batch_size) >= cfg.confidence
            novelty = np.where(confident, scores.diversity.reshape(batches, cfg.batch_size),
                               -np.inf)
            for row in np.flatnonzero(confident.any(axis=1)):
                best = novelty[row] == novelty[row].max()
                probabilities[row] = best / best.sum()
        return probabilities

    def update(self, experience: Experience) -> None:
        """Store the tasks just run with their rewards, then train ``phi`` and ``V``."""
        vectors, rewards = experience_arrays(experience, self.layout)
        if not len(rewards):
            return
        self.history.add(vectors, rewards)
        for _ in range(self.config.gradient_steps):
            batch, targets = self.history.minibatch(self.rng, self.config.train_batch_size)
            self.last_loss = self.encoder.fit_step(batch, targets, self.optimizer)

    # -- checkpoints -------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Return everything needed to resume: encoder, optimizer and the stored pairs."""
        return {
            "skill": self.skill,
            "layout": self.layout.to_dict(),
            "encoder": self.encoder.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            **self.history.state_dict(),
            **({} if self.spread is None else {"spread": self.spread.copy()}),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a state written by :meth:`state_dict`.

        Raises:
            ValueError: If the state belongs to another skill or task-vector layout.
        """
        check_state(state, self.skill, self.layout)
        self.encoder.load_state_dict(state["encoder"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.history.load_state_dict(state)
        if self.spread is not None and "spread" in state:
            self.spread = as_array(state["spread"])


@dataclass
class FeasibilityOnlyConfig(ATRConfig):
    """ATR's hyperparameters with no diversity term (``beta = 0``)."""

    beta: float = 0.0
    diversity_gate: str = "none"


@dataclass
class DiversityOnlyConfig(ATRConfig):
    """ATR's hyperparameters with no feasibility term (``value_weight = 0``).

    The paper's ungated d at its beta 0.1, alone.
    """

    value_weight: float = 0.0
    beta: float = 0.1
    diversity_gate: str = "none"


class FeasibilityOnlySampler(ATRSampler):
    """The paper's feasibility-only ablation: candidates scored by ``V(phi(w))`` alone."""

    Config = FeasibilityOnlyConfig


class DiversityOnlySampler(ATRSampler):
    """The paper's diversity-only ablation: candidates scored by the k-NN distance alone.

    ``phi`` still learns through ``V``'s loss, so the distances are measured in the
    same learned embedding as ATR's.
    """

    Config = DiversityOnlyConfig
