"""atr-eval: the real command on a tiny budget, its JSON line, exit codes and --record."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from atr_tamp.eval_cli import eval_main

REPO = Path(__file__).resolve().parent.parent


def test_json_line_reports_the_success_rate(capsys: pytest.CaptureFixture[str]) -> None:
    assert eval_main(["--skill", "place-onto", "--episodes", "2", "--seed", "3", "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(report) == {"skill", "policy", "source", "suite", "aids", "episodes",
                           "success_rate", "interval", "seconds"}
    assert report["suite"] == "default" and report["interval"][0] < 1.0
    assert report["skill"] == "place-onto" and report["policy"] == "scripted"
    assert report["source"] == "scripted" and report["aids"] is None
    assert report["episodes"] == 2 and report["success_rate"] == 1.0
    assert report["seconds"] > 0


def test_a_checkpoint_s_aids_are_printed(capsys: pytest.CaptureFixture[str]) -> None:
    assert eval_main(["--skill", "push-under", "--policy", "learned", "--episodes", "1",
                      "--json"]) == 0
    out = capsys.readouterr().out
    assert "trained with aids true_object_sizes=True, p_generator=0.5" in out
    report = json.loads(out.strip().splitlines()[-1])
    assert {"name": "p_generator", "value": 0.5} in report["aids"]
    assert eval_main(["--skill", "pull-with", "--policy", "learned", "--episodes", "1",
                      "--json"]) == 0
    out = capsys.readouterr().out
    assert "trained with no aids" in out
    assert json.loads(out.strip().splitlines()[-1])["aids"] == []


def test_tasks_folder_cycles_over_problem_files(capsys: pytest.CaptureFixture[str]) -> None:
    folder = REPO / "problems" / "single_step" / "place-nextto"
    code = eval_main(["--skill", "place-nextto", "--tasks", str(folder), "--episodes", "2",
                      "--json"])
    assert code == 0
    out = capsys.readouterr().out
    assert "[place-nextto-cream-off-rack-beside-pasta]" in out
    assert "[place-nextto-icecream-beside-milk]" in out
    assert json.loads(out.strip().splitlines()[-1])["episodes"] == 2


def test_physics_hz_sets_the_worlds_rate(capsys: pytest.CaptureFixture[str],
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from atr_tamp.sim.world import World

    rates = []
    original = World.__init__

    def recording_rate(self, *args, **kwargs):
        original(self, *args, **kwargs)
        rates.append(self.physics_hz)

    monkeypatch.setattr(World, "__init__", recording_rate)
    assert eval_main(["--skill", "place-onto", "--episodes", "2", "--seed", "3",
                      "--physics-hz", "120", "--json"]) == 0
    assert rates == [120]
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["success_rate"] == 1.0


def test_record_writes_an_animated_gif(tmp_path: Path) -> None:
    from PIL import Image

    out = tmp_path / "episodes.gif"
    assert eval_main(["--skill", "place-onto", "--episodes", "1", "--record", str(out)]) == 0
    with Image.open(out) as gif:
        assert gif.n_frames > 10


@pytest.mark.parametrize("argv", [
    ["--skill", "juggle"],
    ["--skill", "place-onto", "--episodes", "0"],
    ["--skill", "place-onto", "--bogus"],
    ["--skill", "place-onto", "--physics-hz", "0"],
])
def test_bad_input_exits_2(argv: list[str], capsys) -> None:
    try:
        code = eval_main(argv)
    except SystemExit as exit_info:
        code = exit_info.code
    assert code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_an_unknown_skill_is_named_with_the_registered_ones(capsys) -> None:
    assert eval_main(["--skill", "juggle"]) == 2
    err = capsys.readouterr().err
    assert "unknown skill 'juggle'" in err and "place-onto" in err


def test_empty_task_folder_exits_2(tmp_path: Path) -> None:
    assert eval_main(["--skill", "place-onto", "--tasks", str(tmp_path)]) == 2


def test_console_script_runs() -> None:
    result = subprocess.run(
        [sys.executable, "-c", "import sys; from atr_tamp.eval_cli import eval_main; "
         "sys.exit(eval_main())", "--skill", "place-nextto", "--episodes", "1", "--json"],
        capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1])["skill"] == "place-nextto"
