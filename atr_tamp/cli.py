"""``atr-plan``: plan a PDDL problem, symbolically or in closed loop in simulation.

Exit codes: 0 a plan was found (the goal was reached); 1 no plan exists, the time limit or
the memory ceiling was reached, or the closed loop did not reach the goal (the message says
which); 2 bad input (unreadable, too large or invalid PDDL, bad flag). ``atr-eval`` is in
``atr_tamp.eval_cli``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from atr_tamp.limits import DEFAULT_MAX_MEMORY_MB, LimitReached, Limits
from atr_tamp.pddl import (
    Domain,
    PDDLError,
    Problem,
    extend_domain,
    extended_domain_text,
    load,
    load_domain,
    load_problem,
)
from atr_tamp.planner import SEARCHES, PlanResult, limit_result, plan
from atr_tamp.resources import resolve_problem
from atr_tamp.vocabulary import default_domain_path

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class _Policies:
    """The choices of ``--policy``, read from ``atr_tamp.acting`` when argparse checks one.

    ``atr_tamp.acting`` imports numpy and the scene-graph layer; a symbolic plan that does
    not give ``--policy`` does not need them.
    """

    def _names(self) -> tuple[str, ...]:
        from atr_tamp.acting import POLICIES

        return POLICIES

    def __contains__(self, name: object) -> bool:
        return name in self._names()

    def __iter__(self):
        return iter(self._names())


def _plan_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="atr-plan",
        description="Plan a sequence of skills that reaches a PDDL problem's goal.",
    )
    parser.add_argument("problem", help="PDDL problem file, or the name of a shipped problem "
                        "(salt_in_container, single_step/place-onto/cream_onto_sugar, ...)")
    parser.add_argument("--domain", type=Path, default=None,
                        help="PDDL domain file (default: domains/tabletop.pddl)")
    parser.add_argument("--symbolic", action="store_true",
                        help="plan on the symbolic state only, without simulated execution")
    parser.add_argument("--planner", choices=[*SEARCHES, "fast-downward"], default="astar",
                        help="astar: optimal A* with LM-cut (default); gbfs: greedy best-first "
                             "with h_FF; fast-downward: Fast Downward astar(lmcut())")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="give up after S seconds, from reading the files to the search")
    parser.add_argument("--max-memory", type=float, default=DEFAULT_MAX_MEMORY_MB,
                        metavar="MB", help="stop when the planner holds more than MB MiB "
                        f"(built-in planner; default {DEFAULT_MAX_MEMORY_MB})")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object as the last line of stdout")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="random seed of the simulated scene (default 0)")
    parser.add_argument("--gui", action="store_true", help="show PyBullet's GUI")
    parser.add_argument("--record", type=Path, default=None, metavar="RUN.gif",
                        help="write the simulated rollout as an animated GIF")
    parser.add_argument("--policy", choices=_Policies(), default="auto", metavar="POLICY",
                        help="skill policies (%(choices)s): scripted heuristics, learned "
                             "checkpoints, or auto (learned where a checkpoint exists; the "
                             "default)")
    parser.add_argument("--checkpoint", action="append", default=[], metavar="SKILL=FILE",
                        help="act with this policy checkpoint (e.g. a run's policy.pt) for "
                             "SKILL instead of the shipped one; repeat for other skills")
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
        reason = result.message or "the time limit ran out"
        print(f"No plan found for {problem_name}: {reason} ({result.planner}).")
    print(f"expanded {result.expanded} states; planned in {result.seconds * 1000:.1f} ms "
          f"(PDDL loaded in {result.timings.get('load', 0.0) * 1000:.1f} ms)")
    if as_json:
        import json

        print(json.dumps({
            "plan": [list(step) for step in result.plan] if result.plan is not None else None,
            "cost": result.cost,
            "status": result.status,
            "optimal": result.optimal,
            "planner": result.planner,
            "expanded": result.expanded,
            "seconds": round(result.seconds, 6),
            "load_seconds": round(result.timings.get("load", 0.0), 6),
            "message": result.message,
        }))


def plan_main(argv: Sequence[str] | None = None) -> int:
    """Run ``atr-plan`` and return its exit code."""
    parser = _plan_parser()
    args = parser.parse_args(argv)
    if args.timeout is not None and args.timeout <= 0:
        parser.error("--timeout must be positive")
    if args.max_memory <= 0:
        parser.error("--max-memory must be positive")
    if args.record is not None and args.record.suffix.lower() != ".gif":
        parser.error("--record writes a GIF: give a file name ending in .gif")
    try:
        args.problem = resolve_problem(args.problem)
    except FileNotFoundError as error:
        print(f"atr-plan: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    domain_path = args.domain or default_domain_path()
    if args.checkpoint and (args.symbolic or args.policy == "scripted"):
        parser.error("--checkpoint is for the closed loop with --policy learned or auto")
    if not args.symbolic:
        return _plan_in_simulation(args)
    limits = Limits(args.timeout, args.max_memory)
    started = time.perf_counter()
    name = args.problem.stem
    try:
        domain, problem = _load(args.domain, args.problem, limits)
        name = problem.name
        load_seconds = time.perf_counter() - started
        if args.planner == "fast-downward":
            from atr_tamp import fast_downward

            fragments = [] if args.domain is not None else _plugin_fragments("atr-plan",
                                                                             quiet=True)
            try:
                result = _fast_downward(args, domain_path, fragments, limits.remaining())
            except fast_downward.FastDownwardUnavailable as error:
                print(f"atr-plan: error: {error}", file=sys.stderr)
                return EXIT_USAGE
        else:
            result = plan(domain, problem, search=args.planner, limits=limits)
    except LimitReached as reached:
        load_seconds = time.perf_counter() - started
        result = limit_result(reached, args.planner, 0.0)
    except PDDLError as error:
        print(f"atr-plan: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    result.timings["load"] = load_seconds
    _report(result, name, args.json)
    return EXIT_OK if result.solved else EXIT_FAILED


def _fast_downward(args: argparse.Namespace, domain_path: Path, fragments: list[Path],
                   time_limit: float | None) -> PlanResult:
    """Run Fast Downward on the problem, with plugin actions added to the default domain."""
    import tempfile

    from atr_tamp import fast_downward

    if not fragments:
        return fast_downward.solve_files(domain_path, args.problem, time_limit=time_limit)
    with tempfile.TemporaryDirectory(prefix="atr-domain-") as folder:
        merged = Path(folder) / "domain.pddl"
        merged.write_text(extended_domain_text(domain_path, fragments))
        return fast_downward.solve_files(merged, args.problem, time_limit=time_limit)


def _load(domain_path: Path | None, problem_path: Path,
          limits: Limits | None = None) -> tuple[Domain, Problem]:
    """Load the problem with its domain.

    The domain is ``--domain`` when given, else the tabletop domain extended by the
    actions of installed skill plugins.
    """
    if domain_path is not None:
        return load(domain_path, problem_path, limits)
    domain = _plugin_domain("atr-plan")
    return domain, load_problem(problem_path, domain, limits)


def _plugin_domain(prog: str) -> Domain:
    """Return the tabletop domain with the actions of the skill plugins that load."""
    usable = _plugin_fragments(prog)
    return (extend_domain(default_domain_path(), usable) if usable
            else load_domain(default_domain_path()))


def _plugin_fragments(prog: str, quiet: bool = False) -> list[Path]:
    """Return the PDDL fragments of the skill plugins that load and whose PDDL is valid.

    A plugin that fails to import, or whose fragment is invalid, is left out with a
    warning on stderr (unless ``quiet``) that names it and the reason.
    """
    from atr_tamp.skill import domain_fragments, load_warnings

    fragments = domain_fragments()
    warnings = load_warnings()
    usable = []
    for fragment in fragments:
        try:
            extend_domain(default_domain_path(), [fragment])
        except PDDLError as error:
            warnings.append(f"warning: the skill plugin fragment {fragment} is invalid, its "
                            f"action is left out: {error}")
            continue
        usable.append(fragment)
    for line in [] if quiet else warnings:
        print(f"{prog}: {line}", file=sys.stderr)
    return usable


def _plan_in_simulation(args: argparse.Namespace) -> int:
    """Run the closed loop on the problem in simulation; return the exit code."""
    # The simulator is imported here so that ``atr-plan --symbolic`` does not pay for it.
    from atr_tamp.acting import checkpoint_overrides
    from atr_tamp.executor import PolicyUnavailable, execute_problem
    from atr_tamp.scene_graph import SceneGraphError, from_pddl_problem
    from atr_tamp.sim.generate import InfeasibleScene
    from atr_tamp.sim.recording import write_gif
    from atr_tamp.skill import REGISTRY, SkillError

    def show(step) -> None:
        verdict = "success" if step.success else f"failure ({step.message or 'not reached'})"
        plan_text = ", ".join(_format_step(s) for s in step.plan)
        print(f"step {len(shown) + 1}: {_format_step(step.action)} ({step.policy}) -> {verdict}  "
              f"[plan: {plan_text}]")
        shown.append(step)

    shown: list = []
    try:
        library = (REGISTRY.with_checkpoints(checkpoint_overrides(args.checkpoint))
                   if args.checkpoint else None)
        domain, problem = _load(args.domain, args.problem)
        sizes = from_pddl_problem(args.problem.read_text(), str(args.problem)).start.sizes()
        execution, frames = execute_problem(domain, problem, sizes=sizes, seed=args.seed,
                                            gui=args.gui, policy=args.policy,
                                            record=args.record is not None, on_step=show,
                                            registry=library)
    except (PDDLError, SceneGraphError, InfeasibleScene, PolicyUnavailable, SkillError,
            ValueError) as error:
        print(f"atr-plan: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    if execution.success:
        print(f"Goal of {problem.name} reached with {execution.skills_used} skills.")
    else:
        print(f"Goal of {problem.name} not reached: {execution.reason}.")
    if args.record is not None:
        write_gif(args.record, frames)
        print(f"wrote {len(frames)} frames to {args.record}")
    if args.json:
        import json

        print(json.dumps({
            "plan": [list(s) for s in execution.first_plan or []],
            "steps": [{"action": list(s.action), "success": s.success, "policy": s.policy}
                      for s in execution.steps],
            "success": execution.success,
            "skills_used": execution.skills_used,
            "reason": execution.reason,
        }))
    return EXIT_OK if execution.success else EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(plan_main())
