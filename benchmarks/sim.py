"""Benchmark the simulation: skill episodes per second against their physical floor, in one run.

Run it from anywhere (paths are resolved against the repository)::

    python benchmarks/sim.py [--quick] [--episodes N] [--graphs N] [--out docs/benchmarks.md]

It measures, in one process on one core, so that every ratio compares figures taken on the
same (shared, noisy) machine at the same time:

1. **Episodes** of every skill's ``atr_tamp.sim.env.SkillEnv``: one episode is ``reset`` (a
   feasible task drawn with ``atr_tamp.sim.tasks.sample_task``, its scene generated, the
   observation rendered and perceived) and one ``execute`` with the scripted policy's
   action (the primitive and the success check): the issue's generate, observe, primitive,
   success check, and what training, its evaluations and ``atr-eval`` run (``step`` adds a
   final observation that none of them reads). The scripted policy's own call is not
   part of the episode's time. The wall time is split by phase (sampling,
   generation, observation, primitive, success check) and, across phases, into physics
   (time inside ``World.step``, i.e. ``pybullet.stepSimulation``), rendering (time inside
   ``Camera.render``: ``getCameraImage`` and the back-projection) and the rest: control
   and inverse kinematics in the primitive, placement and perception in generation.
   The benchmark wraps those methods while it runs; it edits no library code.
2. **The physical floor** of the same world: right after each episode its scene is rebuilt
   in a second world (the arm holding its home pose), where the raw
   ``pybullet.stepSimulation`` rate and the camera's ``getCameraImage`` time are taken,
   the image drawn as ``Camera.render`` draws it
   (without the robot). An episode's floor is
   ``steps / raw steps per second + renders * render time``. Beside it the report gives
   the episode against its *own* physics: the time its ``stepSimulation`` calls took in
   the episode (the moving arm's and the held objects' contacts included) plus its renders
   at the floor's render time, so that the share of everything that is not PyBullet shows
   apart from how much dearer a step with contacts is than an idle one.
3. **The round trip** generate -> perceive -> compare (``scene_mismatches``) on feasible
   scene graphs: the random feasible graphs of ``tests/test_generate_perceive.py``
   (``random_feasible_graph``, drawn and generated exactly as its at-scale test does), and
   the scenes of ``sample_task`` for every skill in turn.
4. **Peak memory**: the process's peak resident set (``resource.getrusage``'s
   ``ru_maxrss``, PyBullet's C++ memory included) after each part, and the Python heap's
   peak (``tracemalloc``) over one untimed extra episode per skill.

With ``--profile`` it also prints the ``cProfile`` top of one episode per skill.

The results are printed, and the Markdown section between ``<!-- sim-benchmark:start -->``
and ``<!-- sim-benchmark:end -->`` of ``--out`` is written or replaced (other sections are
kept), with the targets and a pass/fail mark per row.

Exit status: 1 when the round trip holds on less than 99% of either set of graphs, else 0.
Missed speed targets are reported, not turned into a failing exit status.
"""

from __future__ import annotations

import argparse
import cProfile
import importlib.util
import io
import os
import platform
import pstats
import resource
import shlex
import statistics
import sys
import time
import tracemalloc
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pybullet
from _markdown import write_section

from atr_tamp.scene_graph import SceneGraph
from atr_tamp.sim import env as env_module
from atr_tamp.sim.control import ControlConfig
from atr_tamp.sim.env import SkillEnv
from atr_tamp.sim.generate import InfeasibleScene, generate_scene
from atr_tamp.sim.layout import PHYSICS_HZ
from atr_tamp.sim.perception import Camera, perceive, scene_mismatches
from atr_tamp.sim.tasks import sample_task
from atr_tamp.sim.world import World
from atr_tamp.skill import REGISTRY, Skill

REPO = Path(__file__).resolve().parents[1]
ROUND_TRIP_TESTS = REPO / "tests" / "test_generate_perceive.py"

START_MARKER = "<!-- sim-benchmark:start -->"
END_MARKER = "<!-- sim-benchmark:end -->"

