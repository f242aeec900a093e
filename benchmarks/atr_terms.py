"""What ATR's two terms prefer: V and the k-NN diversity against feasibility, per run.

    python benchmarks/atr_terms.py RUN [RUN ...] [--batches 200] [--seed 0]
        [--out docs/benchmarks.md] [--section atr-terms]

For each training run of ATR or an ablation (a folder with ``checkpoint.pt``) it restores
the sampler as the run left it (task encoder, V and the stored tasks) and its proposal
audit's fixed set of prior draws labelled feasible or not (``atr_tamp.proposal_audit``:
measured by the scripted oracle, never seen by the run), and reports:

* ``AUC V``, ``AUC d``, ``AUC f``: the ROC-AUC against feasibility of the value, of the
  diversity term ``d(phi(w), phi(w_K))`` and of the score ``f = V + beta d``: above 0.5 a
  term prefers feasible tasks, below 0.5 infeasible ones;
* ``AUC d, task vector``: the same for the k-NN distance measured in the normalised
  task-vector space (scaled by the set's spread) instead of the encoder's;
* ``d agrees``: Spearman's correlation, over the set's feasible tasks, between ``d`` and
  the diversity the audit measures (the distance to the nearest stored task in the
  normalised task-vector space, an embedding that does not train): whether the learned
  embedding's novelty is the novelty the figures count;
* over ``--batches`` fresh batches of the run's candidate count drawn from the prior:
  ``spread V`` and ``spread beta d``, the mean standard deviation within a batch of each
  term's logit (the term divided by the temperature), and ``moved``, the mean total
  variation distance between the pick distributions ``softmax(f / T)`` and
  ``softmax(V / T)``: the share of the pick that the diversity term moves.

The table goes between ``<!-- SECTION:start -->`` and ``<!-- SECTION:end -->`` of
``--out``. Nothing here trains or changes a run.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from _markdown import section_markers
from _run_reports import command_line, produced_by, publish, run_parser

from atr_tamp.checkpoints import load_checkpoint
from atr_tamp.proposal_audit import roc_auc
from atr_tamp.samplers import make_sampler
from atr_tamp.task import TaskPrior
from atr_tamp.train import TrainConfig, _run_layout


@dataclass
class Terms:
    """The measurements of one run (see the module docstring)."""

    run: str
    iteration: int
    feasible: int
    draws: int
    auc_value: float | None
    auc_diversity: float | None
    auc_score: float | None
    auc_fixed: float | None
    agreement: float
    spread_value: float
    spread_diversity: float
    moved: float


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    ranks = [np.argsort(np.argsort(x, kind="mergesort")).astype(float) for x in (a, b)]
    if len(a) < 3 or ranks[0].std() == 0 or ranks[1].std() == 0:
        return float("nan")
    return float(np.corrcoef(*ranks)[0, 1])


def _softmax(logits: np.ndarray) -> np.ndarray:
    shifted = np.exp(logits - logits.max(axis=-1, keepdims=True))
    return shifted / shifted.sum(axis=-1, keepdims=True)


def restore(folder: Path) -> tuple[TrainConfig, object, dict, int]:
    """Return a run's config, its sampler as checkpointed, its audit state and iteration."""
    path = folder / "checkpoint.pt"
    state = load_checkpoint(path)
    config = TrainConfig.from_saved(state["config"], str(path))
    layout = _run_layout(state, path)
    sampler = make_sampler(config.sampler, config.skill, np.random.default_rng([config.seed, 0]),
                           config.sampler_config(), layout)
    if not hasattr(sampler, "diversity_of"):
        raise ValueError(f"{folder}: sampler {config.sampler!r} has no diversity term")
    sampler.load_state_dict(state["sampler"])
    audit = state.get("audit")
    if audit is None or audit.get("auc_vectors") is None:
        raise ValueError(f"{folder}: the run has no audit set (it ran without the audit)")
    return config, sampler, audit, int(state["iteration"])


