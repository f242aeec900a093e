"""``atr-eval``: a skill's policy on a suite of single-step tasks, or the closed loop on problems.

``atr-eval --skill K`` runs one policy of skill K on a suite (``atr_tamp.suites``:
``default``, generated feasible tasks; ``wide``, sizes over each type's whole range;
``problems``, its single-step problems; or the problem files of ``--tasks DIR``) and
prints the success rate with its 95% interval. The policies: ``scripted`` (the oracle),
``learned`` (a checkpoint: the shipped one or ``--checkpoint``), ``auto``, and the
baselines a learned policy must beat, ``constant`` (the best single action, found by a
search and cached: ``atr_tamp.baselines``) and ``untrained``, both in the parametrization
(action frame, heights) of the checkpoint, or of ``--frame`` / ``--heights``.

``atr-eval PROBLEM ...`` runs the closed loop on sequential problems, with the shipped
checkpoints or, for ``--checkpoint SKILL=FILE``, that skill's (a skill library of one's
own); it names each learned skill's checkpoint and the aids it was trained with.

Exit codes: 0 the episodes ran (whatever the success rate); 2 bad input (unknown skill,
policy or suite, bad flag, unreadable task folder or checkpoint).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from atr_tamp.acting import POLICIES
from atr_tamp.cli import EXIT_OK, EXIT_USAGE, _load
from atr_tamp.pddl import PDDLError
from atr_tamp.resources import resolve_problem
from atr_tamp.sim.layout import PHYSICS_HZ

#: The policies atr-eval runs: those of the closed loop and the two baselines.
EVAL_POLICIES = (*POLICIES, "constant", "untrained")
#: The suites of --suite.
SUITE_NAMES = ("default", "wide", "problems")


def _eval_parser() -> argparse.ArgumentParser:
    from atr_tamp.policy import ACTION_FRAMES, HEIGHT_FRAMES
    from atr_tamp.skill import entry_point_names

    parser = argparse.ArgumentParser(
        prog="atr-eval",
        description="Run a skill's policy on a suite of single-step tasks and print its "
                    "success rate (--skill), or run the closed loop on sequential PDDL "
                    "problems and print each one's success rate and mean number of skills.",
    )
    parser.add_argument("problems", nargs="*", metavar="PROBLEM",
                        help="sequential PDDL problems to evaluate in closed loop: files, or "
                             "names of shipped problems (e.g. salt_in_container)")
    parser.add_argument("--skill", metavar="SKILL",
                        help="the skill to evaluate on single-step tasks, a registered one: "
                             f"{', '.join(entry_point_names())}")
    parser.add_argument("--policy", choices=EVAL_POLICIES, default="scripted",
                        help="scripted: the heuristic oracle (default); learned: trained "
                             "checkpoints; auto: learned where one exists; constant: the "
                             "best single action (searched once, then cached); untrained: "
                             "a fresh policy network")
    parser.add_argument("--suite", choices=SUITE_NAMES, default="default",
                        help="with --skill: default, generated feasible tasks; wide, sizes "
                             "over each type's whole range, tasks the scripted policy "
                             "solves; problems, the skill's single-step problems")
    parser.add_argument("--checkpoint", action="append", default=[], metavar="FILE",
                        help="with --skill and --policy learned: act with this policy "
                             "checkpoint (e.g. a run's policy.pt) instead of the shipped one; "
                             "with constant or untrained: take its action frame and heights. "
                             "With PROBLEMs and --policy learned or auto: SKILL=FILE, that "
                             "skill's checkpoint in the closed loop (repeat for others)")
    parser.add_argument("--frame", choices=ACTION_FRAMES, default=None,
                        help="with --policy constant or untrained: the action frame "
                             "(default: the checkpoint's, else world)")
    parser.add_argument("--heights", choices=HEIGHT_FRAMES, default=None,
                        help="with --policy constant or untrained: the heights' frame")
    parser.add_argument("--episodes", type=int, default=10, metavar="N",
                        help="number of episodes (default 10)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="seed of the first episode (the wide suite's tasks are fixed)")
    parser.add_argument("--tasks", type=Path, default=None, metavar="DIR",
                        help="cycle over the single-step problem files in DIR instead of "
                             "a suite")
    parser.add_argument("--record", type=Path, default=None, metavar="OUT.gif",
                        help="write an animated GIF of the episodes")
    parser.add_argument("--physics-hz", type=int, default=PHYSICS_HZ, metavar="HZ",
                        help=f"physics steps per simulated second (default {PHYSICS_HZ})")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object as the last line of stdout")
    return parser


def wilson_interval(successes: int, episodes: int, z: float = 1.96) -> tuple[float, float]:
    """Return the 95% Wilson score interval of a success rate."""
    if episodes == 0:
        return 0.0, 1.0
    p = successes / episodes
    centre = (p + z * z / (2 * episodes)) / (1 + z * z / episodes)
    half = z * math.sqrt(p * (1 - p) / episodes + z * z / (4 * episodes ** 2)) / (
        1 + z * z / episodes)
    return max(0.0, centre - half), min(1.0, centre + half)


class _Baseline:
    """A baseline policy acting like a learned one: ``act(observation)`` on the env's view."""

    def __init__(self, network: Any, label: str) -> None:
        self.network, self.label = network, label

    def action(self, observation: dict) -> Any:
        return self.network.act(observation, deterministic=True)