SKILLS = tuple(name for name in REGISTRY.names() if REGISTRY.get(name).scripted_policy)
#: Target: episodes per second on one core, for every skill.
EPISODE_RATE_TARGET = 15.0
#: Target: an episode takes at most this many times its physical floor.
FLOOR_FACTOR_TARGET = 2.0
#: Target: share of feasible graphs that generate, perceive and compare equal.
ROUND_TRIP_TARGET = 0.99
#: The at-scale round-trip test's seed: the benchmark draws the very graphs it checks.
ROUND_TRIP_SEED = 11
#: Raw physics steps timed on each episode's scene.
FLOOR_STEPS = 500
#: Renders timed on each episode's scene.
FLOOR_RENDERS = 10

PHASES = ("sample", "generate", "observe", "primitive", "success", "other")
PASS, FAIL = "pass", "**FAIL**"


# -- instrumentation ----------------------------------------------------------------------------


@dataclass
class Meter:
    """Time spent per phase, and inside each phase in physics and rendering (seconds)."""

    phase: str = "other"
    wall: dict[str, float] = field(default_factory=lambda: defaultdict(float))
    physics: dict[str, float] = field(default_factory=lambda: defaultdict(float))
    render: dict[str, float] = field(default_factory=lambda: defaultdict(float))
    steps: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    renders: int = 0

    def clear(self) -> None:
        self.phase = "other"
        for table in (self.wall, self.physics, self.render, self.steps):
            table.clear()
        self.renders = 0


def _in_phase(meter: Meter, phase: str, function: Callable[..., Any]) -> Callable[..., Any]:
    """Return ``function`` timed as ``phase`` (phases do not nest: the outer one keeps it)."""

    def timed(*args: Any, **kwargs: Any) -> Any:
        if meter.phase != "other":
            return function(*args, **kwargs)
        meter.phase = phase
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            meter.wall[phase] += time.perf_counter() - start
            meter.phase = "other"

    return timed


@contextmanager
def instrumented(meter: Meter) -> Iterator[None]:
    """Wrap the simulator's phases, ``World.step`` and ``Camera.render`` to feed ``meter``."""
    step, render = World.step, Camera.render

    def timed_step(world: World, n: int = 1) -> None:
        start = time.perf_counter()
        step(world, n)
        meter.physics[meter.phase] += time.perf_counter() - start
        meter.steps[meter.phase] += n

    def timed_render(camera: Camera, world: World) -> Any:
        start = time.perf_counter()
        try:
            return render(camera, world)
        finally:
            meter.render[meter.phase] += time.perf_counter() - start
            meter.renders += 1

    # SkillEnv looks these names up in its own module at call time, so replacing them
    # there times exactly the calls an episode makes.
    patched = {
        "sample_task": _in_phase(meter, "sample", env_module.sample_task),
        "generate_scene": _in_phase(meter, "generate", env_module.generate_scene),
        "check": _in_phase(meter, "success", env_module.check),
    }
    saved = {name: getattr(env_module, name) for name in patched}
    observation, execute = SkillEnv._observation, Skill.execute
    try:
        Skill.execute = _in_phase(meter, "primitive", execute)  # type: ignore[method-assign]
        World.step = timed_step  # type: ignore[method-assign]
        Camera.render = timed_render  # type: ignore[method-assign]
        SkillEnv._observation = _in_phase(meter, "observe", observation)  # type: ignore
        for name, value in patched.items():
            setattr(env_module, name, value)
        yield
    finally:
        World.step = step  # type: ignore[method-assign]
        Camera.render = render  # type: ignore[method-assign]
        SkillEnv._observation = observation  # type: ignore[method-assign]
        Skill.execute = execute  # type: ignore[method-assign]
        for name, value in saved.items():
            setattr(env_module, name, value)


# -- episodes -----------------------------------------------------------------------------------


@dataclass
class Episode:
    """One timed episode (seconds)."""

    wall: float
    cpu: float
    steps: int
    renders: int
    success: bool
    draws: int
    phases: dict[str, float]
    physics: dict[str, float]
    render: dict[str, float]


