"""docs/plugins.md, followed literally: write its files, run its commands, in a fresh folder.

Every fenced block ``file=PATH`` is written to PATH, and every ``bash run`` block's
commands run in order with bash. ``pip install -e`` installs into this environment, so
the test uninstalls the package afterwards (a leftover install whose folder is gone is
reported by atr-tamp as a plugin that failed to load, and harms nothing else).
"""

import os
import re
import subprocess
import sys
from pathlib import Path

from conftest import REPO

GUIDE = REPO / "docs" / "plugins.md"
FENCE = re.compile(r"^```(\w+)([^\n]*)\n(.*?)^```", re.S | re.M)


def _blocks():
    for language, info, body in FENCE.findall(GUIDE.read_text()):
        yield language, info.strip(), body


def test_the_guide_names_its_files_and_commands():
    blocks = list(_blocks())
    files = [info for _, info, _ in blocks if info.startswith("file=")]
    assert "file=push_away/pyproject.toml" in files and len(files) >= 4
    assert sum(info == "run" for _, info, _ in blocks) >= 3


def test_following_the_guide_gives_a_trained_installed_skill(tmp_path):
    for _, info, body in _blocks():
        if info.startswith("file="):
            path = tmp_path / info.removeprefix("file=")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(body)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}"
                                 f"{os.environ.get('PATH', '')}"}
    outputs = []
    try:
        for _, info, body in _blocks():
            if info != "run":
                continue
            script = "set -euo pipefail\n" + body.replace(
                "pip install -e push_away",
                f"{sys.executable} -m pip install --quiet --no-deps --no-build-isolation "
                f"-e push_away")
            result = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env,
                                    capture_output=True, text=True, timeout=600)
            assert result.returncode == 0, f"{body}\n{result.stdout}\n{result.stderr}"
            outputs.append(result.stdout)
    finally:
        subprocess.run([sys.executable, "-m", "pip", "uninstall", "--quiet", "-y",
                        "push-away"], capture_output=True, timeout=120)
    install, train, ship = outputs
    assert "1. push-away(milk, table)" in install
    assert "push-away with the scripted policy" in install
    assert "Goal of milk-away reached" in install
    assert (tmp_path / "runs/push-away/policy.pt").is_file()
    assert "push-away checkpoint" in ship and "trained with no aids" in ship
    assert "push-away with the learned policy" in ship
