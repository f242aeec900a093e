"""How diverse a sampler's feasible proposals are, against Uniform's, with intervals.

    python benchmarks/proposal_diversity.py RUN [RUN ...] [--reference-feasible 200]
        [--block 10] [--seed 0] [--out docs/benchmarks.md] [--section proposal-diversity]

The learning curve's diversity columns take 10 feasible proposals a window, so over the
second half of a 2000-iteration run they rest on 20 tasks and cannot tell a 10% gap from
noise. This script measures the same figures on every proposal of the second half.

For each training run whose sampler keeps the tasks it was told about, in order (ATR and
its ablations: one task per iteration), it takes the proposals of the iterations after
the half, checks each for feasibility as the proposal audit does (the scene builds, the
action applies, its goal does not hold, the scripted policy succeeds in one attempt:
``atr_tamp.proposal_audit``, in a world of its own, never seen by the run), shuffles the
feasible ones with a seeded generator and cuts them into disjoint blocks of ``--block``
tasks. On each block it computes the curve's figures (``diversity_figures``: distinct
symbolic structures, distinct type sets, mean distance to the nearest other task in the
task-vector space scaled by a fixed set of prior draws' spread) and reports their mean
over the blocks with a 95% interval (1.96 standard errors of the block means).

Uniform proposes the prior's draws, so its feasible proposals are the prior's feasible
draws: for each distinct prior among the runs the reference row draws from it (seeded)
until ``--reference-feasible`` are feasible and measures them the same way. Its draws
also give the spread that scales the task vectors, for the runs of that prior and the
reference alike. Each figure of a run is *above* or *below* the reference's where the
intervals are disjoint, *level* where they overlap; a run with fewer than ``MIN_BLOCKS``
blocks of feasible proposals gets no figures. Nothing here trains or changes a run.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from _markdown import section_markers
from _run_reports import command_line, produced_by, publish, run_parser

from atr_tamp.checkpoints import load_checkpoint
from atr_tamp.eval_cli import wilson_interval
from atr_tamp.proposal_audit import ProposalAudit, diversity_figures
from atr_tamp.samplers import SAMPLERS
from atr_tamp.sweep_report import compare_intervals
from atr_tamp.task import TaskParams, TaskPrior
from atr_tamp.train import TrainConfig, _run_layout

#: Prior draws a reference takes at most, a batch at a time.
REFERENCE_MAX_DRAWS = 20000
REFERENCE_BATCH = 200
#: The fewest blocks an interval is computed from.
MIN_BLOCKS = 5


@dataclass(frozen=True)
class Estimate:
    """A mean over blocks with its 95% interval."""

    mean: float
    low: float
    high: float

    def text(self, digits: int) -> str:
        """Return ``mean [low, high]``."""
        return f"{self.mean:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


@dataclass(frozen=True)
class Diversity:
    """The diversity of one pool of feasible proposals, block by block.

    The estimates are None where the pool holds fewer than ``MIN_BLOCKS`` blocks.
    """

    label: str
    proposals: int
    feasible: int
    blocks: int
    structures: Estimate | None
    type_sets: Estimate | None
    knn: Estimate | None

    def figures(self) -> tuple[Estimate | None, Estimate | None, Estimate | None]:
        """Return the estimates in the table's order: structures, type sets, k-NN."""
        return self.structures, self.type_sets, self.knn

    def cells(self) -> str:
        """Return the three figures as Markdown table cells (``–`` where there are none)."""
        return " | ".join("–" if figure is None else figure.text(2)
                          for figure in self.figures())


