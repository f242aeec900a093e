"""atr-sweep against atr-train one at a time, and on a two-node Ray cluster that loses a node.

    python benchmarks/sweep.py [--skills place-onto pull-with] [--sampler atr] [--seeds 0 1]
        [--iterations 150] [--eval-every 50] [--eval-episodes 5] [--work DIR]
        [--out docs/benchmarks.md] [--no-cluster]

Three runs of the same grid (skills x one sampler x seeds, ``collect_workers: 0``), each
into its own folder under ``--work``:

1. *serial*: every trial by ``atr-train`` (``python -m atr_tamp.train_cli``), one after
   the other;
2. *sweep*: one ``atr-sweep`` on a local Ray with two CPUs, so two trials at a time;
3. *cluster*: a two-node Ray cluster emulated on this machine (``ray start --head
   --num-cpus 1`` and a second ``ray start --address ... --num-cpus 1``), one
   ``atr-sweep --address`` on it, and the second node killed (its raylet and every process
   under it, SIGKILL) once a trial on it has written a checkpoint.

It reports the wall-clock time of each, the speed-up of the sweep over the serial runs
(from this one sitting), whether every trial of runs 2 and 3 equals its ``atr-train``
run bit for bit (``atr_tamp.sweep.run_differences``), the load average around each run
(other work on the machine slows the concurrent runs most), and the cost model of the
paper's protocol on N nodes from the measured rates; then writes the section between
``<!-- sweep-benchmark:start -->`` and ``<!-- sweep-benchmark:end -->`` of ``--out``.
The Ray processes it starts are stopped by process id at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from _markdown import write_section

from atr_tamp.sweep import Trial, run_differences
from atr_tamp.sweep_report import markdown_table

REPO = Path(__file__).resolve().parents[1]
MARKERS = ("<!-- sweep-benchmark:start -->", "<!-- sweep-benchmark:end -->")
#: The paper's protocol: skills x samplers x seeds, and iterations per run.
PROTOCOL_TRIALS, PROTOCOL_ITERATIONS = 4 * 6 * 5, 10_000


@dataclass
class Phase:
    """One run of the grid: how long it took and what it left."""

    name: str
    seconds: float = 0.0
    load: tuple[float, float] = (0.0, 0.0)
    """The 1-minute load average when it started and when it ended."""
    exit_code: int = 0
    identical: int = 0
    trials: list[dict] = field(default_factory=list)
    note: str = ""


def grid_flags(args: argparse.Namespace) -> list[str]:
    """Return the flags every trial shares, atr-train's and atr-sweep's alike."""
    return ["--iterations", str(args.iterations), "--eval-every", str(args.eval_every),
            "--eval-episodes", str(args.eval_episodes),
            "--eval-sampled-episodes", str(args.eval_episodes), "--collect-workers", "0"]


def trials(args: argparse.Namespace) -> list[Trial]:
    """Return the grid's trials."""
    return [Trial(skill, args.sampler, seed) for skill in args.skills for seed in args.seeds]


def sweep_command(args: argparse.Namespace, out: Path, *extra: str) -> list[str]:
    """Return the ``atr-sweep`` command line of the grid into ``out``."""
    return [sys.executable, "-m", "atr_tamp.sweep_cli", "--skills", *args.skills,
            "--samplers", args.sampler, "--seeds", *map(str, args.seeds), *grid_flags(args),
            "--out", str(out), "--json", *extra]


