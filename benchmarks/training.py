"""Training throughput: iterations per second, where an iteration's time goes, scoring share.

    python benchmarks/training.py [--skill place-onto] [--iterations 300]
        [--samplers atr uniform] [--workers 0 1] [--config benchmarks/training_fast.yaml]
        [--seed 0] [--out docs/benchmarks.md]

Runs ``atr_tamp.train.train`` for each sampler with the same config, seed and budget
(evaluations switched off, so only collection and learning are timed), once collecting
in the training process and once in a collector process beside it
(``collect_workers``), and reports:

* iterations per second from the first iteration to the last (wall clock), the rate
  of a long run, and over the whole call with its setup (building the world, the
  sampler and the networks, and writing the learning curve at the start and the end:
  up to 3 s, a tenth of a 300-iteration run and 0.3% of a 10,000-iteration one);
* the split of an iteration between the environment (reset and primitive), acting,
  learning (policy gradient steps) and the sampler (proposing and updating);
* within the sampler, the time of scoring proper: ``V(phi(w))`` and the k-NN diversity
  term of the candidates (``ATRSampler.scores``), apart from drawing the candidates from
  the prior and training ``phi`` and ``V``;
* the same split per iteration in milliseconds.

The targets (issue 5): at least 8 iterations per second on two cores, and scoring under
5% of an iteration. Numbers go between the markers below in ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from collections.abc import Sequence
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

from _markdown import write_section

REPO = Path(__file__).resolve().parent.parent
START_MARKER = "<!-- training-throughput:start -->"
END_MARKER = "<!-- training-throughput:end -->"
TARGET_RATE = 8.0
TARGET_SCORING_SHARE = 0.05


@contextmanager
def timed(owner: type, name: str, totals: dict[str, float], key: str):
    """Accumulate the wall time of every call of ``owner.name`` into ``totals[key]``."""
    original = getattr(owner, name)

    def wrapper(*args, **kwargs):
        clock = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[key] = totals.get(key, 0.0) + time.perf_counter() - clock

    setattr(owner, name, wrapper)
    try:
        yield
    finally:
        setattr(owner, name, original)


def measure(skill: str, sampler: str, iterations: int, config_path: Path | None,
            seed: int, workers: int = 0) -> dict[str, float]:
    """Train once with evaluations off; return the rate and the per-iteration split.

    With a collector process (``workers`` 1) the environment and acting run there,
    beside the rest; ``wait`` is the training process's time waiting for its episodes.
    """
    from atr_tamp.samplers.atr import ATRSampler
    from atr_tamp.train import TrainConfig, train

    config = TrainConfig.from_yaml(config_path) if config_path else TrainConfig()
    config.skill, config.sampler, config.seed = skill, sampler, seed
    config.iterations = iterations
    config.eval_every = iterations
    config.eval_episodes = config.eval_sampled_episodes = 0
    config.log_every = 0
    config.collect_workers = workers
    inner: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as folder, \
            timed(ATRSampler, "scores", inner, "scoring"):
        clock = time.perf_counter()
        result = train(config, folder, progress=lambda line: None)
        wall = time.perf_counter() - clock
    timings = dict(result.timings)
    # Evaluations are off, but the curve's first and last rows are still written (two
    # PNGs, about 0.7 s each): not the iterations' time.
    setup = timings.pop("setup") + timings.pop("eval")
    looped = wall - setup
    row = {"rate": iterations / looped, "whole_rate": iterations / wall, "looped": looped,
           "setup": setup, "scoring": inner.get("scoring", 0.0)}
    row.update(timings)
    # The training process's own time: the worker's env and acting overlap with it.
    own = ("learn", "sampler", "wait") + (("env", "act") if not workers else ())
    row["other"] = looped - sum(timings[key] for key in own)
    return row


def report(rows: dict[str, dict[str, float]], skill: str, iterations: int,
           config_path: Path | None, seed: int) -> str:
    """Return the markdown section for the measured rows."""
    parts = ("env", "act", "learn", "sampler", "scoring", "wait", "other")
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    config_name = ("the paper's defaults" if config_path is None
                   else config_path.relative_to(REPO) if config_path.is_relative_to(REPO)
                   else config_path)
    lines = [
        START_MARKER,
        "## Training throughput (`benchmarks/training.py`)",
        "",
        f"`{skill}`, {iterations} iterations per sampler, config `{config_name}`, seed {seed}, "
        f"evaluations off; {platform.processor() or platform.machine()}, {when}. "
        f"Targets: at least {TARGET_RATE:g} iterations/s on two cores, scoring under "
        f"{TARGET_SCORING_SHARE:.0%} of an iteration. Scoring is `V(phi(w))` and the k-NN "
        "term of the candidates, part of the sampler's time.",
        "",
        "| sampler | collection | iterations/s | with setup | setup s | "
        + " | ".join(f"{p} ms (share)" for p in parts) + " |",
        "|---|---|---|---|---|" + "---|" * len(parts),
    ]
    for (name, workers), row in rows.items():
        cells = [f"{1e3 * row[p] / iterations:.1f} ({row[p] / row['looped']:.0%})" for p in parts]
        collection = "in process" if not workers else "1 worker process"
        lines.append(f"| {name} | {collection} | {row['rate']:.2f} | "
                     f"{row['whole_rate']:.2f} | {row['setup']:.1f} | " + " | ".join(cells)
                     + " |")
    lines += ["", "`iterations/s`: from the first iteration to the last; `with setup`: "
              "over the whole call, with the `setup` seconds before the first iteration "
              "(the world, the sampler, the networks) and in writing the curve's first "
              "and last rows. Per iteration, milliseconds of wall clock; shares of the "
              "iterations' time. With a worker process (`collect_workers: 1`) the "
              "environment and acting run in it, beside learning and the sampler, so "
              "the shares add up to more than 100%; `wait` is the training process's "
              "time waiting for an episode. `other`: checkpoints, the replay buffer and "
              "bookkeeping (the training process's time outside the named parts).",
              END_MARKER]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; print the table and write it into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--skill", default="place-onto")
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--samplers", nargs="+", default=["atr", "uniform"])
    parser.add_argument("--config", type=Path, default=REPO / "benchmarks" / "training_fast.yaml",
                        help="a TrainConfig YAML; 'none' for the paper's defaults")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, nargs="+", default=[0, 1], choices=(0, 1),
                        help="collection modes to measure: 0 in process, 1 worker process")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    args = parser.parse_args(argv)
    if args.iterations < 1:
        parser.error("--iterations must be at least 1")
    config_path = None if str(args.config) == "none" else args.config.resolve()
    if config_path is not None and not config_path.is_file():
        parser.error(f"no config file {config_path}")
    rows = {}
    # Interleaved, so that a change in the machine's load touches every mode alike.
    for sampler in args.samplers:
        for workers in args.workers:
            rows[sampler, workers] = row = measure(args.skill, sampler, args.iterations,
                                                   config_path, args.seed, workers)
            print(f"{sampler}, {workers} workers: {row['rate']:.2f} iterations/s "
                  f"({row['whole_rate']:.2f} with {row['setup']:.1f} s of setup)", flush=True)
    section = report(rows, args.skill, args.iterations, config_path, args.seed)
    print(section)
    write_section(args.out, section, START_MARKER, END_MARKER)
    return 0


if __name__ == "__main__":
    sys.exit(main())
