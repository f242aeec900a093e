"""Bad input gets a reason and exit 2; internal errors exit 3; one run per folder."""

import json
import os
import socket
import stat
import subprocess
import sys

import pytest
from conftest import REPO

from atr_tamp.guard import EXIT_INTERNAL, EXIT_INTERRUPTED, run_guarded
from atr_tamp.runlock import LOCK_FILE, RunLock, RunLocked
from atr_tamp.scene_graph import RESERVED_NAMES, SceneGraph, SceneGraphError, to_pddl_problem


def test_an_internal_error_is_one_line_and_exit_3(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("ATR_TAMP_CACHE", str(tmp_path))

    def broken(argv):
        raise ZeroDivisionError("division by zero\nsecond line")

    assert run_guarded("atr-test", broken, []) == EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "atr-test: internal error: ZeroDivisionError: division by zero" in err
    [crash] = (tmp_path / "crashes").glob("atr-test-*.txt")
    assert "Traceback" in crash.read_text() and str(crash) in err
    assert run_guarded("atr-test", broken, ["--debug"]) == EXIT_INTERNAL
    assert "Traceback" in capsys.readouterr().err


def test_ctrl_c_is_exit_130_and_exit_codes_pass_through(capsys):
    def interrupted(argv):
        raise KeyboardInterrupt

    assert run_guarded("atr-test", interrupted, []) == EXIT_INTERRUPTED
    assert "interrupted" in capsys.readouterr().err
    assert run_guarded("atr-test", lambda argv: 2, ["--debug"]) == 2
    seen = []
    run_guarded("atr-test", lambda argv: seen.append(argv) or 0, ["a", "--debug", "b"])
    assert seen == [["a", "b"]]


def test_the_console_scripts_are_guarded():
    import tomllib

    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert all(target.startswith("atr_tamp.guard:") for target in scripts.values())


def test_a_second_run_into_a_locked_folder_is_refused(tmp_path):
    with RunLock(tmp_path / "run") as lock:
        assert (tmp_path / "run" / LOCK_FILE).is_file() and lock.held
        with pytest.raises(RunLocked, match="in use by another run"):
            RunLock(tmp_path / "run").__enter__()
    assert not (tmp_path / "run" / LOCK_FILE).exists()


def test_a_stale_lock_is_reported_and_taken_over(tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    (folder / LOCK_FILE).write_text(json.dumps({"host": socket.gethostname(),
                                                "pid": int(dead.stdout), "started": "then"}))
    with RunLock(folder):
        assert json.loads((folder / LOCK_FILE).read_text())["pid"] == os.getpid()
    assert "which is gone; taking the folder over" in capsys.readouterr().err
    (folder / LOCK_FILE).write_text(json.dumps({"host": "elsewhere", "pid": 1, "started": "x"}))
    with pytest.raises(RunLocked, match="on host elsewhere .* delete"):
        RunLock(folder).__enter__()


def test_atr_train_into_a_folder_in_use_exits_2(tmp_path, capsys):
    from atr_tamp.train_cli import train_main

    with RunLock(tmp_path / "run"):
        assert train_main(["--skill", "place-onto", "--out", str(tmp_path / "run"),
                           "--iterations", "1"]) == 2
    assert "in use by another run" in capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(RESERVED_NAMES))
def test_names_pddl_reserves_are_refused(name):
    graph = SceneGraph()
    with pytest.raises(SceneGraphError, match="PDDL reserves"):
        graph.add_object(name, "box")


def test_every_other_name_writes_pddl_that_loads(tmp_path):
    from atr_tamp.pddl import load_domain, load_problem
    from atr_tamp.vocabulary import default_domain_path

    graph = SceneGraph()
    graph.add_object("table", "table")
    for name in ("at", "over", "object", "goal", "init", "types"):
        graph.add_object(name, "box", workspace="inworkspace")
        graph.add_relation("on", name, "table")
    path = tmp_path / "p.pddl"
    path.write_text(to_pddl_problem(graph, graph))
    load_problem(path, load_domain(default_domain_path()))


def test_sizes_must_be_three_lengths_within_physical_bounds():
    from atr_tamp.sim.generate import InfeasibleScene, check_realisable

    graph = SceneGraph()
    with pytest.raises(SceneGraphError, match="not a string"):
        graph.add_object("salt", "can", "123")
    graph.add_object("table", "table")
    graph.add_object("salt", "can", (1e200, 1e200, 1e200), "inworkspace")
    graph.add_relation("on", "salt", "table")
    with pytest.raises(InfeasibleScene, match=r"a can is between .* \(SIZE_LIMITS\)"):
        check_realisable(graph)


def test_atomic_write_syncs_the_file_before_the_rename_and_the_folder_after(tmp_path,
                                                                           monkeypatch):
    from atr_tamp.files import atomic_write

    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: events.append(
        ("fsync", stat.S_ISDIR(os.fstat(fd).st_mode))) or real_fsync(fd))
    monkeypatch.setattr(os, "replace", lambda a, b: events.append(("replace",))
                        or real_replace(a, b))
    atomic_write(tmp_path / "run" / "state.json", lambda stream: stream.write(b"{}"))
    assert (tmp_path / "run" / "state.json").read_bytes() == b"{}"
    assert events == [("fsync", False), ("replace",), ("fsync", True)]


def test_a_layout_without_skills_given_numbers_the_registry():
    from atr_tamp.scene_graph import TaskVectorLayout
    from atr_tamp.skill import REGISTRY

    layout = TaskVectorLayout(skills=None)
    assert layout.skills == tuple(sorted(REGISTRY.names()))
    assert layout.length == TaskVectorLayout().length
