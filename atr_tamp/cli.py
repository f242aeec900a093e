"""Command-line tools. ``atr-plan`` plans a PDDL problem.

Exit codes: 0 a plan was found; 1 no plan exists or time ran out (the message says
which); 2 bad input (unreadable or invalid PDDL, bad flag).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from atr_tamp import fast_downward
from atr_tamp.pddl import PDDLError, load
from atr_tamp.planner import SEARCHES, PlanResult, plan
from atr_tamp.vocabulary import default_domain_path

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _plan_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="atr-plan",
        description="Plan a sequence of skills that reaches a PDDL problem's goal.",
    )
    parser.add_argument("problem", type=Path, help="PDDL problem file")
    parser.add_argument("--domain", type=Path, default=None,
                        help="PDDL domain file (default: domains/tabletop.pddl)")
    parser.add_argument("--symbolic", action="store_true",
                        help="plan on the symbolic state only, without simulated execution")
    parser.add_argument("--planner", choices=[*SEARCHES, "fast-downward"], default="astar",
                        help="astar: optimal A* with LM-cut (default); gbfs: greedy best-first "
                             "with h_FF; fast-downward: Fast Downward astar(lmcut())")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="give up after S seconds of search")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object as the last line of stdout")
    return parser


def _format_step(step: Sequence[str]) -> str:
    return f"{step[0]}({', '.join(step[1:])})"


def _report(result: PlanResult, problem_name: str, as_json: bool) -> None:
    """Print the plan for people, and the JSON line for scripts when asked."""
    if result.solved:
        quality = "optimal" if result.optimal else "not proven optimal"
        print(f"Plan for {problem_name}: {len(result.plan)} steps, cost {result.cost:g} "
              f"({quality}, {result.planner})")
        for number, step in enumerate(result.plan, 1):
            print(f"  {number}. {_format_step(step)}")
    elif result.status == "unsolvable":
        print(f"No plan exists for {problem_name}: the reachable state space was exhausted "
              f"({result.planner}).")
    else:
        print(f"No plan found for {problem_name}: the time limit ran out ({result.planner}).")
    print(f"expanded {result.expanded} states; planned in {result.seconds * 1000:.1f} ms "
          f"(PDDL loaded in {result.timings.get('load', 0.0) * 1000:.1f} ms)")
    if as_json:
        print(json.dumps({
            "plan": [list(step) for step in result.plan] if result.plan is not None else None,
            "cost": result.cost,
            "status": result.status,
            "optimal": result.optimal,
            "planner": result.planner,
            "expanded": result.expanded,
            "seconds": round(result.seconds, 6),
            "load_seconds": round(result.timings.get("load", 0.0), 6),
        }))


def plan_main(argv: Sequence[str] | None = None) -> int:
    """Run ``atr-plan`` and return its exit code."""
    parser = _plan_parser()
    args = parser.parse_args(argv)
    if args.timeout is not None and args.timeout <= 0:
        parser.error("--timeout must be positive")
    domain_path = args.domain or default_domain_path()
    if not args.symbolic:
        print("atr-plan: simulated execution is not available in this version yet; "
              "run with --symbolic to plan on the symbolic state", file=sys.stderr)
        return EXIT_USAGE
    try:
        started = time.perf_counter()
        domain, problem = load(domain_path, args.problem)
        load_seconds = time.perf_counter() - started
        if args.planner == "fast-downward":
            result = fast_downward.solve_files(domain_path, args.problem,
                                               time_limit=args.timeout)
        else:
            result = plan(domain, problem, search=args.planner, time_limit=args.timeout)
    except PDDLError as error:
        print(f"atr-plan: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except fast_downward.FastDownwardUnavailable as error:
        print(f"atr-plan: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    result.timings["load"] = load_seconds
    _report(result, problem.name, args.json)
    return EXIT_OK if result.solved else EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(plan_main())
