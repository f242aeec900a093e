"""Which candidate to pick, at a run's own V: feasibility and diversity of each rule's picks.

    python benchmarks/selection_rules.py RUN [RUN ...] [--batches 400] [--coverage-draws 2000]
        [--block 10] [--seed 0] [--out docs/benchmarks.md] [--section selection-rules]

For each ATR-family training run it restores the sampler as the run left it (encoder, V,
the stored tasks), draws ``--batches`` batches of the run's candidate count from the
run's prior, and lets each rule pick one candidate per batch (the same batches for every
rule):

* *the run's score*: ``softmax(f / temperature)``, as the run proposes (without epsilon);
* *V alone*: ``softmax(V / temperature)``;
* *in proportion to V*: the pick of a calibrated posterior, ``p(w) V(w)``;
* *uniform where V >= 0.5*, and *most novel where V >= 0.5* (largest d), each falling
  back to ``softmax(V / temperature)`` in a batch without such a candidate.

Each rule's picks are checked for feasibility by the proposal audit's oracle, and the
feasible ones measured as ``benchmarks/proposal_diversity.py`` does (blocks of
``--block``, 95% intervals, task vectors scaled by the prior draws' spread). The first
``--coverage-draws`` candidates, plain prior draws, give Uniform's row (their feasible
ones) and *V's coverage*: V's median over them and the share of them V gives at least
0.5, which says how much of the feasible set V recognises. V is frozen: this measures
the rules at one V, not the runs they would have trained.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from _markdown import section_markers
from _run_reports import command_line, produced_by, publish, run_parser
from atr_terms import restore
from proposal_diversity import Diversity, measure

from atr_tamp.proposal_audit import ProposalAudit
from atr_tamp.samplers import Scores
from atr_tamp.task import TaskParams, TaskPrior

#: V at or above which a candidate counts as expected to succeed.
CONFIDENT = 0.5

Rule = Callable[[Scores, float], np.ndarray]


def _softmax(logits: np.ndarray) -> np.ndarray:
    shifted = np.exp(logits - logits.max())
    return shifted / shifted.sum()


def _within_confident(pick: Callable[[Scores, np.ndarray], np.ndarray]) -> Rule:
    """Return a rule that applies ``pick`` to the confident candidates, V's softmax else."""
    def rule(scores: Scores, temperature: float) -> np.ndarray:
        confident = scores.value >= CONFIDENT
        if not confident.any():
            return _softmax(scores.value / temperature)
        weights = pick(scores, confident).astype(float)
        return weights / weights.sum()
    return rule


def _most_novel(scores: Scores, confident: np.ndarray) -> np.ndarray:
    best = scores.diversity[confident].max()
    return confident & (scores.diversity == best)


RULES: dict[str, Rule] = {
    "the run's score": lambda s, t: _softmax(s.score / t),
    "V alone": lambda s, t: _softmax(s.value / t),
    "in proportion to V": lambda s, t: (s.value / s.value.sum() if s.value.sum() > 0
                                        else np.full(len(s.value), 1 / len(s.value))),
    f"uniform where V >= {CONFIDENT}": _within_confident(lambda s, confident: confident),
    f"most novel where V >= {CONFIDENT}": _within_confident(_most_novel),
}


@dataclass(frozen=True)
class RunRules:
    """One run's rows: Uniform's, then each rule's, and V's coverage of the feasible set."""

    run: str
    feasible_draws: int
    coverage_draws: int
    value_median: float
    confident_share: float
    rows: list[tuple[Diversity, float]]
    """Each row's diversity and its share of feasible picks."""


def evaluate(folder: Path, batches: int, coverage_draws: int, block: int,
             seed: int) -> RunRules:
    """Return the rules' picks measured on one run (see the module docstring)."""
    config, sampler, _, _ = restore(folder)
    rng = np.random.default_rng([seed, 11])
    sampler.rng = rng  # neighbour subsets drawn here, not from the run's generator
    prior = TaskPrior(rng, config.sampler_config().prior, sampler.layout)
    audit = ProposalAudit(config.skill, config.sampler_config().prior, sampler.layout, seed,
                          0, config.physics_hz)
    size = sampler.config.batch_size
    drawn: list[tuple[list[TaskParams], Scores]] = []
    for _ in range(max(batches, -(-coverage_draws // size))):
        tasks, vectors = prior.sample_batch_vectors(config.skill, size)
        drawn.append((list(tasks), sampler.scores(vectors)))
    plain = [task for tasks, _ in drawn for task in tasks][:coverage_draws]
    spread = np.stack([task.to_vector(sampler.layout) for task in plain]).std(axis=0)
    labels = np.array([audit.feasible(task) for task in plain], dtype=bool)
    feasible = [task for task, label in zip(plain, labels, strict=True) if label]
    values = np.concatenate([scores.value for _, scores in drawn])[:coverage_draws][labels]
    rows = [(measure("Uniform (the prior's draws)", len(plain), feasible, sampler.layout,
                     spread, block, rng), float(labels.mean()))]
    for name, rule in RULES.items():
        picks = []
        for tasks, scores in drawn[:batches]:
            p = rule(scores, sampler.config.temperature)
            picks.append(tasks[int(rng.choice(len(p), p=p))])
        kept = [task for task in picks if audit.feasible(task)]
        rows.append((measure(name, len(picks), kept, sampler.layout, spread, block, rng),
                     len(kept) / len(picks)))
        print(f"selection_rules: {folder}: {name}: {rows[-1]}", file=sys.stderr, flush=True)
    audit.close()
    return RunRules(str(folder), len(feasible), len(plain),
                    float(np.median(values)) if len(values) else float("nan"),
                    float(np.mean(values >= CONFIDENT)) if len(values) else float("nan"),
                    rows)


def report(runs: Sequence[RunRules], command: str, section: str) -> str:
    """Return the Markdown section: per run, V's coverage and each rule's row."""
    start, end = section_markers(section)
    lines = [start, "## Which candidate to pick, at a run's own V", "",
             produced_by(command) + "; V frozen as the run left it). "
             "Each rule picks one candidate from each of the same batches; *feasible* is the "
             "share of its picks the audit's oracle solves; the diversity figures are over "
             "blocks of the feasible picks, with 95% intervals, as in \"How diverse the "
             "feasible proposals are\".", ""]
    for run in runs:
        lines += [f"**`{run.run}`**: V's median on the {run.feasible_draws} feasible of "
                  f"{run.coverage_draws} prior draws {run.value_median:.2f}, V >= {CONFIDENT} "
                  f"on {run.confident_share:.0%} of them", "",
                  "| rule | picks | feasible | structures | type sets | k-NN |",
                  "|---|---|---|---|---|---|"]
        for row, share in run.rows:
            lines.append(f"| {row.label} | {row.proposals} | {share:.3f} | {row.cells()} |")
        lines.append("")
    lines += [end, ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = run_parser(__doc__.splitlines()[0], "selection-rules")
    parser.add_argument("--batches", type=int, default=400)
    parser.add_argument("--coverage-draws", type=int, default=2000)
    parser.add_argument("--block", type=int, default=10)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = []
    for folder in args.runs:
        try:
            results.append(evaluate(folder, args.batches, args.coverage_draws, args.block,
                                    args.seed))
        except (OSError, ValueError) as error:
            print(f"selection_rules: error: {error}", file=sys.stderr)
            return 2
    publish(report(results, command_line("selection_rules.py", argv), args.section),
            args.out, args.section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
