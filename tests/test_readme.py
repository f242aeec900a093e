"""The README's Python example must run as written."""

import re

from conftest import REPO


def test_readme_python_example_runs(capsys, monkeypatch):
    text = (REPO / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README lost its Python example"
    monkeypatch.chdir(REPO)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "[('push-under', 'salt', 'rack')]" in out
    assert "(define (problem salt-under-rack)" in out


def test_readme_starts_with_the_two_commands():
    head = (REPO / "README.md").read_text().splitlines()[:15]
    assert any("atr-plan" in line and "pip install" in line for line in head)
    assert any("pytest" in line and "pip install" in line for line in head)
    ci = (REPO / ".ci" / "run").read_text()
    assert "pip install --quiet -e '.[test]'" in ci and "python -m pytest -q" in ci