@dataclass
class Run:
    """A run's second-half proposals, as its sampler stored them."""

    folder: Path
    config: TrainConfig
    layout: object
    iteration: int
    tasks: list[TaskParams]

    @property
    def prior_key(self) -> str:
        """Return what the run's reference depends on: skill, prior and layout."""
        prior = self.config.sampler_config().prior
        return json.dumps([self.config.skill, repr(prior), self.layout.to_dict()],
                          sort_keys=True, default=str)

    @property
    def label(self) -> str:
        """Return the run's sampler, the options it set away from the defaults, its seed."""
        defaults = SAMPLERS[self.config.sampler].Config()
        changed = []
        for key, value in sorted(self.config.sampler_options.items()):
            default = getattr(defaults, key, None)
            if dataclasses.is_dataclass(default):
                default = dataclasses.asdict(default)
            if value != default:
                changed.append(f"{key} {value}")
        if self.config.sampler_batch != TrainConfig().sampler_batch:
            changed.append(f"{self.config.sampler_batch} candidates")
        options = f" ({', '.join(changed)})" if changed else ""
        return f"{self.config.sampler}{options}, seed {self.config.seed}"


def load_run(folder: Path) -> Run:
    """Return a run's second-half proposals from its checkpoint.

    Raises:
        ValueError: If the run's sampler does not store one task per iteration.
    """
    path = folder / "checkpoint.pt"
    state = load_checkpoint(path)
    config = TrainConfig.from_saved(state["config"], str(path))
    layout = _run_layout(state, path)
    iteration = int(state["iteration"])
    sampler = state.get("sampler")
    if not isinstance(sampler, dict) or "vectors" not in sampler:
        raise ValueError(f"{folder}: sampler {config.sampler!r} keeps no record of its "
                         "proposals (Uniform's are the prior's draws: the reference row "
                         "measures them)")
    vectors = np.asarray(sampler["vectors"], dtype=np.float64)
    if len(vectors) != iteration:
        raise ValueError(f"{folder}: the sampler stored {len(vectors)} tasks in {iteration} "
                         "iterations, not one per iteration")
    tasks = [TaskParams.from_vector(vector, layout) for vector in vectors[iteration // 2:]]
    return Run(folder, config, layout, iteration, tasks)


def _estimate(values: Sequence[float]) -> Estimate:
    values = np.asarray(values, dtype=float)
    half = 1.96 * values.std(ddof=1) / np.sqrt(len(values))
    return Estimate(float(values.mean()), float(values.mean() - half),
                    float(values.mean() + half))


def measure(label: str, proposals: int, feasible: list[TaskParams], layout: object,
            spread: np.ndarray, block: int, rng: np.random.Generator) -> Diversity:
    """Return the block-by-block diversity of a pool of feasible proposals.

    With fewer than ``MIN_BLOCKS`` blocks the estimates are None.
    """
    blocks = len(feasible) // block
    if blocks < MIN_BLOCKS:
        return Diversity(label, proposals, len(feasible), blocks, None, None, None)
    order = rng.permutation(len(feasible))
    figures = [diversity_figures([feasible[int(k)] for k in order[b * block:(b + 1) * block]],
                                 layout, spread) for b in range(blocks)]
    return Diversity(label, proposals, len(feasible), blocks,
                     _estimate([f.structures for f in figures]),
                     _estimate([f.type_sets for f in figures]),
                     _estimate([f.knn for f in figures]))


def draw_reference(run: Run, audit: ProposalAudit, wanted: int,
                   rng: np.random.Generator) -> tuple[list[TaskParams], list[TaskParams]]:
    """Return prior draws (all of them) and the feasible ones, until ``wanted`` are."""
    prior = TaskPrior(rng, run.config.sampler_config().prior, run.layout)
    drawn: list[TaskParams] = []
    feasible: list[TaskParams] = []
    while len(feasible) < wanted and len(drawn) < REFERENCE_MAX_DRAWS:
        batch = prior.sample_batch(run.config.skill, REFERENCE_BATCH)
        drawn += batch
        feasible += [task for task in batch if audit.feasible(task)]
        print(f"proposal_diversity: reference for {run.config.skill}: {len(feasible)} "
              f"feasible of {len(drawn)} prior draws", file=sys.stderr, flush=True)
    return drawn, feasible


def compare(run: Estimate, reference: Estimate) -> str:
    """Return whether a run's interval is above, level with or below the reference's."""
    return compare_intervals((run.mean, run.low, run.high),
                             (reference.mean, reference.low, reference.high))


def verdict(run: Diversity, reference: Diversity) -> str:
    """Return the comparison of each figure with the reference's, or why there is none."""
    if run.knn is None or reference.knn is None:
        return f"too few feasible proposals ({run.feasible})"
    return " / ".join(compare(mine, theirs)  # type: ignore[arg-type]
                      for mine, theirs in zip(run.figures(), reference.figures(), strict=True))


def _row(row: Diversity, versus: str) -> str:
    return (f"| {row.label} | {row.proposals} | {row.feasible} | {row.blocks} | "
            f"{row.cells()} | {versus} |")


def report(groups: Sequence[tuple[str, Diversity, str, Sequence[Diversity]]], block: int,
           command: str, section: str) -> str:
    """Return the Markdown section: per prior, its reference row and its runs' rows."""
    start, end = section_markers(section)
    lines = [start, "## How diverse the feasible proposals are", "",
             produced_by(command) + "). Each run's proposals of its "
             "second half are checked for feasibility by the audit's oracle and the feasible "
             f"ones cut into disjoint blocks of {block}; *structures*, *type sets* (of "
             f"{block}) and *k-NN* (mean distance to the nearest other task of the block in "
             "the task-vector space scaled by the reference's prior draws) are means over the "
             "blocks with 95% intervals. The reference is Uniform's: the prior's own feasible "
             "draws. *vs Uniform*: each figure above or below the reference's where the "
             "intervals are disjoint, level where they overlap.", ""]
    for title, reference, rate, rows in groups:
        lines += [f"**{title}** (the prior's draws feasible: {rate})", "",
                  "| proposals of | proposals | feasible | blocks | structures | type sets "
                  "| k-NN | vs Uniform (structures / type sets / k-NN) |",
                  "|---|---|---|---|---|---|---|---|", _row(reference, "–")]
        lines += [_row(row, verdict(row, reference)) for row in rows]
        lines.append("")
    lines += [end, ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = run_parser(__doc__.splitlines()[0], "proposal-diversity")
    parser.add_argument("--reference-feasible", type=int, default=200)
    parser.add_argument("--block", type=int, default=10)
    args = parser.parse_args(argv)
    try:
        runs = [load_run(folder) for folder in args.runs]
    except (OSError, ValueError) as error:
        print(f"proposal_diversity: error: {error}", file=sys.stderr)
        return 2
    by_prior: dict[str, list[Run]] = {}
    for run in runs:
        by_prior.setdefault(run.prior_key, []).append(run)
    groups = []
    try:
        for members in by_prior.values():
            first = members[0]
            audit = ProposalAudit(first.config.skill, first.config.sampler_config().prior,
                                  first.layout, args.seed, 0, first.config.physics_hz)
            rng = np.random.default_rng([args.seed, 7])
            drawn, feasible = draw_reference(first, audit, args.reference_feasible, rng)
            spread = np.stack([task.to_vector(first.layout) for task in drawn]).std(axis=0)
            low, high = wilson_interval(len(feasible), len(drawn))
            rate = f"{len(feasible) / len(drawn):.3f} [{low:.3f}, {high:.3f}]"
            reference = measure("Uniform (the prior's draws)", len(drawn), feasible,
                                first.layout, spread, args.block, rng)
            rows = []
            for run in members:
                kept = [task for task in run.tasks if audit.feasible(task)]
                rows.append(measure(f"`{run.folder}`: {run.label}", len(run.tasks), kept,
                                    run.layout, spread, args.block, rng))
                print(f"proposal_diversity: {rows[-1]}", file=sys.stderr, flush=True)
            audit.close()
            title = first.config.skill + (", targets the action applies to"
                                          if first.config.applicable_targets else "")
            groups.append((title, reference, rate, rows))
    except ValueError as error:
        print(f"proposal_diversity: error: {error}", file=sys.stderr)
        return 2
    publish(report(groups, args.block, command_line("proposal_diversity.py", argv),
                   args.section), args.out, args.section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