@dataclass
class Floor:
    """The physical floor of one skill's scenes."""

    steps_per_second: float
    """Raw ``stepSimulation`` rate over all the steps timed on the episodes' scenes."""
    render: float
    """Median ``getCameraImage`` time of the task camera, seconds."""


@dataclass
class SkillRow:
    """A skill's episodes, floor and memory."""

    skill: str
    episodes: list[Episode]
    floor: Floor
    max_rss_mib: float
    heap_peak_mib: float

    def total(self, attribute: str) -> float:
        return sum(getattr(e, attribute) for e in self.episodes)

    @property
    def rate(self) -> float:
        """Episodes per wall second."""
        return len(self.episodes) / self.total("wall")

    @property
    def cpu_rate(self) -> float:
        """Episodes per second of the process's CPU time."""
        return len(self.episodes) / self.total("cpu")

    def mean(self, attribute: str) -> float:
        return self.total(attribute) / len(self.episodes)

    def phase_mean(self, table: str, phase: str | None = None) -> float:
        """Return the mean over episodes of a phase's (or all phases') time in ``table``."""
        values = [sum(getattr(e, table).values()) if phase is None else getattr(e, table)[phase]
                  for e in self.episodes]
        return sum(values) / len(values)

    @property
    def own_physics_time(self) -> float:
        """The mean episode's own physics: its ``stepSimulation`` time plus its renders."""
        return self.phase_mean("physics") + self.mean("renders") * self.floor.render

    @property
    def floor_time(self) -> float:
        """The mean episode's floor: its steps at the raw rate plus its renders."""
        return (self.mean("steps") / self.floor.steps_per_second
                + self.mean("renders") * self.floor.render)


def run_episode(env: SkillEnv, meter: Meter, seed: int) -> Episode:
    """Run one episode with the scripted action and return its measurements."""
    meter.clear()
    first_steps = env.world.steps
    wall = cpu = 0.0
    start, start_cpu = time.perf_counter(), time.process_time()
    _, info = env.reset(seed=seed)
    wall += time.perf_counter() - start
    cpu += time.process_time() - start_cpu
    assert env.task is not None
    action = env.scripted_action()
    start, start_cpu = time.perf_counter(), time.process_time()
    reward, _ = env.execute(action)
    wall += time.perf_counter() - start
    cpu += time.process_time() - start_cpu
    phases = {phase: meter.wall[phase] for phase in PHASES[:-1]}
    phases["other"] = wall - sum(phases.values())
    return Episode(wall, cpu, env.world.steps - first_steps, meter.renders, reward > 0,
                   info["draws"], phases, {p: meter.physics[p] for p in PHASES},
                   {p: meter.render[p] for p in PHASES})


@dataclass
class FloorSamples:
    """Raw steps and renders timed beside a skill's episodes."""

    steps: int = 0
    step_seconds: float = 0.0
    renders: list[float] = field(default_factory=list)

    def floor(self) -> Floor:
        return Floor(self.steps / self.step_seconds, statistics.median(self.renders))


def time_floor(env: SkillEnv, seed: int, samples: FloorSamples) -> None:
    """Rebuild the scene of episode ``seed`` in ``env`` and time its raw steps and renders."""
    env.reset(seed=seed)
    assert env.task is not None
    client = env.world.client
    camera = Camera.from_context(env.task.env_context)
    view, projection = camera.view_matrix(), camera.projection_matrix()
    for index in range(FLOOR_RENDERS + 1):
        start = time.perf_counter()
        # What Camera.render draws: the scene without the robot.
        with env.world.robot_hidden():
            pybullet.getCameraImage(camera.width, camera.height, view, projection,
                                    renderer=pybullet.ER_TINY_RENDERER,
                                    physicsClientId=client)
        if index:  # the scene's first render loads its meshes
            samples.renders.append(time.perf_counter() - start)
    start = time.perf_counter()
    for _ in range(FLOOR_STEPS):
        pybullet.stepSimulation(physicsClientId=client)
    samples.step_seconds += time.perf_counter() - start
    samples.steps += FLOOR_STEPS


