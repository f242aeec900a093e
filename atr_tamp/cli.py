"""Command-line tools. ``atr-plan`` plans a PDDL problem; ``atr-eval`` evaluates a skill.

Exit codes of ``atr-plan``: 0 a plan was found; 1 no plan exists or time ran out (the
message says which); 2 bad input (unreadable or invalid PDDL, bad flag).
Exit codes of ``atr-eval``: 0 the episodes ran (whatever the success rate); 2 bad input
(unknown skill or policy, bad flag, unreadable task folder).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from atr_tamp import fast_downward
from atr_tamp.acting import POLICIES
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
from atr_tamp.planner import SEARCHES, PlanResult, plan
from atr_tamp.resources import resolve_problem
from atr_tamp.sim.layout import PHYSICS_HZ
from atr_tamp.vocabulary import default_domain_path

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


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
                        help="give up after S seconds of search")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object as the last line of stdout")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="random seed of the simulated scene (default 0)")
    parser.add_argument("--gui", action="store_true", help="show PyBullet's GUI")
    parser.add_argument("--record", type=Path, default=None, metavar="RUN.gif",
                        help="write the simulated rollout as an animated GIF")
    parser.add_argument("--policy", choices=POLICIES, default="auto",
                        help="skill policies: scripted heuristics, learned checkpoints, or "
                             "auto (learned where a checkpoint exists; the default)")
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
    if args.record is not None and args.record.suffix.lower() != ".gif":
        parser.error("--record writes a GIF: give a file name ending in .gif")
    try:
        args.problem = resolve_problem(args.problem)
    except FileNotFoundError as error:
        print(f"atr-plan: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    domain_path = args.domain or default_domain_path()
    if not args.symbolic:
        return _plan_in_simulation(args)
    try:
        started = time.perf_counter()
        domain, problem = _load(args.domain, args.problem)
        load_seconds = time.perf_counter() - started
        if args.planner == "fast-downward":
            fragments = [] if args.domain is not None else _plugin_fragments("atr-plan",
                                                                             quiet=True)
            result = _fast_downward(args, domain_path, fragments)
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


def _fast_downward(args: argparse.Namespace, domain_path: Path,
                   fragments: list[Path]) -> PlanResult:
    """Run Fast Downward on the problem, with plugin actions added to the default domain."""
    if not fragments:
        return fast_downward.solve_files(domain_path, args.problem, time_limit=args.timeout)
    with tempfile.TemporaryDirectory(prefix="atr-domain-") as folder:
        merged = Path(folder) / "domain.pddl"
        merged.write_text(extended_domain_text(domain_path, fragments))
        return fast_downward.solve_files(merged, args.problem, time_limit=args.timeout)


def _load(domain_path: Path | None, problem_path: Path) -> tuple[Domain, Problem]:
    """Load the problem with its domain.

    The domain is ``--domain`` when given, else the tabletop domain extended by the
    actions of installed skill plugins.
    """
    if domain_path is not None:
        return load(domain_path, problem_path)
    domain = _plugin_domain("atr-plan")
    return domain, load_problem(problem_path, domain)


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
    from atr_tamp.executor import PolicyUnavailable, execute_problem
    from atr_tamp.scene_graph import SceneGraphError, from_pddl_problem
    from atr_tamp.sim.generate import InfeasibleScene
    from atr_tamp.sim.recording import write_gif
    from atr_tamp.skill import SkillError

    def show(step) -> None:
        verdict = "success" if step.success else f"failure ({step.message or 'not reached'})"
        plan_text = ", ".join(_format_step(s) for s in step.plan)
        print(f"step {len(shown) + 1}: {_format_step(step.action)} ({step.policy}) -> {verdict}  "
              f"[plan: {plan_text}]")
        shown.append(step)

    shown: list = []
    try:
        domain, problem = _load(args.domain, args.problem)
        sizes = from_pddl_problem(args.problem.read_text(), str(args.problem)).start.sizes()
        execution, frames = execute_problem(domain, problem, sizes=sizes, seed=args.seed,
                                            gui=args.gui, policy=args.policy,
                                            record=args.record is not None, on_step=show)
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
        print(json.dumps({
            "plan": [list(s) for s in execution.first_plan or []],
            "steps": [{"action": list(s.action), "success": s.success, "policy": s.policy}
                      for s in execution.steps],
            "success": execution.success,
            "skills_used": execution.skills_used,
            "reason": execution.reason,
        }))
    return EXIT_OK if execution.success else EXIT_FAILED


def _eval_parser() -> argparse.ArgumentParser:
    from atr_tamp.skill import entry_point_names

    parser = argparse.ArgumentParser(
        prog="atr-eval",
        description="Run a skill's policy on feasible single-step tasks and print its "
                    "success rate (--skill), or run the closed loop on sequential PDDL "
                    "problems and print each one's success rate and mean number of skills.",
    )
    parser.add_argument("problems", nargs="*", metavar="PROBLEM",
                        help="sequential PDDL problems to evaluate in closed loop: files, or "
                             "names of shipped problems (e.g. salt_in_container)")
    parser.add_argument("--skill", metavar="SKILL",
                        help="the skill to evaluate on single-step tasks, a registered one: "
                             f"{', '.join(entry_point_names())}")
    parser.add_argument("--policy", choices=POLICIES,
                        default="scripted", help="scripted: the heuristic oracle (default); "
                        "learned: trained checkpoints; auto: learned where one exists")
    parser.add_argument("--checkpoint", type=Path, default=None, metavar="FILE",
                        help="with --skill and --policy learned: act with this policy "
                             "checkpoint (e.g. a run's policy.pt) instead of the shipped one")
    parser.add_argument("--episodes", type=int, default=10, metavar="N",
                        help="number of episodes (default 10)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="random seed")
    parser.add_argument("--tasks", type=Path, default=None, metavar="DIR",
                        help="cycle over the single-step problem files in DIR instead of "
                             "sampling tasks")
    parser.add_argument("--record", type=Path, default=None, metavar="OUT.gif",
                        help="write an animated GIF of the episodes")
    parser.add_argument("--physics-hz", type=int, default=PHYSICS_HZ, metavar="HZ",
                        help=f"physics steps per simulated second (default {PHYSICS_HZ})")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object as the last line of stdout")
    return parser


def _evaluate_sequential(args: argparse.Namespace) -> int:
    """Run the closed loop on each problem for ``args.episodes`` seeds; print the rates."""
    from atr_tamp.executor import Executor, PolicyUnavailable, execute_problem, initial_scene
    from atr_tamp.scene_graph import SceneGraphError, from_pddl_problem
    from atr_tamp.sim.generate import InfeasibleScene, check_realisable
    from atr_tamp.sim.recording import RecordingWorld, write_gif
    from atr_tamp.skill import SkillError

    started = time.perf_counter()
    rows, frames = [], []
    world = RecordingWorld(seed=args.seed, physics_hz=args.physics_hz)
    try:
        for path in args.problems:
            domain, problem = _load(None, path)
            sizes = from_pddl_problem(path.read_text(), str(path)).start.sizes()
            # A problem no scene can realise is bad input; it fails before any episode.
            check_realisable(initial_scene(problem, sizes))
            executor = Executor(world, domain, policy=args.policy)
            successes, unbuilt, skills = 0, 0, []
            for episode in range(args.episodes):
                record = args.record is not None and episode == 0
                label = f"{problem.name} episode {episode + 1}/{args.episodes}"
                try:
                    execution, shot = execute_problem(domain, problem, sizes=sizes,
                                                      seed=args.seed + episode, record=record,
                                                      executor=executor)
                except InfeasibleScene as error:
                    # Rejection sampling ran out of attempts for this seed: a failed
                    # episode, counted apart, not a reason to stop the evaluation.
                    unbuilt += 1
                    skills.append(0)
                    print(f"{label}: failure: the initial state could not be built: {error}")
                    continue
                frames.extend(shot)
                successes += execution.success
                skills.append(execution.skills_used)
                print(f"{label}: "
                      f"{'success' if execution.success else 'failure: ' + execution.reason}"
                      f" ({execution.skills_used} skills)")
            rows.append({"problem": problem.name, "file": str(path),
                         "episodes": args.episodes,
                         "success_rate": successes / args.episodes,
                         "mean_skills": sum(skills) / len(skills),
                         "unbuilt_episodes": unbuilt})
    except (PDDLError, SceneGraphError, InfeasibleScene, PolicyUnavailable, SkillError,
            ValueError, OSError) as error:
        print(f"atr-eval: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        world.close()
    seconds = time.perf_counter() - started
    for row in rows:
        print(f"{row['problem']}: {row['success_rate']:.0%} of {row['episodes']} episodes "
              f"reached the goal; {row['mean_skills']:.2f} skills on average")
    if args.record is not None and frames:
        write_gif(args.record, frames)
        print(f"wrote {len(frames)} frames to {args.record}")
    if args.json:
        print(json.dumps({"policy": args.policy, "tasks": rows, "seconds": round(seconds, 3)}))
    return EXIT_OK


def eval_main(argv: Sequence[str] | None = None) -> int:
    """Run ``atr-eval`` and return its exit code."""
    parser = _eval_parser()
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if args.physics_hz < 1:
        parser.error("--physics-hz must be at least 1")
    if args.record is not None and args.record.suffix.lower() != ".gif":
        parser.error("--record writes a GIF: give a file name ending in .gif")
    if bool(args.problems) == (args.skill is not None):
        parser.error("give either --skill SKILL or sequential PROBLEM files, not both")
    if args.checkpoint is not None and (args.problems or args.policy != "learned"):
        parser.error("--checkpoint needs --skill SKILL and --policy learned")
    if args.problems:
        try:
            args.problems = [resolve_problem(problem) for problem in args.problems]
        except FileNotFoundError as error:
            print(f"atr-eval: error: {error}", file=sys.stderr)
            return EXIT_USAGE
        return _evaluate_sequential(args)
    # The simulator is imported here so that ``atr-plan`` does not pay for PyBullet.
    from atr_tamp.acting import PolicyUnavailable, SkillPolicies
    from atr_tamp.sim.env import SkillEnv
    from atr_tamp.sim.recording import frame_every, write_gif
    from atr_tamp.sim.tasks import task_from_problem
    from atr_tamp.skill import REGISTRY, SkillError, load_warnings

    try:
        skill = REGISTRY.get(args.skill)
    except SkillError as error:
        for line in load_warnings():
            print(f"atr-eval: {line}", file=sys.stderr)
        print(f"atr-eval: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    if args.checkpoint is not None:
        if not args.checkpoint.is_file():
            print(f"atr-eval: error: no checkpoint file {args.checkpoint}", file=sys.stderr)
            return EXIT_USAGE
        skill = dataclasses.replace(skill, checkpoint=args.checkpoint)
    try:
        policies = SkillPolicies(args.policy, [skill])
    except PolicyUnavailable as error:
        print(f"atr-eval: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    network = policies.learned.get(skill.name)
    aids = network.aids if network is not None else None
    if network is not None:
        print(f"{skill.name} checkpoint {skill.checkpoint}: trained with "
              f"{_aids_text(aids)}")
    tasks = None
    if args.tasks is not None:
        files = sorted(args.tasks.glob("*.pddl")) if args.tasks.is_dir() else []
        if not files:
            print(f"atr-eval: error: {args.tasks} is not a folder of .pddl problem files",
                  file=sys.stderr)
            return EXIT_USAGE
        try:
            tasks = [task_from_problem(path, args.skill) for path in files]
        except (PDDLError, ValueError) as error:
            print(f"atr-eval: error: {error}", file=sys.stderr)
            return EXIT_USAGE
    recording = args.record is not None
    # A learned policy observes through its own layout and cloud size: the environment's
    # observation is then the one the policy acts on.
    observing = {"layout": network.layout, "points_per_object": network.points_per_object
                 } if network is not None else {}
    env = SkillEnv(args.skill, render_mode="rgb_array" if recording else None,
                   record_every=frame_every(args.physics_hz) if recording else None,
                   physics_hz=args.physics_hz, **observing)
    frames = []
    successes = 0
    started = time.perf_counter()
    try:
        for episode in range(args.episodes):
            options = {"task": tasks[episode % len(tasks)]} if tasks else None
            observation, reset_info = env.reset(seed=args.seed + episode, options=options)
            task = reset_info["task"]
            policies.reseed(args.seed + episode)
            action, _ = policies.act(skill, env.world, task.i, task.j, task.env_context,
                                     view=env.view, observation=observation)
            reward, info = env.execute(action)
            successes += reward > 0
            verdict = "success" if reward > 0 else "failure: " + "; ".join(
                filter(None, [info["message"], *info["reasons"]]))
            print(f"episode {episode + 1}/{args.episodes} {args.skill}({task.i}, {task.j}) "
                  f"[{task.name}]: {verdict}")
            frames.extend(env.frames)
            if recording:
                frames.append(env.render())
    finally:
        env.close()
    seconds = time.perf_counter() - started
    rate = successes / args.episodes
    print(f"{args.skill} with the {policies.source(skill)} policy: {successes}/{args.episodes} "
          f"succeeded ({rate:.0%}) in {seconds:.1f} s "
          f"({args.episodes / seconds:.2f} episodes/s)")
    if recording:
        write_gif(args.record, frames)
        print(f"wrote {len(frames)} frames to {args.record}")
    if args.json:
        print(json.dumps({"skill": args.skill, "policy": args.policy,
                          "source": policies.source(skill), "aids": aids,
                          "episodes": args.episodes, "success_rate": rate,
                          "seconds": round(seconds, 3)}))
    return EXIT_OK


def _aids_text(aids: list[dict] | None) -> str:
    """Return the aids a checkpoint was trained with, as ``name=value`` pairs."""
    if aids is None:
        return "aids not recorded"
    if not aids:
        return "no aids"
    return "aids " + ", ".join(f"{aid['name']}={aid['value']}" for aid in aids)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(plan_main())
