"""Broken plugins: reported by name and reason, and only the commands that need them fail."""

from dataclasses import replace
from importlib import metadata

import pytest
from conftest import REPO, FakeEntryPoint

from atr_tamp import skill as skill_module
from atr_tamp.skill import ENTRY_POINT_GROUP, SkillRegistry

PLUGIN = REPO / "examples" / "plugin_skill"
PROBLEM = PLUGIN / "src" / "atr_push_nextto" / "problems" / "container_beside_rack.pddl"


@pytest.fixture
def broken_registry(monkeypatch, tmp_path):
    """The installed skills, the example plugin, one that cannot import, one with bad PDDL."""
    monkeypatch.syspath_prepend(str(PLUGIN / "src"))
    import atr_push_nextto

    fragment = tmp_path / "wipe.pddl"
    fragment.write_text("(:action wipe\n  :parameters (?i - movable ?j - object)\n"
                        "  :precondition (shiny ?i)\n  :effect (clean ?i))\n")
    wipe = replace(atr_push_nextto.skill, name="wipe", domain=fragment, problems=None)
    installed = [entry for entry in metadata.entry_points(group=ENTRY_POINT_GROUP)
                 if entry.name != "push-nextto"]
    registry = SkillRegistry()
    registry.load_entry_points([
        *installed,
        FakeEntryPoint("push-nextto", "atr_push_nextto:skill", atr_push_nextto.skill),
        FakeEntryPoint("mop", "mop_plugin:skill", ImportError("No module named 'mop_plugin'")),
        FakeEntryPoint("wipe", "wipe_plugin:skill", wipe),
    ])
    monkeypatch.setattr(skill_module, "REGISTRY", registry)
    return registry


def test_symbolic_planning_runs_without_the_broken_plugins(broken_registry, capsys):
    from atr_tamp.cli import plan_main

    assert plan_main(["--symbolic", str(PROBLEM)]) == 0
    captured = capsys.readouterr()
    assert "push-nextto(container, rack)" in captured.out
    assert "'mop' (mop_plugin:skill) failed to load: ImportError" in captured.err
    assert "wipe.pddl is invalid, its action is left out" in captured.err
    assert "Traceback" not in captured.err


def test_a_command_that_needs_a_broken_plugin_exits_2(broken_registry, capsys, tmp_path):
    from atr_tamp.eval_cli import eval_main
    from atr_tamp.train_cli import train_main

    assert eval_main(["--skill", "mop", "--episodes", "1"]) == 2
    assert "'mop' (mop_plugin:skill) failed to load: ImportError" in capsys.readouterr().err
    assert train_main(["--skill", "mop", "--out", str(tmp_path / "run")]) == 2
    assert "failed to load" in capsys.readouterr().err
    # The others still evaluate.
    assert eval_main(["--skill", "place-onto", "--episodes", "1"]) == 0
