"""benchmarks/figure5.py: which runs count as finished, and which seed a library takes."""

from __future__ import annotations

import json

import pytest
from conftest import benchmark_script


@pytest.fixture(scope="module")
def figure5():
    with benchmark_script("figure5") as module:
        yield module


def _run(root, skill, sampler, seed, iterations, policy=True):
    folder = root / skill / sampler / f"seed{seed}"
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps({"iterations": iterations}))
    if policy:
        (folder / "policy.pt").write_bytes(b"")
    return folder / "policy.pt"


def test_only_runs_that_reached_the_budget_with_a_policy_are_finished(figure5, tmp_path):
    done = _run(tmp_path, "place-onto", "atr", 0, 1000)
    _run(tmp_path, "place-onto", "atr", 1, 500)  # still running
    _run(tmp_path, "place-onto", "atr", 2, 1000, policy=False)
    other = _run(tmp_path, "pull-with", "uniform", 3, 1200)
    assert figure5.finished_runs(tmp_path, 1000) == {("place-onto", "atr"): {0: done},
                                                     ("pull-with", "uniform"): {3: other}}


def test_a_library_takes_each_skill_s_best_seed_ties_to_the_lower(figure5, tmp_path):
    paths = {(skill, sampler, seed): _run(tmp_path, skill, sampler, seed, 10)
             for skill in ("place-onto", "pull-with") for sampler in ("atr", "uniform")
             for seed in (0, 1, 2)}
    rates = {("place-onto", "atr"): [0.5, 0.9, 0.9], ("pull-with", "atr"): [0.7, 0.2, 0.4],
             ("place-onto", "uniform"): [0.1, 0.1, 0.3], ("pull-with", "uniform"): [0.6] * 3}
    by_path = {path: rates[skill, sampler][seed]
               for (skill, sampler, seed), path in paths.items()}
    libraries = figure5.select_libraries(figure5.finished_runs(tmp_path, 10), ["atr", "uniform"],
                                         lambda skill, path: by_path[path], jobs=2)
    chosen = {(sampler, skill): (choice.seed, choice.held_out)
              for sampler, library in libraries.items() for skill, choice in library.items()}
    assert chosen == {("atr", "place-onto"): (1, 0.9), ("atr", "pull-with"): (0, 0.7),
                      ("uniform", "place-onto"): (2, 0.3), ("uniform", "pull-with"): (0, 0.6)}
    assert libraries["atr"]["pull-with"].rates == {0: 0.7, 1: 0.2, 2: 0.4}
    assert libraries["atr"]["pull-with"].checkpoint == paths["pull-with", "atr", 0]
