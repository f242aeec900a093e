"""The example scripts run as a user would run them."""

import subprocess
import sys

from conftest import REPO


def test_goal_scene_graph_example_plans_and_executes():
    done = subprocess.run([sys.executable, str(REPO / "examples" / "goal_scene_graph.py"),
                           "--simulate"], capture_output=True, text=True, cwd=REPO,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert "plan: place-onto(yogurt, rack), place-nextto(milk, container)" in done.stdout
    assert "goal reached" in done.stdout