def measure(folder: Path, batches: int, seed: int) -> Terms:
    """Return the terms' measurements of one run."""
    config, sampler, audit, iteration = restore(folder)
    cfg = sampler.config
    rng = np.random.default_rng(seed)
    sampler.rng = rng  # the neighbour subsets: drawn here, not from the run's generator
    vectors = np.asarray(audit["auc_vectors"], dtype=np.float64)
    labels = np.asarray(audit["auc_labels"], dtype=bool)
    scores = sampler.scores(vectors)
    stored = sampler.history.vectors()
    scale = vectors.std(axis=0) + 1e-6
    # Distances in the fixed space from every set task to every stored one: the audit's
    # novelty is the nearest, and d's twin the K-th among a subset as the sampler takes.
    apart = torch.cdist(torch.as_tensor(vectors / scale), torch.as_tensor(stored / scale)).numpy()
    novelty = apart[labels].min(axis=1)
    subset = rng.choice(len(stored), size=min(len(stored), cfg.neighbour_subset), replace=False)
    fixed_d = np.sort(apart[:, subset], axis=1)[:, min(cfg.k_nearest, len(subset)) - 1]
    prior = TaskPrior(rng, config.sampler_config().prior, sampler.layout)
    spread_v, spread_d, moved = [], [], []
    for _ in range(batches):
        _, batch = prior.sample_batch_vectors(config.skill, cfg.batch_size)
        terms = sampler.scores(batch)
        v_logits = cfg.value_weight * terms.value / cfg.temperature
        d_logits = (terms.score - cfg.value_weight * terms.value) / cfg.temperature
        spread_v.append(v_logits.std())
        spread_d.append(d_logits.std())
        moved.append(0.5 * np.abs(_softmax(v_logits + d_logits) - _softmax(v_logits)).sum())
    return Terms(str(folder), iteration, int(labels.sum()), len(labels),
                 roc_auc(scores.value, labels), roc_auc(scores.diversity, labels),
                 roc_auc(scores.score, labels), roc_auc(fixed_d, labels),
                 _spearman(scores.diversity[labels], novelty),
                 float(np.mean(spread_v)), float(np.mean(spread_d)), float(np.mean(moved)))


def _number(value: float | None) -> str:
    return "–" if value is None or value != value else f"{value:.2f}"


def report(rows: Sequence[Terms], command: str, section: str) -> str:
    """Return the Markdown section of the measurements."""
    start, end = section_markers(section)
    lines = [start, "## What ATR's two terms prefer", "",
             produced_by(command) + "). *AUC* columns: ROC-AUC against "
             "feasibility on each run's fixed audit set (prior draws, topped up with "
             "generator tasks to a sixth feasible; labels from the scripted oracle): above "
             "0.5 the term prefers feasible tasks. *d agrees*: Spearman's correlation, over "
             "the set's feasible tasks, of d with the audit's novelty (distance to the "
             "nearest stored task in the normalised task-vector space). *spread*: the mean "
             "standard deviation of each term's logit within a batch of candidates; "
             "*moved*: the share of the pick the diversity term moves (total variation "
             "between softmax(f/T) and softmax(V/T)). *AUC d, task vector*: the same k-NN "
             "distance measured in the normalised task-vector space instead of phi's.", "",
             "| run | iteration | feasible / set | AUC V | AUC d | AUC f | AUC d, task vector "
             "| d agrees | spread V | spread beta d | moved |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(f"| `{row.run}` | {row.iteration} | {row.feasible} / {row.draws} | "
                     f"{_number(row.auc_value)} | {_number(row.auc_diversity)} | "
                     f"{_number(row.auc_score)} | {_number(row.auc_fixed)} | "
                     f"{_number(row.agreement)} | "
                     f"{row.spread_value:.2f} | {row.spread_diversity:.2f} | "
                     f"{row.moved:.2f} |")
    lines += ["", end, ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = run_parser(__doc__.splitlines()[0], "atr-terms")
    parser.add_argument("--batches", type=int, default=200)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for folder in args.runs:
        try:
            rows.append(measure(folder, args.batches, args.seed))
        except (OSError, ValueError) as error:
            print(f"atr_terms: error: {error}", file=sys.stderr)
            return 2
        print(rows[-1], flush=True)
    publish(report(rows, command_line("atr_terms.py", argv), args.section), args.out,
            args.section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