def _baseline(args: argparse.Namespace, skill: Any) -> _Baseline:
    """Return the constant or untrained policy in the checkpoint's (or the flags') frame."""
    from atr_tamp.baselines import best_constant, constant_policy, untrained_policy
    from atr_tamp.policy import PolicyConfig, load_policy

    config = PolicyConfig()
    checkpoint = args.checkpoint or skill.checkpoint
    if checkpoint is not None:
        config = load_policy(checkpoint, skill.name).config
    config = dataclasses.replace(
        config, action_frame=args.frame or config.action_frame,
        heights=args.heights or config.heights)
    if args.policy == "untrained":
        return _Baseline(untrained_policy(skill.name, config), "untrained")
    suite = "problems" if args.tasks is not None else args.suite
    u, score = best_constant(skill.name, config, suite if suite != "problems" else "default",
                             args.physics_hz,
                             progress=lambda line: print(line, file=sys.stderr))
    return _Baseline(constant_policy(skill.name, u, config), f"constant (search score "
                                                             f"{score:.2f})")


def _episodes(args: argparse.Namespace) -> list[Any]:
    """Return the suite's episodes, or those of the ``--tasks`` folder.

    Raises:
        ValueError: For a folder without problems, or a suite the skill cannot have.
        PDDLError: For an invalid problem file.
    """
    from atr_tamp.sim.tasks import task_from_problem
    from atr_tamp.suites import SuiteEpisode, suite_episodes

    if args.tasks is None:
        return suite_episodes(args.skill, args.suite, args.episodes, args.seed,
                              args.physics_hz,
                              progress=lambda line: print(line, file=sys.stderr))
    files = sorted(args.tasks.glob("*.pddl")) if args.tasks.is_dir() else []
    if not files:
        raise ValueError(f"{args.tasks} is not a folder of .pddl problem files")
    tasks = [task_from_problem(path, args.skill) for path in files]
    return [SuiteEpisode(tasks[k % len(tasks)], args.seed + k) for k in range(args.episodes)]