def measure_skill(skill: str, episodes: int, seed: int,
                  physics_hz: int = PHYSICS_HZ, ik_every: int = 1) -> SkillRow:
    """Time ``episodes`` episodes of ``skill`` after one warm-up, then its floor and memory."""
    meter = Meter()
    env = SkillEnv(skill, physics_hz=physics_hz, control=ControlConfig(ik_every=ik_every))
    # The floor's own world: each episode's scene is rebuilt there right after the
    # episode, so the two are timed seconds apart, whatever else the machine runs.
    floor_env = SkillEnv(skill, physics_hz=physics_hz)
    samples = FloorSamples()
    rows = []
    try:
        with instrumented(meter):
            run_episode(env, meter, seed + episodes)  # warm-up: mesh loading, first grounding
        time_floor(floor_env, seed + episodes, FloorSamples())
        for k in range(episodes):
            with instrumented(meter):
                rows.append(run_episode(env, meter, seed + k))
            time_floor(floor_env, seed + k, samples)
        tracemalloc.start()
        run_episode(env, meter, seed + episodes + 1)
        heap_peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    finally:
        env.close()
        floor_env.close()
    return SkillRow(skill, rows, samples.floor(), _max_rss_mib(), heap_peak / 2**20)


def profile_episodes(seed: int, top: int) -> str:
    """Return the ``cProfile`` top (by own time and by cumulative time) of one episode per skill."""
    profile = cProfile.Profile()
    for skill in SKILLS:
        env = SkillEnv(skill)
        try:
            env.reset(seed=seed + 1)  # warm-up outside the profile
            profile.enable()
            env.reset(seed=seed)
            assert env.task is not None
            env.execute(env.scripted_action())
            profile.disable()
        finally:
            env.close()
    out = io.StringIO()
    stats = pstats.Stats(profile, stream=out)
    stats.sort_stats("tottime").print_stats(top)
    stats.sort_stats("cumulative").print_stats(top)
    return out.getvalue()


# -- round trip ---------------------------------------------------------------------------------


@dataclass
class RoundTrip:
    """Generate -> perceive -> compare over a set of feasible graphs (times in seconds)."""

    source: str
    generate: list[float]
    compare: list[float]
    failures: list[str]
    max_rss_mib: float = 0.0

    @property
    def count(self) -> int:
        return len(self.generate)

    @property
    def rate(self) -> float:
        return 1.0 - len(self.failures) / self.count


def _round_trip_module() -> ModuleType:
    """Load ``tests/test_generate_perceive.py`` for its random feasible graph generator."""
    spec = importlib.util.spec_from_file_location("_round_trip_tests", ROUND_TRIP_TESTS)
    if spec is None or spec.loader is None:
        raise FileNotFoundError(f"{ROUND_TRIP_TESTS}: cannot load the round-trip generator")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def round_trip(world: World, graphs: Sequence[SceneGraph], rng: np.random.Generator,
               source: str) -> RoundTrip:
    """Generate every graph with ``rng``, perceive it and compare it with the request."""
    result = RoundTrip(source, [], [], [])
    for index, graph in enumerate(graphs):
        start = time.perf_counter()
        try:
            generate_scene(world, graph, rng)
        except InfeasibleScene as error:
            result.generate.append(time.perf_counter() - start)
            result.compare.append(0.0)
            result.failures.append(f"graph {index}: {error}")
            continue
        result.generate.append(time.perf_counter() - start)
        start = time.perf_counter()
        problems = scene_mismatches(graph, perceive(world))
        result.compare.append(time.perf_counter() - start)
        if problems:
            result.failures.append(f"graph {index}: " + "; ".join(problems))
    result.max_rss_mib = _max_rss_mib()
    return result


def test_graphs(count: int) -> tuple[list[SceneGraph], np.random.Generator]:
    """Return ``count`` graphs of ``random_feasible_graph`` and the generator to build them."""
    draw = _round_trip_module().random_feasible_graph
    rng = np.random.default_rng(ROUND_TRIP_SEED)
    graphs: list[SceneGraph] = []
    while len(graphs) < count:
        graph = draw(rng)
        if graph is not None:
            graphs.append(graph)
    return graphs, rng


