"""``atr-train``: train one skill's policy with a task sampler.

Exit codes: 0 the run completed; 2 bad input (no or unknown skill, unknown sampler, bad
flag, unreadable or invalid config file, nothing to resume, a checkpoint that cannot be
read, an ``--out`` folder that holds files without ``--resume`` or ``--overwrite``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from atr_tamp.train import TrainConfig

EXIT_OK, EXIT_USAGE = 0, 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="atr-train",
        description="Train a skill's point-cloud policy on tasks proposed by a task sampler "
                    "and write the learning curve, the config and checkpoints to --out.",
    )
    # Defaults are None so that a flag given overrides the config file, and an absent
    # flag leaves the file's value (or the TrainConfig default) in place.
    from atr_tamp.skill import entry_point_names

    parser.add_argument("--skill", default=None, metavar="SKILL",
                        help="the skill to train (required, here or in --config): "
                             f"{', '.join(entry_point_names())}")
    from atr_tamp.samplers import SAMPLERS

    parser.add_argument("--sampler", default=None,
                        help=f"task sampler: {', '.join(SAMPLERS)} (default atr)")
    parser.add_argument("--iterations", type=int, default=None, metavar="N",
                        help="training iterations, one environment step each (default 10000)")
    parser.add_argument("--seed", type=int, default=None, metavar="S", help="random seed")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="output folder for config.yaml, the curve and checkpoints")
    add_config_arguments(parser)
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out from its checkpoint")
    parser.add_argument("--overwrite", action="store_true",
                        help="start a new run in an --out that holds an earlier run's files "
                             "(they are deleted; other files stay)")
    parser.add_argument("--quiet", action="store_true",
                        help="show no progress bar (each evaluation still prints a line)")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object as the last line of stdout")
    return parser


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the flags that build a run's TrainConfig (shared with ``atr-sweep``)."""
    parser.add_argument("--config", type=Path, default=None, metavar="FILE",
                        help="YAML file of TrainConfig fields; flags override it")
    parser.add_argument("--eval-every", type=int, default=None, metavar="N",
                        help="evaluate and checkpoint every N iterations (default 1000)")
    parser.add_argument("--eval-episodes", type=int, default=None, metavar="N",
                        help="evaluation episodes on the single-step problems (default 50)")
    parser.add_argument("--eval-sampled-episodes", type=int, default=None, metavar="N",
                        help="evaluation episodes on sampled feasible tasks (default 50)")
    parser.add_argument("--eval-wide-episodes", type=int, default=None, metavar="N",
                        help="evaluation episodes on the wide suite's first N tasks "
                             "(default 0: none; see atr-eval --suite wide)")
    parser.add_argument("--points-per-object", type=int, default=None, metavar="P",
                        help="points in each object's cloud (default 128)")
    parser.add_argument("--scripted-warmup", type=int, default=None, metavar="N",
                        help="let the scripted heuristic act in a fraction of the first N "
                             "iterations (data bootstrap; default 0, as in the paper)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="settings",
                        help="set any TrainConfig field, after --config and before the "
                             "flags above (repeatable; dotted keys for nested fields, "
                             "e.g. --set policy.components=4 --set learning_rate=1e-4)")
    parser.add_argument("--collect-workers", type=int, default=None, metavar="N",
                        help="0: collect episodes in the training process (default); 1: "
                             "collect the next one in a second process while learning")
    from atr_tamp.sim.layout import PHYSICS_HZ

    parser.add_argument("--physics-hz", type=int, default=None, metavar="HZ",
                        help="physics steps per simulated second of the run's worlds "
                             f"(default {PHYSICS_HZ})")


_FLAGS = {"skill": "skill", "sampler": "sampler", "iterations": "iterations", "seed": "seed",
          "eval_every": "eval_every", "eval_episodes": "eval_episodes",
          "eval_sampled_episodes": "eval_sampled_episodes",
          "eval_wide_episodes": "eval_wide_episodes",
          "points_per_object": "points_per_object", "scripted_warmup":
          "scripted_warmup_iterations", "collect_workers": "collect_workers",
          "physics_hz": "physics_hz"}


def config_from_args(args: argparse.Namespace, fallback: Path | None = None) -> TrainConfig:
    """Return the TrainConfig that parsed flags ask for (``--config``, ``--set``, the rest).

    The flags in ``_FLAGS`` override the file and the settings; those a parser lacks
    (``atr-sweep`` has plural ``--skills``) are left alone. Without ``--config``, the YAML
    file ``fallback`` (a resumed run's ``config.yaml``) is the base when it exists.

    Raises:
        OSError: If a config file cannot be read.
        ValueError: If it or a setting is invalid.
    """
    from atr_tamp.train import TrainConfig

    if args.config is not None:
        # A run's own config.yaml reads back as the run ran (TrainConfig.from_saved).
        own = fallback is not None and Path(args.config).resolve() == Path(fallback).resolve()
        config = TrainConfig.from_yaml(args.config, saved=own)
    elif fallback is not None and fallback.is_file():
        config = TrainConfig.from_yaml(fallback, saved=True)
    else:
        config = TrainConfig()
    config = config.with_settings(args.settings)
    for flag, name in _FLAGS.items():
        value = getattr(args, flag, None)
        if value is not None:
            setattr(config, name, value)
    return config


def train_main(argv: Sequence[str] | None = None) -> int:
    """Run ``atr-train`` and return its exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.resume and args.overwrite:
        parser.error("--resume continues the run in --out, --overwrite replaces it: give one")
    # Torch and PyBullet are imported after parsing, so that --help is instant.
    from atr_tamp.train import CONFIG_FILE, train

    try:
        config = config_from_args(args, args.out / CONFIG_FILE if args.resume else None)
        if args.quiet:
            config.log_every = 0
        config.validate()
    except (OSError, ValueError, TypeError) as error:
        print(f"atr-train: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    try:
        result = train(config, args.out, resume=args.resume, fresh=not args.resume,
                       overwrite=args.overwrite)
    except (FileNotFoundError, ValueError) as error:
        print(f"atr-train: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    summary = result.to_json()
    timings = result.timings
    collected = sum(timings[k] for k in ("env", "act", "learn", "sampler"))
    print(f"trained {config.skill} with {config.sampler} for {result.iterations} iterations "
          f"({result.train_successes} successes, {result.infeasible} infeasible tasks)")
    if collected > 0:
        print("time: " + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()))
    wide = ("" if summary["wide_success"] is None
            else f", wide {summary['wide_success']}")
    print(f"final evaluation: problems {summary['problem_success']}, "
          f"sampled {summary['sampled_success']}{wide}; files in {args.out}")
    if args.json:
        print(json.dumps(summary))
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(train_main())