def _evaluate_skill(args: argparse.Namespace) -> int:
    """Run the skill's chosen policy on the episodes; print each and the rate."""
    from atr_tamp.acting import PolicyUnavailable, SkillPolicies
    from atr_tamp.checkpoints import CheckpointError
    from atr_tamp.sim.env import SkillEnv
    from atr_tamp.sim.recording import frame_every, write_gif
    from atr_tamp.skill import REGISTRY, SkillError, load_warnings

    try:
        skill = REGISTRY.get(args.skill)
        if args.checkpoint is not None:
            if not args.checkpoint.is_file():
                raise ValueError(f"no checkpoint file {args.checkpoint}")
            skill = dataclasses.replace(skill, checkpoint=args.checkpoint)
        baseline = _baseline(args, skill) if args.policy in ("constant", "untrained") else None
        policies = SkillPolicies(args.policy if baseline is None else "scripted", [skill])
        episodes = _episodes(args)
    except (SkillError, PolicyUnavailable, CheckpointError, PDDLError, ValueError,
            OSError) as error:
        for line in load_warnings():
            print(f"atr-eval: {line}", file=sys.stderr)
        print(f"atr-eval: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    network = baseline.network if baseline is not None else policies.learned.get(skill.name)
    aids = None
    if baseline is None and network is not None:
        aids = network.aids
        print(f"{skill.name} checkpoint {skill.checkpoint}: trained with {_aids_text(aids)}")
    source = baseline.label if baseline is not None else policies.source(skill)
    recording = args.record is not None
    # A network observes through its own layout and cloud size: the environment's
    # observation is then the one it acts on.
    observing = {"layout": network.layout, "points_per_object": network.points_per_object
                 } if network is not None else {}
    env = SkillEnv(args.skill, render_mode="rgb_array" if recording else None,
                   record_every=frame_every(args.physics_hz) if recording else None,
                   physics_hz=args.physics_hz, **observing)
    frames, successes, ran = [], 0, 0
    started = time.perf_counter()
    try:
        for number, episode in enumerate(episodes, start=1):
            options = {"task": episode.task} if episode.task is not None else None
            observation, reset_info = env.reset(seed=episode.seed, options=options)
            task = reset_info["task"]
            if baseline is not None:
                action = baseline.action(observation)
            else:
                policies.reseed(episode.seed)
                action, _ = policies.act(skill, env.world, task.i, task.j, task.env_context,
                                         view=env.view, observation=observation)
            reward, info = env.execute(action)
            successes += reward > 0
            ran += 1
            verdict = "success" if reward > 0 else "failure: " + "; ".join(
                filter(None, [info["message"], *info["reasons"]]))
            print(f"episode {number}/{len(episodes)} {args.skill}({task.i}, {task.j}) "
                  f"[{task.name}]: {verdict}")
            frames.extend(env.frames)
            if recording:
                frames.append(env.render())
    finally:
        env.close()
    seconds = time.perf_counter() - started
    rate = successes / max(ran, 1)
    low, high = wilson_interval(successes, ran)
    suite = "tasks of " + str(args.tasks) if args.tasks is not None else f"the {args.suite} suite"
    print(f"{args.skill} with the {source} policy on {suite}: {successes}/{ran} succeeded "
          f"({rate:.0%}, 95% interval {low:.2f}-{high:.2f}) in {seconds:.1f} s "
          f"({ran / seconds:.2f} episodes/s)")
    if recording:
        write_gif(args.record, frames)
        print(f"wrote {len(frames)} frames to {args.record}")
    if args.json:
        print(json.dumps({"skill": args.skill, "policy": args.policy, "source": source,
                          "suite": None if args.tasks is not None else args.suite,
                          "aids": aids, "episodes": ran, "success_rate": rate,
                          "interval": [round(low, 4), round(high, 4)],
                          "seconds": round(seconds, 3)}))
    return EXIT_OK


def _aids_text(aids: list[dict] | None) -> str:
    """Return the aids a checkpoint was trained with, as ``name=value`` pairs."""
    if aids is None:
        return "aids not recorded"
    if not aids:
        return "no aids"
    return "aids " + ", ".join(f"{aid['name']}={aid['value']}" for aid in aids)


def _evaluate_sequential(args: argparse.Namespace) -> int:
    """Run the closed loop on each problem for ``args.episodes`` seeds; print the rates."""
    from atr_tamp.executor import Executor, PolicyUnavailable, initial_scene
    from atr_tamp.scene_graph import SceneGraphError, from_pddl_problem
    from atr_tamp.sim.generate import InfeasibleScene, check_realisable
    from atr_tamp.sim.recording import RecordingWorld, write_gif
    from atr_tamp.skill import REGISTRY, SkillError

    started = time.perf_counter()
    rows, frames = [], []
    acting: dict[str, dict] = {}  # the learned skills: checkpoint and aids
    world = None
    try:
        library = REGISTRY.with_checkpoints(args.library) if args.library else None
        world = RecordingWorld(seed=args.seed, physics_hz=args.physics_hz)
        for path in args.problems:
            domain, problem = _load(None, path)
            sizes = from_pddl_problem(path.read_text(), str(path)).start.sizes()
            # A problem no scene can realise is bad input; it fails before any episode.
            check_realisable(initial_scene(problem, sizes))
            executor = Executor(world, domain, policy=args.policy, registry=library)
            _name_learned(executor, acting)
            row = _closed_loop_episodes(args, executor, domain, problem, sizes, frames)
            rows.append({"problem": problem.name, "file": str(path), **row})
    except (PDDLError, SceneGraphError, InfeasibleScene, PolicyUnavailable, SkillError,
            ValueError, OSError) as error:
        print(f"atr-eval: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        if world is not None:
            world.close()
    seconds = time.perf_counter() - started
    for row in rows:
        print(f"{row['problem']}: {row['success_rate']:.0%} of {row['episodes']} episodes "
              f"reached the goal; {row['mean_skills']:.2f} skills on average")
    if args.record is not None and frames:
        write_gif(args.record, frames)
        print(f"wrote {len(frames)} frames to {args.record}")
    if args.json:
        print(json.dumps({"policy": args.policy, "learned": acting, "tasks": rows,
                          "seconds": round(seconds, 3)}))
    return EXIT_OK


def _name_learned(executor: Any, acting: dict[str, dict]) -> None:
    """Print each learned skill's checkpoint and aids once; keep them in ``acting``."""
    for name, network in executor.policies.learned.items():
        if name not in acting:
            acting[name] = {"checkpoint": str(executor.registry.get(name).checkpoint),
                            "aids": network.aids}
            print(f"{name} checkpoint {acting[name]['checkpoint']}: trained with "
                  f"{_aids_text(network.aids)}")


def _closed_loop_episodes(args: argparse.Namespace, executor: Any, domain: Any, problem: Any,
                          sizes: dict, frames: list) -> dict[str, Any]:
    """Run one problem's episodes; print each; return its row (rate, skills, unbuilt)."""
    from atr_tamp.executor import execute_problem
    from atr_tamp.sim.generate import InfeasibleScene

    successes, unbuilt, skills = 0, 0, []
    for episode in range(args.episodes):
        record = args.record is not None and episode == 0
        label = f"{problem.name} episode {episode + 1}/{args.episodes}"
        try:
            execution, shot = execute_problem(domain, problem, sizes=sizes,
                                              seed=args.seed + episode, record=record,
                                              executor=executor)
        except InfeasibleScene as error:
            # Rejection sampling ran out of attempts for this seed: a failed episode,
            # counted apart, not a reason to stop the evaluation.
            unbuilt += 1
            skills.append(0)
            print(f"{label}: failure: the initial state could not be built: {error}")
            continue
        frames.extend(shot)
        successes += execution.success
        skills.append(execution.skills_used)
        print(f"{label}: {'success' if execution.success else 'failure: ' + execution.reason}"
              f" ({execution.skills_used} skills)")
    return {"episodes": args.episodes, "success_rate": successes / args.episodes,
            "mean_skills": sum(skills) / len(skills), "unbuilt_episodes": unbuilt}


def _checkpoint_args(parser: argparse.ArgumentParser, args: argparse.Namespace
                     ) -> tuple[Path | None, dict[str, Path]]:
    """Return ``--checkpoint`` as the skill's one file, or the closed loop's library.

    Exits with a usage error (2) for a combination that does not use it.
    """
    from atr_tamp.acting import checkpoint_overrides

    if not args.checkpoint:
        return None, {}
    if args.problems:
        if args.policy not in ("learned", "auto"):
            parser.error("--checkpoint SKILL=FILE with problems needs --policy learned or auto")
        try:
            return None, checkpoint_overrides(args.checkpoint)
        except ValueError as error:
            parser.error(str(error))
    if args.policy not in ("learned", "constant", "untrained"):
        parser.error("--checkpoint needs --skill SKILL and --policy learned (or constant, "
                     "untrained)")
    if len(args.checkpoint) > 1:
        parser.error("--skill takes one --checkpoint FILE")
    return Path(args.checkpoint[0]), {}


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
    args.checkpoint, args.library = _checkpoint_args(parser, args)
    if (args.frame or args.heights) and args.policy not in ("constant", "untrained"):
        parser.error("--frame and --heights are for --policy constant or untrained")
    if args.problems:
        if args.policy not in POLICIES:
            parser.error(f"the closed loop acts with {', '.join(POLICIES)}")
        try:
            args.problems = [resolve_problem(problem) for problem in args.problems]
        except FileNotFoundError as error:
            print(f"atr-eval: error: {error}", file=sys.stderr)
            return EXIT_USAGE
        return _evaluate_sequential(args)
    return _evaluate_skill(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(eval_main())
