import json
import shutil
import subprocess
import sys

import pytest
from conftest import REPO

from atr_tamp import fast_downward
from atr_tamp.cli import plan_main

SALT = str(REPO / "problems" / "salt_in_container.pddl")


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def test_atr_plan_command_prints_the_plan_and_json():
    # The real console script when installed, else the same module.
    command = [shutil.which("atr-plan")] if shutil.which("atr-plan") else [
        sys.executable, "-m", "atr_tamp.cli"]
    done = subprocess.run([*command, "--symbolic", SALT, "--json"], capture_output=True,
                          text=True, cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "1. pull-with(salt, hook)" in done.stdout
    report = _last_json(done.stdout)
    assert report["plan"] == [["pull-with", "salt", "hook"], ["place-onto", "salt", "container"],
                              ["push-under", "container", "rack"]]
    assert report["cost"] == 3 and report["expanded"] >= 1 and report["seconds"] > 0


@pytest.mark.parametrize("planner", ["astar", "gbfs"])
def test_planners_from_the_command_line(planner, capsys):
    assert plan_main(["--symbolic", SALT, "--planner", planner, "--json"]) == 0
    assert len(_last_json(capsys.readouterr().out)["plan"]) == 3


@pytest.mark.skipif(not fast_downward.available(), reason="up-fast-downward absent")
def test_fast_downward_backend_from_the_command_line(capsys):
    assert plan_main(["--symbolic", SALT, "--planner", "fast-downward", "--json"]) == 0
    assert _last_json(capsys.readouterr().out)["cost"] == 3


def test_unsolvable_problem_exits_1_and_says_why(tmp_path, capsys):
    problem = tmp_path / "stuck.pddl"
    problem.write_text("""(define (problem stuck) (:domain tabletop)
      (:objects table - table salt - can container - container)
      (:init (on salt table) (on container table) (beyondworkspace salt) (inworkspace container))
      (:goal (on salt container)))""")
    assert plan_main(["--symbolic", str(problem), "--json"]) == 1
    out = capsys.readouterr().out
    assert "No plan exists" in out and "exhausted" in out
    assert _last_json(out)["plan"] is None and _last_json(out)["status"] == "unsolvable"


def test_bad_pddl_exits_2_naming_the_file_and_line(tmp_path, capsys):
    problem = tmp_path / "broken.pddl"
    problem.write_text("(define (problem broken) (:domain tabletop)\n"
                       "  (:objects salt - can)\n"
                       "  (:init (on salt tabel))\n"
                       "  (:goal (inworkspace salt)))\n")
    assert plan_main(["--symbolic", str(problem)]) == 2
    err = capsys.readouterr().err
    assert "broken.pddl" in err and "tabel" in err and ":3" in err


def test_missing_file_and_bad_flags_exit_2(tmp_path, capsys):
    assert plan_main(["--symbolic", str(tmp_path / "nope.pddl")]) == 2
    assert "nope.pddl" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        plan_main(["--symbolic", SALT, "--planner", "dijkstra"])
    assert exit_info.value.code == 2
    with pytest.raises(SystemExit) as exit_info:
        plan_main(["--symbolic", SALT, "--timeout", "-1"])
    assert exit_info.value.code == 2


def test_domain_mismatch_exits_2(tmp_path, capsys):
    problem = tmp_path / "other.pddl"
    problem.write_text("(define (problem p) (:domain blocks) (:objects a) (:init) (:goal (and)))")
    assert plan_main(["--symbolic", str(problem)]) == 2
    assert "blocks" in capsys.readouterr().err


@pytest.mark.parametrize("where", ["goal", "init", "parens"])
def test_deeply_nested_pddl_exits_2_naming_the_line(tmp_path, capsys, where):
    deep = "(not " * 3000 + "(inworkspace salt)" + ")" * 3000
    text = {"goal": f"(:goal {deep})", "init": f"(:init {deep}) (:goal (and))",
            "parens": "(:init " + "(" * 3000 + ")" * 3000 + ") (:goal (and))"}[where]
    problem = tmp_path / "deep.pddl"
    problem.write_text("(define (problem deep) (:domain tabletop)\n"
                       "  (:objects table - table salt - can)\n" + f"  {text})\n")
    assert plan_main(["--symbolic", str(problem)]) == 2
    err = capsys.readouterr().err
    assert f"{problem}:3:" in err and "levels deep" in err and "Traceback" not in err


# -- bounded resources ----------------------------------------------------------------------------


def _boxes(tmp_path, n: int):
    boxes = [f"b{i}" for i in range(n)]
    problem = tmp_path / f"boxes{n}.pddl"
    problem.write_text(
        "(define (problem boxes) (:domain tabletop)\n"
        f" (:objects table - table rack - rack {' '.join(boxes)} - box)\n"
        " (:init (on rack table) " + " ".join(f"(on {b} table) (inworkspace {b})" for b in boxes)
        + ")\n (:goal (and (on b0 b1) (on b2 b3) (under b4 rack))))\n")
    return problem


def test_timeout_bounds_grounding_and_exits_1_saying_so(tmp_path, capsys):
    import time as clock

    started = clock.perf_counter()
    assert plan_main(["--symbolic", str(_boxes(tmp_path, 200)), "--timeout", "0.5",
                      "--json"]) == 1
    assert clock.perf_counter() - started < 5
    out = capsys.readouterr().out
    assert "the time limit of 0.5 s ran out during grounding" in out
    assert _last_json(out)["status"] == "timeout" and _last_json(out)["plan"] is None


def test_the_memory_ceiling_stops_grounding_and_exits_1(tmp_path, capsys):
    from atr_tamp.limits import resident_bytes

    ceiling = resident_bytes() / 2**20 + 40
    assert plan_main(["--symbolic", str(_boxes(tmp_path, 200)), "--max-memory", f"{ceiling:.0f}",
                      "--json"]) == 1
    out = capsys.readouterr().out
    assert f"the memory limit of {ceiling:.0f} MB was reached during grounding" in out
    assert _last_json(out)["status"] == "memory-limit"
    assert resident_bytes() / 2**20 < ceiling + 40


def test_a_file_above_the_size_limit_is_refused_with_exit_2(tmp_path, capsys, monkeypatch):
    from atr_tamp import pddl_text

    monkeypatch.setattr(pddl_text, "MAX_FILE_BYTES", 8000)
    problem = tmp_path / "big.pddl"
    problem.write_text(open(SALT).read() + ";" * 8000)
    assert plan_main(["--symbolic", str(problem)]) == 2
    err = capsys.readouterr().err
    assert str(problem) in err and "larger than" in err and "MAX_FILE_BYTES" in err


def test_max_memory_must_be_positive():
    with pytest.raises(SystemExit) as exit_info:
        plan_main(["--symbolic", SALT, "--max-memory", "0"])
    assert exit_info.value.code == 2


def test_json_reports_the_action_cost(tmp_path, capsys):
    from test_pddl import COSTED, COSTED_PROBLEM

    (tmp_path / "roads.pddl").write_text(COSTED)
    (tmp_path / "trip.pddl").write_text(COSTED_PROBLEM)
    assert plan_main(["--symbolic", str(tmp_path / "trip.pddl"), "--domain",
                      str(tmp_path / "roads.pddl"), "--json"]) == 0
    out = capsys.readouterr().out
    assert "2 steps, cost 5 (optimal" in out
    assert _last_json(out)["cost"] == 5 and len(_last_json(out)["plan"]) == 2


def test_a_symbolic_plan_imports_no_simulator_learning_or_graph_library():
    code = ("import sys\n"
            "from atr_tamp.cli import plan_main\n"
            f"assert plan_main(['--symbolic', {SALT!r}]) == 0\n"
            "heavy = {'pybullet', 'torch', 'gymnasium', 'networkx', 'numpy', 'trimesh'}\n"
            "print(sorted(heavy & set(sys.modules)))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"
