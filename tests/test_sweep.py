"""atr-sweep: grids of atr-train runs on Ray, bit for bit atr-train's, retried and resumed."""

import importlib.util
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from atr_tamp.runlock import LOCK_FILE, RunLocked
from atr_tamp.sweep import SWEEP_FILE, TrialJob, plan_sweep, run_differences, run_trial
from atr_tamp.sweep_cli import sweep_main
from atr_tamp.train import RUN_FILES, TrainConfig, train
from atr_tamp.train_cli import train_main

pytestmark = pytest.mark.usefixtures("torch_single_thread")
needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                               reason="Ray is not installed (pip install -e '.[ray]'; the "
                                      "test extra has it, so CI runs these)")
needs_tensorboard = pytest.mark.skipif(
    importlib.util.find_spec("tensorboard") is None,
    reason="TensorBoard is not installed (the test extra has it, so CI runs these)")
REPO = Path(__file__).resolve().parents[1]
TINY = ["--eval-episodes", "1", "--eval-sampled-episodes", "1", "--points-per-object", "16",
        "--set", "sampler_batch=8", "--set", "audit_auc_draws=12"]


def _grid(out, *extra, seeds=("0", "1"), iterations="6", every="3"):
    return ["--skills", "place-onto", "--samplers", "atr", "--seeds", *seeds,
            "--iterations", iterations, "--eval-every", every, *TINY, "--out", str(out),
            *extra]


def _last_json(text):
    return json.loads(text.strip().splitlines()[-1])


@pytest.mark.parametrize(("arguments", "message"), [
    (["--skills", "no-such-skill"], "unknown skill 'no-such-skill'"),
    (["--samplers", "no-such-sampler"], "unknown sampler 'no-such-sampler'"),
    (["--seeds", "0", "0"], "--seeds: 0 given more than once"),
    (["--config", "no-such.yaml"], "no-such.yaml"),
    (["--set", "no_such_field=1"], "unknown field 'no_such_field'"),
])
def test_bad_input_exits_2_naming_the_flag(tmp_path, capsys, arguments, message):
    base = ["--skills", "place-onto", "--iterations", "4", "--out", str(tmp_path / "sweep")]
    assert sweep_main(base + arguments) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "sweep").exists()