def task_graphs(count: int, seed: int) -> list[SceneGraph]:
    """Return the scenes of ``count`` feasible tasks, the skills taking turns."""
    rng = np.random.default_rng(seed)
    return [sample_task(SKILLS[k % len(SKILLS)], rng).scene for k in range(count)]


# -- report -------------------------------------------------------------------------------------


def _max_rss_mib() -> float:
    # Linux reports ru_maxrss in KiB, macOS in bytes.
    scale = 1 if sys.platform == "darwin" else 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale / 2**20


def _ms(seconds: float) -> str:
    value = seconds * 1000.0
    if value >= 100:
        return f"{value:.0f}"
    return f"{value:.1f}" if value >= 10 else f"{value:.2f}"


def _share(part: float, whole: float) -> str:
    return f"{part / whole:.0%}" if whole > 0 else "–"


def _table(header: Sequence[str], rows: Iterator[Sequence[str]] | Sequence[Sequence[str]]
           ) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "?"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _targets(rows: Sequence[SkillRow], trips: Sequence[RoundTrip]) -> list[str]:
    def marks(check: Callable[[SkillRow], bool]) -> str:
        failed = [row.skill for row in rows if not check(row)]
        text = f"{len(rows) - len(failed)}/{len(rows)} pass"
        return text + (f"; **missed by** {', '.join(f'`{s}`' for s in failed)}" if failed
                       else "")

    trip_text = "; ".join(
        f"{t.source}: {t.rate:.1%} of {t.count} ({PASS if t.rate >= ROUND_TRIP_TARGET else FAIL})"
        for t in trips) or "not measured"
    worst_rate = min((row.rate for row in rows), default=0.0)
    worst_factor = max((row.mean("wall") / row.floor_time for row in rows), default=0.0)
    worst_own = max((row.mean("wall") / row.own_physics_time for row in rows), default=0.0)
    return _table(["Target", "Result"], [
        [f"at least {EPISODE_RATE_TARGET:g} episodes per second per core, every skill",
         marks(lambda r: r.rate >= EPISODE_RATE_TARGET) + f" (slowest {worst_rate:.2f}/s)"],
        [f"an episode within {FLOOR_FACTOR_TARGET:g}x of its physical floor, every skill",
         marks(lambda r: r.mean("wall") <= FLOOR_FACTOR_TARGET * r.floor_time)
         + f" (worst {worst_factor:.2f}x)"],
        ["(the same, against the episode's own physics; see *Own physics*)",
         marks(lambda r: r.mean("wall") <= FLOOR_FACTOR_TARGET * r.own_physics_time)
         + f" (worst {worst_own:.2f}x)"],
        [f"round trip holds on at least {ROUND_TRIP_TARGET:.0%} of feasible graphs", trip_text],
    ])


def format_report(command: str, rows: Sequence[SkillRow], trips: Sequence[RoundTrip],
                  load_average: tuple[float, float, float] | None, seconds: float,
                  physics_hz: int = PHYSICS_HZ, ik_every: int = 1) -> str:
    """Return the Markdown section, markers included."""
    lines = _report_header(command, rows, trips, load_average, seconds, physics_hz, ik_every)
    lines += _episode_section(rows)
    lines += _phase_section(rows)
    lines += _round_trip_section(trips)
    lines += _memory_section(rows, trips)
    return "\n".join(lines) + "\n"


