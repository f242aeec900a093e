"""``atr-sweep``: train a grid of (skill, sampler, seed) runs on Ray, locally or on a cluster.

Exit codes: 0 every trial finished; 1 some failed after their retries (named in the
report); 2 bad input (an unknown skill or sampler, a bad flag, an unreadable config file,
a trial folder that holds another run, a folder in use, a cluster that cannot be joined,
Ray not installed).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from atr_tamp.train_cli import add_config_arguments, config_from_args

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="atr-sweep",
        description="Train every (skill, sampler, seed) of a grid as its own atr-train run "
                    "(the same train() call, the same files) on Ray: a local Ray by default, "
                    "a cluster with --address. Each trial writes DIR/SKILL/SAMPLER/seedS/; "
                    "DIR gets report.md and learning_curves.png (mean and std over seeds).")
    parser.add_argument("--skills", nargs="+", default=None, metavar="SKILL",
                        help="the skills to train (default: the skill of --config)")
    parser.add_argument("--samplers", nargs="+", default=None, metavar="SAMPLER",
                        help="the task samplers (default: the sampler of --config, else atr)")
    parser.add_argument("--seeds", nargs="+", type=int, default=None, metavar="S",
                        help="the seeds (default: the seed of --config, else 0)")
    parser.add_argument("--iterations", type=int, default=None, metavar="N",
                        help="training iterations of every trial (default 10000)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="the sweep folder: trial folders, logs and the report")
    add_config_arguments(parser)
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="join a Ray cluster (auto, HOST:PORT or ray://HOST:PORT) whose "
                             "nodes share DIR's filesystem; default: a local Ray")
    parser.add_argument("--cpus", type=int, default=None, metavar="N",
                        help="CPUs of the local Ray (default: all of this machine's)")
    parser.add_argument("--cpus-per-trial", type=float, default=None, metavar="C",
                        help="CPUs each trial reserves (default 1, 2 with --collect-workers 1)")
    parser.add_argument("--retries", type=int, default=2, metavar="R",
                        help="attempts after the first of a trial whose worker or node dies; "
                             "each resumes from the trial's checkpoint (default 2)")
    parser.add_argument("--resume", action="store_true",
                        help="skip the finished trials of the sweep in DIR, continue the rest")
    parser.add_argument("--overwrite", action="store_true",
                        help="start every trial over, deleting earlier runs' files in DIR")
    parser.add_argument("--tensorboard", action="store_true",
                        help="also write every trial's learning curve as TensorBoard scalars "
                             "to DIR/tensorboard (needs: pip install "
                             "'atr-tamp[tensorboard]')")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object as the last line of stdout")
    return parser


def _check_numbers(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    if args.resume and args.overwrite:
        parser.error("--resume continues the sweep in --out, --overwrite starts it over: "
                     "give one")
    if args.cpus is not None and args.address is not None:
        parser.error("--cpus sizes a local Ray; a cluster (--address) has its own CPUs")
    if args.cpus is not None and args.cpus < 1:
        parser.error(f"--cpus must be at least 1, got {args.cpus}")
    if args.cpus_per_trial is not None and args.cpus_per_trial <= 0:
        parser.error(f"--cpus-per-trial must be positive, got {args.cpus_per_trial:g}")
    if args.retries < 0:
        parser.error(f"--retries must not be negative, got {args.retries}")


def sweep_main(argv: Sequence[str] | None = None) -> int:
    """Run ``atr-sweep`` and return its exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    _check_numbers(parser, args)
    from atr_tamp.sweep import plan_sweep, run_sweep, trial_rows

    try:
        base = config_from_args(args)
        if not args.skills and not base.skill:
            parser.error("--skills: give at least one skill (or a skill in --config)")
        states = plan_sweep(base, args.skills or [base.skill], args.samplers or [base.sampler],
                            args.seeds if args.seeds is not None else [base.seed], args.out,
                            resume=args.resume, overwrite=args.overwrite)
        waiting = sum(state.status == "waiting" for state in states)
        print(f"atr-sweep: {len(states)} trial{'s' if len(states) > 1 else ''} into "
              f"{args.out} ({len(states) - waiting} finished earlier)", file=sys.stderr,
              flush=True)
        result = run_sweep(states, args.out, address=args.address, cpus=args.cpus,
                           cpus_per_trial=args.cpus_per_trial, retries=args.retries,
                           overwrite=args.overwrite, tensorboard=args.tensorboard,
                           say=lambda line: print(line, file=sys.stderr, flush=True))
    except (OSError, ValueError, TypeError) as error:
        print(f"atr-sweep: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    from atr_tamp.sweep import TRIAL_HEADER
    from atr_tamp.sweep_report import markdown_table

    print("\n".join(markdown_table(TRIAL_HEADER, trial_rows(result.states, result.out))))
    failed = [state.trial.name for state in result.failed]
    print(f"report: {result.report}" + (f", plot: {result.plot}" if result.plot else ""))
    if failed:
        print(f"failed after their retries: {', '.join(failed)}")
    if args.json:
        print(json.dumps(result.to_json()))
    return EXIT_FAILED if failed else EXIT_OK


if __name__ == "__main__":
    from atr_tamp.guard import run_guarded

    raise SystemExit(run_guarded("atr-sweep", sweep_main))