def run_serial(args: argparse.Namespace) -> Phase:
    """Run every trial by atr-train, one after the other."""
    phase, root = Phase("serial"), args.work / "serial"
    start, load = time.perf_counter(), os.getloadavg()[0]
    for trial in trials(args):
        command = [sys.executable, "-m", "atr_tamp.train_cli", "--skill", trial.skill,
                   "--sampler", trial.sampler, "--seed", str(trial.seed), *grid_flags(args),
                   "--out", str(trial.folder(root))]
        # Not --quiet: it writes log_every 0 into config.yaml, and the sweep's trials keep
        # the default (their progress goes to their logs).
        code = subprocess.call(command, cwd=REPO, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        phase.exit_code = phase.exit_code or code
    phase.seconds, phase.load = time.perf_counter() - start, (load, os.getloadavg()[0])
    return phase


def finish(phase: Phase, args: argparse.Namespace, root: Path, stdout: str) -> Phase:
    """Record a sweep's trials and count those equal to their atr-train run."""
    lines = stdout.strip().splitlines()
    phase.trials = json.loads(lines[-1])["trials"] if lines and lines[-1].startswith("{") else []
    phase.identical = sum(not run_differences(trial.folder(args.work / "serial"),
                                              trial.folder(root))
                          for trial in trials(args) if (trial.folder(root) / "summary.json")
                          .is_file())
    return phase


def run_local_sweep(args: argparse.Namespace) -> Phase:
    """Run the grid as one atr-sweep on a local Ray of two CPUs."""
    phase, root = Phase("sweep"), args.work / "sweep"
    start, load = time.perf_counter(), os.getloadavg()[0]
    done = subprocess.run(sweep_command(args, root, "--cpus", "2"), cwd=REPO,
                          capture_output=True, text=True)
    phase.seconds, phase.load = time.perf_counter() - start, (load, os.getloadavg()[0])
    phase.exit_code = done.returncode
    return finish(phase, args, root, done.stdout)


# ----------------------------------------------------------------------------- the cluster


def processes() -> dict[int, tuple[int, str]]:
    """Return every process of this machine: pid -> (parent pid, command line)."""
    table = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        table[int(entry.name)] = (int(stat.rsplit(")", 1)[1].split()[1]), command)
    return table


def holding_files_under(folder: str) -> set[int]:
    """Return the processes that hold an open file under ``folder``."""
    found = set()
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and any(os.readlink(fd).startswith(folder)
                                            for fd in (entry / "fd").iterdir()):
                found.add(int(entry.name))
        except OSError:
            continue
    return found


def with_descendants(roots: set[int]) -> set[int]:
    """Return ``roots`` and every process below them."""
    table, found = processes(), set(roots)
    grew = True
    while grew:
        below = {pid for pid, (parent, _) in table.items() if parent in found}
        grew = not below <= found
        found |= below
    return found


def kill(pids: set[int], sig: int = signal.SIGKILL) -> None:
    """Send ``sig`` to each of ``pids`` (processes this script started)."""
    for pid in pids:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass


class Cluster:
    """Two Ray nodes on this machine, one CPU each, in a temporary folder of their own."""

    def __init__(self, port: int = 6390, node_port: int = 6396) -> None:
        self.temp = tempfile.mkdtemp(prefix="atr-ray-", dir="/tmp")
        self.address, self.node_port = f"127.0.0.1:{port}", node_port
        ray = str(Path(sys.executable).with_name("ray"))
        common = ["--num-cpus", "1", "--disable-usage-stats"]
        subprocess.run([ray, "start", "--head", "--port", str(port), "--temp-dir", self.temp,
                        "--include-dashboard", "false", *common], check=True,
                       capture_output=True)
        subprocess.run([ray, "start", "--address", self.address,
                        "--node-manager-port", str(node_port), *common], check=True,
                       capture_output=True)

    def second_raylet(self) -> int:
        """Return the process id of the second node's raylet."""
        return next(pid for pid, (_, command) in processes().items()
                    if "raylet" in command.split(" ")[0] and self.temp in command
                    and f"--node_manager_port={self.node_port}" in command)

    def stop(self) -> None:
        """Stop every process of the cluster: those whose command names its folder, those
        that log into it (the head's client server names neither) and their children."""
        ours = {pid for pid, (_, command) in processes().items() if self.temp in command}
        ours |= holding_files_under(self.temp) - {os.getpid()}
        pids = with_descendants(ours)
        kill(pids, signal.SIGTERM)
        time.sleep(5)
        kill(with_descendants(ours) & pids)
        shutil.rmtree(self.temp, ignore_errors=True)


def kill_second_node(cluster: Cluster, root: Path, grid: Sequence[Trial],
                     sweep: subprocess.Popen) -> str:
    """Wait until a trial on the second node has a checkpoint, then kill that node."""
    raylet = cluster.second_raylet()
    while sweep.poll() is None:
        node = with_descendants({raylet})
        for trial in grid:
            folder = trial.folder(root)
            lock = folder / ".atr-run.lock"
            try:
                pid = json.loads(lock.read_text())["pid"]
            except (OSError, ValueError, KeyError):
                continue
            if pid in node and (folder / "checkpoint.pt").is_file():
                kill(node)
                return f"{trial.name} (process {pid})"
        time.sleep(0.2)
    return "none: the sweep ended first"


def run_cluster_sweep(args: argparse.Namespace) -> Phase:
    """Run the grid on a two-node cluster and kill the second node mid-sweep."""
    phase, root = Phase("cluster"), args.work / "cluster"
    cluster = Cluster()
    try:
        start, load = time.perf_counter(), os.getloadavg()[0]
        sweep = subprocess.Popen(sweep_command(args, root, "--address", cluster.address),
                                 cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True)
        killed = kill_second_node(cluster, root, trials(args), sweep)
        at = time.perf_counter() - start
        stdout, stderr = sweep.communicate()
        phase.seconds, phase.load = time.perf_counter() - start, (load, os.getloadavg()[0])
    finally:
        cluster.stop()
    phase.exit_code = sweep.returncode
    phase.note = f"second node killed at {at:.0f} s, running {killed}"
    (args.work / "cluster_stderr.txt").write_text(stderr)
    return finish(phase, args, root, stdout)


# ----------------------------------------------------------------------------- the report


def checkpoint_bytes(args: argparse.Namespace) -> tuple[float, float]:
    """Return a checkpoint's bytes besides the replay buffer, and per stored transition.

    Both are means over the serial runs' final checkpoints.
    """
    from atr_tamp.checkpoints import load_checkpoint

    fixed, per_row = [], []
    for trial in trials(args):
        path = trial.folder(args.work / "serial") / "checkpoint.pt"
        replay = load_checkpoint(path)["replay"]
        size = sum(value.numel() * value.element_size() if hasattr(value, "numel")
                   else value.nbytes for value in replay.values())
        fixed.append(path.stat().st_size - size)
        per_row.append(size / max(1, len(replay["reward"])))
    return sum(fixed) / len(fixed), sum(per_row) / len(per_row)


def cost_model(serial: Phase, args: argparse.Namespace) -> list[str]:
    """Return the paragraphs of the cost model of the paper's protocol on N nodes."""
    rate = len(trials(args)) * args.iterations / serial.seconds
    trial_hours = PROTOCOL_ITERATIONS / rate / 3600
    fixed, per_iteration = checkpoint_bytes(args)
    # Checkpoints every 1000 iterations, each holding the replay buffer so far (at most
    # one transition an iteration: infeasible tasks store none).
    written = sum(fixed + per_iteration * n
                  for n in range(1000, PROTOCOL_ITERATIONS + 1, 1000)) / 1e9
    rows = []
    for nodes in (1, 4, 15, 30, 60, 120):
        slots = 2 * nodes
        waves = -(-PROTOCOL_TRIALS // slots)
        rows.append([str(nodes), str(slots), str(waves), f"{waves * trial_hours:.1f}",
                     f"{PROTOCOL_TRIALS / waves / slots:.0%}"])
    return [
        f"On paper, from this sitting's serial rate ({rate:.1f} iterations per second for "
        f"one trial on one core, evaluations and process start included) and checkpoint "
        f"size ({fixed / 1e6:.1f} MB, and {per_iteration / 1e3:.1f} kB for each transition "
        f"of the replay buffer it holds): the paper's "
        f"protocol is {PROTOCOL_TRIALS} trials of {PROTOCOL_ITERATIONS:,} iterations, "
        f"{trial_hours:.2f} h each. Trials are independent, so on N two-core nodes "
        "(2N slots) the sweep takes ceil(120 / 2N) waves of one trial time:",
        "",
        *markdown_table(["Nodes", "Slots", "Waves", "Hours", "Slots busy"], rows),
        "",
        "What is serial: each trial, a chain of dependent iterations (one step, one update), "
        f"so {trial_hours:.2f} h is the floor at any N; it stops scaling at 120 slots (60 "
        "nodes), and below that at the wave boundaries (4 waves at 15 nodes, 1 at 60). "
        "The driver's own work is small (a look at the trial folders every 2 s, the report "
        "at the end); each trial adds its worker's start (a few seconds). What grows "
        f"with N: checkpoints hold the replay buffer, so a trial writes about "
        f"{written:.1f} GB over its 10 checkpoints and the protocol {PROTOCOL_TRIALS * written:.0f}"
        f" GB, all onto the shared filesystem: at 60 nodes, within one trial time, "
        f"{PROTOCOL_TRIALS * written * 1e3 / (trial_hours * 3600):.0f} MB/s. A node lost "
        "costs its trials at most `checkpoint_every` iterations each (the default: one "
        "evaluation period) and one more wave where no slot is free.",
    ]


def busy(phases: list[Phase]) -> list[str]:
    """Return a warning when other work loaded the machine before the sitting (or nothing).

    Only the load at the first run's start counts: later readings include the load of
    this benchmark's own trials (two at a time in the sweep).
    """
    before = phases[0].load[0]
    cpus = os.cpu_count() or 1
    if before < cpus / 2:
        return []
    return [f"The machine was busy when this sitting began (1-minute load {before:.1f} on "
            f"{cpus} CPUs, other jobs'), so the speed-ups above are not the sweep's own: "
            "with the cores already taken, two trials at a time share them with that work "
            "and gain little, while the sweep's fixed costs (Ray's start, a fresh worker "
            "process per trial) remain. Rerun it on an otherwise idle machine for the "
            "speed-up.", ""]


def section(phases: list[Phase], args: argparse.Namespace) -> str:
    """Return the Markdown section of the benchmark."""
    serial = phases[0]
    flags = (f"--skills {' '.join(args.skills)} --sampler {args.sampler} --seeds "
             f"{' '.join(map(str, args.seeds))} --iterations {args.iterations} --eval-every "
             f"{args.eval_every} --eval-episodes {args.eval_episodes}")
    count = len(trials(args))
    rows = [[phase.name, f"{phase.seconds:.0f}", f"{serial.seconds / phase.seconds:.2f}",
             str(phase.exit_code),
             "–" if phase is serial else f"{phase.identical}/{count}",
             ", ".join(f"{t['trial']} {t['attempts']}" for t in phase.trials
                       if t["attempts"] > 1) or "–",
             f"{phase.load[0]:.1f} / {phase.load[1]:.1f}", phase.note] for phase in phases]
    lines = [
        MARKERS[0], "## Sweeps: atr-sweep against atr-train, and a cluster that loses a node",
        "", f"Produced by `python benchmarks/sweep.py {flags}` on "
        f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC. Machine: {platform.platform()}, "
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}, host {socket.gethostname()}.",
        "", f"The same {count}-trial grid three times: *serial* by `atr-train`, one trial "
        "after the other; *sweep* by `atr-sweep` on a local Ray with 2 CPUs (two trials at "
        "a time); *cluster* by `atr-sweep --address` on two emulated nodes of one CPU each, "
        "the second killed (raylet and workers, SIGKILL) once a trial on it had written a "
        "checkpoint. *Identical*: trials whose checkpoint, policy, curve, config and summary "
        "equal their serial `atr-train` run bit for bit (wall-clock fields aside). *Load*: "
        "the 1-minute load average at the start and end of each run; with other work on "
        "the machine the speed-up of concurrent trials shrinks, so it is only meaningful "
        "measured on an otherwise idle machine.",
        "", *markdown_table(["Run", "Seconds", "Speed-up over serial", "Exit", "Identical",
                             "Retried (attempts)", "Load", "Note"], rows),
        "", *busy(phases), *cost_model(serial, args), "", MARKERS[1]]
    return "\n".join(lines) + "\n"


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skills", nargs="+", default=["place-onto", "pull-with"])
    parser.add_argument("--sampler", default="atr")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--iterations", type=int, default=150)
    parser.add_argument("--eval-every", type=int, default=50)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--work", type=Path, default=REPO / "runs" / "sweep_benchmark",
                        help="the runs' folders (emptied first)")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    parser.add_argument("--no-cluster", action="store_true",
                        help="skip the two-node cluster")
    args = parser.parse_args(argv)
    if args.eval_every >= args.iterations:
        parser.error("--eval-every must be less than --iterations: the cluster run kills a "
                     "node once a trial has a checkpoint, before it ends")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    shutil.rmtree(args.work, ignore_errors=True)
    phases = [run_serial(args), run_local_sweep(args)]
    if not args.no_cluster:
        phases.append(run_cluster_sweep(args))
    text = section(phases, args)
    print(text)
    write_section(args.out, text, *MARKERS)
    return 0 if all(phase.exit_code == 0 for phase in phases) else 1


if __name__ == "__main__":
    raise SystemExit(main())