def _report_header(command: str, rows: Sequence[SkillRow], trips: Sequence[RoundTrip],
                   load_average: tuple[float, float, float] | None, seconds: float,
                   physics_hz: int, ik_every: int) -> list[str]:
    """Return the section's opening: the command, the machine, the method and the targets."""
    now = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    load = "" if load_average is None else (
        f"; load average (1 min) {load_average[0]:.2f} at start, "
        f"{os.getloadavg()[0]:.2f} at the end")
    episodes = rows[0].episodes if rows else []
    lines = [
        START_MARKER,
        "## Simulation: skill episodes against the physical floor",
        "",
        f"Produced by `{command}` on {now} in {seconds:.0f} s.",
        "",
        f"Machine: {platform.platform()}, {os.cpu_count()} CPUs ({_cpu_model()}), "
        f"Python {platform.python_version()}{load}; one process, so one core (PyBullet DIRECT "
        f"steps and renders on the calling thread). atr-tamp {_version('atr-tamp')}, "
        f"pybullet {_version('pybullet')}, numpy {np.__version__}. Physics at {physics_hz} Hz"
        + (" (the default)." if physics_hz == PHYSICS_HZ else
           f" (`--physics-hz`; the default, at which every other figure here was measured, "
           f"is {PHYSICS_HZ} Hz).")
        + (" Inverse kinematics solved every control tick (the default)." if ik_every == 1
           else f" Inverse kinematics solved every {ik_every} control ticks (`--ik-every`; "
                "the default solves it every tick)."),
        "",
        f"An *episode* is `SkillEnv.reset` (a task drawn by `sample_task`, its scene generated, "
        "the observation perceived and rendered) plus one `SkillEnv.execute` with the "
        "scripted policy's action (the primitive, the success check with its settling): the "
        "episode training, its evaluations and `atr-eval` run; the scripted policy's own "
        "call is not timed. "
        f"{len(episodes)} seeded episodes per skill after one warm-up episode; times are means "
        "per episode and rates are episodes over total time, wall clock (CPU time beside it). "
        "*Physics* is the time inside `World.step` (`pybullet.stepSimulation`), *render* the "
        "time inside `Camera.render` (`getCameraImage` with TinyRenderer at 128 x 128, then "
        "the back-projection); the benchmark wraps both, and the phases, while it runs. The "
        "*floor* is measured beside the episodes: right after each one, its scene is "
        "rebuilt in a second world of the same skill (arm holding its home pose) and "
        f"{FLOOR_STEPS} raw `stepSimulation` calls and {FLOOR_RENDERS} `getCameraImage` "
        "calls are timed there (the rate over all of them, the render time's median); an "
        "episode's floor is "
        "*steps per episode / raw steps per second + renders per episode x render time*. "
        "*Own physics* is the episode's time inside `stepSimulation` plus its renders at "
        "the floor's render time: the physics this episode needed, contacts included.",
        "",
        "### Targets",
        "",
        *_targets(rows, trips),
        "",
        "### Episodes",
        "",
    ]
    return lines


def _episode_section(rows: Sequence[SkillRow]) -> list[str]:
    """Return the table of each skill's episode rate, floor and targets, and its legend."""
    lines: list[str] = []
    lines += _table(
        ["Skill", "Episodes/s (wall)", "Episodes/s (CPU)", "Episode", "Scripted success",
         "Task draws", "Steps / episode", "Renders / episode", "Raw steps/s", "Render",
         "Floor", "Episode / floor", "Own physics", "Episode / own physics",
         f">= {EPISODE_RATE_TARGET:g}/s",
         f"<= {FLOOR_FACTOR_TARGET:g}x floor"],
        ([row.skill, f"{row.rate:.2f}", f"{row.cpu_rate:.2f}", _ms(row.mean("wall")),
          f"{sum(e.success for e in row.episodes)}/{len(row.episodes)}",
          f"{row.mean('draws'):.2f}", f"{row.mean('steps'):.0f}", f"{row.mean('renders'):g}",
          f"{row.floor.steps_per_second:.0f}", _ms(row.floor.render), _ms(row.floor_time),
          f"{row.mean('wall') / row.floor_time:.2f}x", _ms(row.own_physics_time),
          f"{row.mean('wall') / row.own_physics_time:.2f}x",
          PASS if row.rate >= EPISODE_RATE_TARGET else FAIL,
          PASS if row.mean("wall") <= FLOOR_FACTOR_TARGET * row.floor_time else FAIL]
         for row in rows))
    lines += [
        "",
        "Times in milliseconds. *Episode* is the mean wall time; *Render* the floor's "
        "`getCameraImage` alone.",
        "",
    ]
    return lines