def test_bad_folders_exit_2_naming_the_folder(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert sweep_main(_grid(tmp_path / "file")) == 2
    assert "--out" in capsys.readouterr().err
    trial = tmp_path / "sweep" / "place-onto" / "atr" / "seed1"
    trial.mkdir(parents=True)
    TrainConfig(skill="place-onto", learning_rate=1e-2).write_yaml(trial / "config.yaml")
    assert sweep_main(_grid(tmp_path / "sweep")) == 2
    err = capsys.readouterr().err
    assert str(trial) in err and "--resume" in err and "--overwrite" in err
    assert sweep_main(_grid(tmp_path / "sweep", "--resume")) == 2
    assert "trained with other learning_rate" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        sweep_main(_grid(tmp_path / "sweep", "--resume", "--overwrite"))
    assert exit_.value.code == 2


def test_without_ray_the_sweep_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    assert sweep_main(_grid(tmp_path / "sweep")) == 2
    assert "pip install 'atr-tamp[ray]'" in capsys.readouterr().err


@needs_ray
@pytest.mark.parametrize("address", ["127.0.0.1:1", "no-port"])
def test_a_cluster_that_does_not_answer_exits_2_naming_the_address(tmp_path, capsys, address):
    assert sweep_main(_grid(tmp_path / "sweep", "--address", address)) == 2
    assert f"--address {address}:" in capsys.readouterr().err


def _scalars(folder):
    """Return ``{tag: [(step, value), ...]}`` of the TensorBoard events in ``folder``."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(folder))
    events.Reload()
    return {tag: [(e.step, round(e.value, 6)) for e in events.Scalars(tag)]
            for tag in events.Tags()["scalars"]}


def _write_curve(folder, rows):
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["iteration,problem_success,value_auc"] + [",".join(row) for row in rows]
    (folder / "learning_curve.csv").write_text("\n".join(lines) + "\n")


@needs_tensorboard
def test_the_tensorboard_mirror_writes_every_curve_row_once(tmp_path):
    from atr_tamp.sweep_report import read_curve
    from atr_tamp.sweep_tensorboard import TensorBoardMirror

    run = tmp_path / "place-onto" / "atr" / "seed0"
    _write_curve(run, [("0", "0.25", ""), ("3", "0.5", "0.75")])
    mirror = TensorBoardMirror(tmp_path)
    assert mirror.sync("place-onto/atr/seed0", read_curve(run)) == 2
    assert mirror.sync("place-onto/atr/seed0", read_curve(run)) == 0  # nothing new
    _write_curve(run, [("0", "0.25", ""), ("3", "0.5", "0.75"), ("6", "1.0", "0.5")])
    assert mirror.sync("place-onto/atr/seed0", read_curve(run)) == 1
    mirror.close()
    events = tmp_path / "tensorboard" / "place-onto" / "atr" / "seed0"
    assert _scalars(events) == {"problem_success": [(0, 0.25), (3, 0.5), (6, 1.0)],
                                "value_auc": [(3, 0.75), (6, 0.5)]}  # blank cells left out
    # A new sweep rebuilds the view from the curves: each row once, whatever ran before.
    mirror = TensorBoardMirror(tmp_path)
    mirror.sync("place-onto/atr/seed0", read_curve(run))
    mirror.close()
    assert len(list(events.iterdir())) == 1
    assert _scalars(events)["problem_success"] == [(0, 0.25), (3, 0.5), (6, 1.0)]


def test_without_tensorboard_the_sweep_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)
    assert sweep_main(_grid(tmp_path / "sweep", "--tensorboard")) == 2
    assert "pip install 'atr-tamp[tensorboard]'" in capsys.readouterr().err
    assert not (tmp_path / "sweep").exists()


def test_only_the_sweep_imports_ray_and_only_when_it_runs():
    importers = [path.name for path in (REPO / "atr_tamp").rglob("*.py")
                 if any(line.strip().startswith(("import ray", "from ray"))
                        for line in path.read_text().splitlines())]
    assert importers == ["sweep.py"]
    code = "import sys, atr_tamp.sweep_cli, atr_tamp.sweep; print('ray' in sys.modules)"
    shown = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, cwd=REPO)
    assert shown.stdout.strip() == "False"


def _job(config, folder, root, **changes):
    """The job the driver would send, for a sweep folder ``root`` already marked."""
    (root / SWEEP_FILE).write_text(json.dumps({"token": "t"}))
    return TrialJob(config.to_dict(), str(folder), os.getcwd(), str(root / SWEEP_FILE), "t",
                    str(root / "trial.log"), 2, **changes)


def test_a_retried_trial_takes_over_its_dead_attempts_lock_and_resumes(tmp_path):
    config = TrainConfig(skill="place-onto", iterations=6, eval_every=3, eval_episodes=1,
                         eval_sampled_episodes=1, points_per_object=16, sampler_batch=8,
                         log_every=0, seed=2)
    train(config, tmp_path / "whole")
    folder = tmp_path / "sweep" / "run"
    train(TrainConfig.from_dict({**config.to_dict(), "iterations": 3}), folder)
    # The dead attempt ran on another node: its lock cannot be checked from here.
    dead = {"host": "node-that-died", "pid": 4242, "started": "2026-12-23T10:00:00+0000"}
    (folder / LOCK_FILE).write_text(json.dumps(dead))
    (folder / ".policy.pt.x1y2z3.tmp").write_bytes(b"half a policy")  # killed mid-write
    with pytest.raises(RunLocked, match="node-that-died"):
        run_trial(_job(config, folder, tmp_path / "sweep"))
    summary = run_trial(_job(config, folder, tmp_path / "sweep", stale_lock=dead))
    assert summary["resumed"] and summary["host"] == socket.gethostname()
    assert run_differences(tmp_path / "whole", folder) == []
    assert "taking over" in (tmp_path / "sweep" / "trial.log").read_text()


def test_a_trial_refuses_a_folder_the_driver_does_not_share(tmp_path):
    config = TrainConfig(skill="place-onto", iterations=1)
    job = _job(config, tmp_path / "run", tmp_path)
    (tmp_path / SWEEP_FILE).write_text(json.dumps({"token": "another sweep's"}))
    with pytest.raises(ValueError, match="every node shares"):
        run_trial(job)
    assert not (tmp_path / "run").exists()


def test_plan_skips_finished_trials_only_with_resume(tmp_path):
    base = TrainConfig(iterations=4, eval_every=2, eval_episodes=1, eval_sampled_episodes=1,
                       points_per_object=16, sampler_batch=8, log_every=0)
    states = plan_sweep(base, ["place-onto"], ["uniform"], [0], tmp_path)
    train(states[0].config, states[0].trial.folder(tmp_path))
    again = plan_sweep(base, ["place-onto"], ["uniform"], [0], tmp_path, resume=True)
    assert [state.status for state in again] == ["done earlier"]
    assert [s.status for s in plan_sweep(base, ["place-onto"], ["uniform"], [0], tmp_path,
                                         overwrite=True)] == ["waiting"]
    longer = TrainConfig.from_dict({**base.to_dict(), "iterations": 6})
    assert [s.status for s in plan_sweep(longer, ["place-onto"], ["uniform"], [0], tmp_path,
                                         resume=True)] == ["waiting"]


@needs_ray
def test_a_sweep_trial_is_atr_train_bit_for_bit_and_resume_skips_it(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert train_main(["--skill", "place-onto", "--sampler", "atr", "--seed", "0",
                       "--iterations", "6", "--eval-every", "3", *TINY,
                       "--out", str(tmp_path / "atr-train")]) == 0
    capsys.readouterr()
    assert sweep_main(_grid(out, "--cpus", "2", "--json", "--tensorboard")) == 0
    captured = capsys.readouterr()
    result = _last_json(captured.out)
    assert [(t["trial"], t["status"], t["attempts"]) for t in result["trials"]] == [
        ("place-onto/atr/seed0", "finished", 1), ("place-onto/atr/seed1", "finished", 1)]
    trial = out / "place-onto" / "atr" / "seed0"
    assert sorted(path.name for path in trial.iterdir()) == sorted(RUN_FILES)
    assert run_differences(tmp_path / "atr-train", trial) == []
    assert run_differences(tmp_path / "atr-train", out / "place-onto" / "atr" / "seed1")
    # Progress: each trial's end with its last evaluation, and the sweep's counts (what
    # it shows while a trial runs depends on when it looks).
    assert "place-onto/atr/seed1: finished (at iteration 6: problems" in captured.err
    assert "[2/2 finished, 0 running, 0 failed]" in captured.err
    report = (out / "report.md").read_text()
    assert "| `place-onto` | atr |" in report and "Sampled: final (mean ± std)" in report
    assert (out / "learning_curves.png").stat().st_size > 0
    if importlib.util.find_spec("tensorboard") is not None:
        scalars = _scalars(out / "tensorboard" / "place-onto" / "atr" / "seed1")
        assert [step for step, _ in scalars["problem_success"]] == [0, 3, 6]

    assert sweep_main(_grid(out, "--resume", "--json")) == 0
    assert {t["status"] for t in _last_json(capsys.readouterr().out)["trials"]} == {
        "done earlier"}

    (trial / "summary.json").unlink()
    (trial / "checkpoint.pt").write_bytes(b"not a checkpoint")
    assert sweep_main(_grid(out, "--resume", "--cpus", "1", "--json")) == 1
    captured = capsys.readouterr()
    assert _last_json(captured.out)["failed"] == ["place-onto/atr/seed0"]
    assert "failed after their retries: place-onto/atr/seed0" in captured.out
    assert "checkpoint.pt" in captured.err  # why, naming the file


def _wait_for(condition, process, what):
    while not condition():
        assert process.poll() is None, f"the sweep ended before {what}"
        time.sleep(0.02)


@needs_ray
def test_a_killed_trial_is_retried_from_its_checkpoint_and_ends_bit_identical(tmp_path):
    out = tmp_path / "sweep"
    trial = out / "place-onto" / "atr" / "seed0"
    command = [sys.executable, "-m", "atr_tamp.sweep_cli",
               *_grid(out, "--cpus", "1", "--json", seeds=("0",), iterations="60",
                      every="5")]
    sweep = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=REPO)
    try:
        _wait_for(lambda: (trial / "checkpoint.pt").is_file(), sweep, "a checkpoint")
        worker = json.loads((trial / LOCK_FILE).read_text())["pid"]
        os.kill(worker, signal.SIGKILL)  # the trial's own process, mid-run
        stdout, stderr = sweep.communicate(timeout=600)
    finally:
        sweep.kill()
    assert sweep.returncode == 0, stderr
    [state] = _last_json(stdout)["trials"]
    assert (state["status"], state["attempts"]) == ("finished", 2)
    assert "attempt 1 lost (WorkerCrashedError" in stderr
    assert "attempt 2 on" in (out / "sweep_logs" / "place-onto.atr.seed0.log").read_text()
    config = TrainConfig.from_yaml(trial / "config.yaml")
    train(config, tmp_path / "uninterrupted", progress=lambda line: None)
    assert run_differences(tmp_path / "uninterrupted", trial) == []


@needs_ray
def test_an_interrupted_sweep_resumes_and_ends_as_an_uninterrupted_one(tmp_path):
    out = tmp_path / "sweep"
    trial = out / "place-onto" / "atr" / "seed0"
    grid = _grid(out, "--cpus", "1", "--json", seeds=("0",), iterations="30", every="5")
    sweep = subprocess.Popen([sys.executable, "-m", "atr_tamp.sweep_cli", *grid],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             cwd=REPO)
    try:
        _wait_for(lambda: (trial / "checkpoint.pt").is_file(), sweep, "a checkpoint")
        sweep.send_signal(signal.SIGINT)  # Ctrl-C
        _, stderr = sweep.communicate(timeout=120)
    finally:
        sweep.kill()
    assert sweep.returncode == 130, stderr
    assert json.loads((out / SWEEP_FILE).read_text())["trials"][0]["status"] == "interrupted"
    resumed = subprocess.run([sys.executable, "-m", "atr_tamp.sweep_cli", *grid, "--resume"],
                             capture_output=True, text=True, cwd=REPO, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    [state] = _last_json(resumed.stdout)["trials"]
    assert (state["status"], state["resumed"]) == ("finished", True)
    train(TrainConfig.from_yaml(trial / "config.yaml"), tmp_path / "uninterrupted",
          progress=lambda line: None)
    assert run_differences(tmp_path / "uninterrupted", trial) == []


def _free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _uses(entry, text):
    """Whether process ``entry`` (a /proc folder) names ``text`` or holds a file under it."""
    if text.encode() in (entry / "cmdline").read_bytes():
        return True
    return any(text in os.readlink(fd) for fd in (entry / "fd").iterdir())


def _kill_processes_using(text):
    """SIGKILL every process that names ``text`` or holds a file under it (Linux /proc).

    Every process of a Ray node started with ``--temp-dir`` logs into that folder, those
    whose command line does not name it (the client server, the agents) included.
    """
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and int(entry.name) != os.getpid() and _uses(entry, text):
                os.kill(int(entry.name), signal.SIGKILL)
        except (OSError, ProcessLookupError):
            continue


@needs_ray
@pytest.mark.skipif(importlib.util.find_spec("grpc") is None,
                    reason="Ray Client needs ray[client] (the test extra has it)")
def test_a_sweep_joins_a_cluster_through_ray_client(tmp_path):
    temp = tempfile.mkdtemp(prefix="atr-ray-", dir="/tmp")  # short: Ray's socket paths
    client = _free_port()
    head = [str(Path(sys.executable).with_name("ray")), "start", "--head", "--num-cpus", "1",
            "--port", str(_free_port()), "--ray-client-server-port", str(client),
            # A port of its own: left to Ray, the client server was sometimes told port 0
            # and could not start the server a client connects to.
            "--runtime-env-agent-port", str(_free_port()),
            "--temp-dir", temp, "--include-dashboard", "false", "--disable-usage-stats"]
    try:
        # Every Ray process of this head, the client's own server included, keeps its
        # files under temp, away from the local Rays of the tests before it. The proxy
        # gives the client's own server 30 s to answer by default, which a loaded
        # two-core machine overran ("Initialization failure from server").
        env = {**os.environ, "RAY_TMPDIR": temp, "RAY_CLIENT_SERVER_CHECK_CHANNEL_TIMEOUT_S": "180"}
        subprocess.run(head, check=True, capture_output=True, timeout=180, env=env)
        out = tmp_path / "sweep"
        sweep = subprocess.run(
            [sys.executable, "-m", "atr_tamp.sweep_cli",
             *_grid(out, "--address", f"ray://127.0.0.1:{client}", "--json", seeds=("0",))],
            capture_output=True, text=True, cwd=REPO, timeout=600, env=env)
        logs = "".join(f"\n== {path.name}\n{path.read_text()[-2000:]}" for path in
                       sorted(Path(temp).glob("session_latest/logs/ray_client_server*")))
    finally:
        _kill_processes_using(temp)
        shutil.rmtree(temp, ignore_errors=True)
    assert sweep.returncode == 0, sweep.stderr + logs
    [state] = _last_json(sweep.stdout)["trials"]
    assert (state["trial"], state["status"]) == ("place-onto/atr/seed0", "finished")
    assert train_main(["--skill", "place-onto", "--sampler", "atr", "--seed", "0",
                       "--iterations", "6", "--eval-every", "3", *TINY,
                       "--out", str(tmp_path / "atr-train")]) == 0
    assert run_differences(tmp_path / "atr-train", out / "place-onto" / "atr" / "seed0") == []