def _phase_section(rows: Sequence[SkillRow]) -> list[str]:
    """Return the table of where an episode's time goes, by phase, and its legend."""
    lines = [
        "### Where an episode's time goes",
        "",
        "Mean milliseconds per episode by phase, and in brackets the part of it spent in "
        "physics (P) and rendering (R); the rest of a phase is Python and PyBullet queries: "
        "inverse kinematics and motor commands in the primitive, pose sampling and "
        "perception in generation, perception and the task vector in observation (once "
        "per episode, in `reset`), perception in the success check. "
        "*Sample* is `sample_task` (symbolic: grounding the domain, `check_realisable`).",
        "",
    ]
    split_rows = []
    for row in rows:
        cells = [row.skill]
        for phase in PHASES:
            wall = row.phase_mean("phases", phase)
            physics, render = row.phase_mean("physics", phase), row.phase_mean("render", phase)
            detail = [f"P {_ms(physics)}"] if physics > 0.0005 else []
            detail += [f"R {_ms(render)}"] if render > 0.0005 else []
            cells.append(_ms(wall) + (f" ({', '.join(detail)})" if detail else ""))
        wall = row.mean("wall")
        physics, render = row.phase_mean("physics"), row.phase_mean("render")
        control = row.phase_mean("phases", "primitive") - row.phase_mean("physics", "primitive")
        rest = wall - physics - render - control
        cells += [_ms(wall), f"{_share(physics, wall)} / {_share(render, wall)} / "
                  f"{_share(control, wall)} / {_share(rest, wall)}",
                  _ms(physics / max(row.mean("steps"), 1.0)),
                  _ms(1.0 / row.floor.steps_per_second)]
        split_rows.append(cells)
    lines += _table(["Skill", "Sample", "Generate", "Observe", "Primitive",
                     "Success check", "Other", "Episode",
                     "Physics / render / control / rest", "Physics per step",
                     "Raw step (floor)"], split_rows)
    lines += [
        "",
        "*Other* is `reset`'s and `execute`'s own work (seeding, removing the last scene's "
        "bodies). *Control* is the primitive's time outside physics. *Physics per step* is "
        "the in-episode cost of a step (arm moving, contacts), *Raw step* the floor's.",
        "",
    ]
    return lines


def _round_trip_section(trips: Sequence[RoundTrip]) -> list[str]:
    """Return the table of the generate-perceive round trips, and its legend."""
    lines = ["### Round trip: generate, perceive, compare", ""]
    lines += _table(
        ["Graphs", "Count", "Round trip holds", "Generate mean", "Generate median",
         "Generate p99", "Generate max", "Perceive + compare mean", "Failures"],
        ([trip.source, str(trip.count), f"{trip.rate:.1%}",
          _ms(statistics.fmean(trip.generate)), _ms(statistics.median(trip.generate)),
          _ms(float(np.percentile(trip.generate, 99))), _ms(max(trip.generate)),
          _ms(statistics.fmean(trip.compare)),
          "; ".join(trip.failures[:3]) + (" ..." if len(trip.failures) > 3 else "")
          if trip.failures else "none"] for trip in trips))
    lines += [
        "",
        "Times in milliseconds; *generate* is `generate_scene` (placement, perception, "
        "settling; failed graphs included, with all their attempts). *random feasible* are "
        f"the graphs of `tests/test_generate_perceive.py::random_feasible_graph` under seed "
        f"{ROUND_TRIP_SEED}, drawn and built exactly as "
        "`test_random_feasible_graphs_round_trip_at_scale` does (one to five objects: rack, "
        "container, hook, products; stacks, under, nextto, workspace facts); *task prior* "
        "are the scenes of `atr_tamp.sim.tasks.sample_task`, the four skills taking turns.",
        "",
    ]
    return lines


def _memory_section(rows: Sequence[SkillRow], trips: Sequence[RoundTrip]) -> list[str]:
    """Return the table of peak memory after each part of the run, and its legend."""
    lines = ["### Memory", ""]
    memory = [[f"after {row.skill}", f"{row.max_rss_mib:.0f}", f"{row.heap_peak_mib:.1f}"]
              for row in rows]
    memory += [[f"after round trip ({trip.source})", f"{trip.max_rss_mib:.0f}", "–"]
               for trip in trips]
    lines += _table(["Point in the run", "Peak RSS so far (MiB)",
                     "Python heap peak of one episode (MiB)"], memory)
    lines += [
        "",
        "Peak RSS is `resource.getrusage(RUSAGE_SELF).ru_maxrss`, the whole process "
        "(interpreter, numpy, PyBullet's worlds and meshes; each skill's world is closed "
        "before the next); the heap peak is `tracemalloc`'s over one extra, untimed episode "
        "and sees Python allocations only.",
        "",
        END_MARKER,
    ]
    return lines


# -- command line -------------------------------------------------------------------------------


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description="Benchmark skill episodes against the physics and render floor and the "
                    "generate-perceive round trip; print the tables and write them into a "
                    "Markdown file.")
    parser.add_argument("--quick", action="store_true",
                        help="smoke test: 3 episodes per skill and 20 graphs per round trip")
    parser.add_argument("--episodes", type=int, default=None, metavar="N",
                        help="timed episodes per skill (default 30, 3 with --quick)")
    parser.add_argument("--graphs", type=int, default=None, metavar="N",
                        help="graphs per round-trip set (default 500, 20 with --quick)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the episodes and the task-prior graphs (default 0)")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md",
                        help="Markdown file whose simulation section is written "
                             "(default: docs/benchmarks.md)")
    parser.add_argument("--physics-hz", type=int, default=PHYSICS_HZ, metavar="HZ",
                        help=f"physics rate of every world (default {PHYSICS_HZ})")
    parser.add_argument("--ik-every", type=int, default=1, metavar="N",
                        help="control ticks per inverse-kinematics solve in the episodes "
                             "(ControlConfig.ik_every; default 1)")
    parser.add_argument("--profile", type=int, default=0, metavar="TOP",
                        help="also print the cProfile top TOP functions of one episode per "
                             "skill (not written to --out)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; return 1 when the round trip misses its target, else 0."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)
    if args.episodes is None:
        args.episodes = 3 if args.quick else 30
    if args.graphs is None:
        args.graphs = 20 if args.quick else 500
    if min(args.episodes, args.graphs, args.physics_hz, args.ik_every) < 1:
        _parser().error("--episodes, --graphs, --physics-hz and --ik-every must be at least 1")
    load_average = os.getloadavg() if hasattr(os, "getloadavg") else None
    command = shlex.join(["python", "benchmarks/sim.py", *argv])
    began = time.perf_counter()

    rows = []
    for skill in SKILLS:
        row = measure_skill(skill, args.episodes, args.seed + 1000 * SKILLS.index(skill),
                            args.physics_hz, args.ik_every)
        rows.append(row)
        _progress(f"{skill}: {row.rate:.2f} episodes/s, {_ms(row.mean('wall'))} ms per "
                  f"episode, {row.mean('steps'):.0f} steps, floor {_ms(row.floor_time)} ms "
                  f"({row.mean('wall') / row.floor_time:.2f}x)")

    trips = []
    with World(seed=0, physics_hz=args.physics_hz) as world:
        graphs, rng = test_graphs(args.graphs)
        trips.append(round_trip(world, graphs, rng, "random feasible"))
        _progress(f"round trip, random feasible graphs: {trips[-1].rate:.1%}")
        rng = np.random.default_rng(args.seed)
        trips.append(round_trip(world, task_graphs(args.graphs, args.seed), rng, "task prior"))
        _progress(f"round trip, task-prior graphs: {trips[-1].rate:.1%}")

    section = format_report(command, rows, trips, load_average, time.perf_counter() - began,
                            args.physics_hz, args.ik_every)
    print(section)
    write_section(args.out, section, START_MARKER, END_MARKER)
    _progress(f"wrote the simulation benchmark section of {args.out}")
    if args.profile:
        print(profile_episodes(args.seed + 99, args.profile))
    missed = [trip.source for trip in trips if trip.rate < ROUND_TRIP_TARGET]
    if missed:
        _progress("ROUND TRIP BELOW TARGET: " + ", ".join(missed))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
