"""Shared pytest setup: the ``slow`` marker is skipped unless ``--runslow`` is given."""

from __future__ import annotations

import contextlib
import importlib
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[1]
#: The built-in skills (the tests name them; the library reads the registry).
BUILTIN_SKILLS = ("place-onto", "place-nextto", "push-under", "pull-with")


@contextlib.contextmanager
def benchmark_script(name: str) -> Iterator[ModuleType]:
    """Import ``benchmarks/NAME.py`` with ``benchmarks/`` on the path, as when it runs."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        yield importlib.import_module(name)
    finally:
        sys.path.remove(str(REPO / "benchmarks"))


def _find_benchmarks() -> Path | None:
    for candidate in (REPO.parent / "shared" / "pddl-benchmarks",
                      REPO / "shared" / "pddl-benchmarks"):
        if candidate.is_dir():
            return candidate
    return None


BENCHMARKS = _find_benchmarks()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", default=False,
                     help="also run tests marked slow (long searches, training, benchmarks)")


def pytest_configure(config: pytest.Config) -> None:
    # Fuzz tests (hypothesis): a bounded, derandomised run by default, many more examples
    # with --runslow; no example database is written into the working tree.
    try:
        from hypothesis import HealthCheck, settings
    except ImportError:
        return
    common = {"deadline": None, "derandomize": True, "database": None,
              "suppress_health_check": [HealthCheck.too_slow]}
    settings.register_profile("atr-fast", max_examples=40, **common)
    settings.register_profile("atr-slow", max_examples=2000, **common)
    settings.load_profile("atr-slow" if config.getoption("--runslow") else "atr-fast")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="module")
def world():
    """One PyBullet world (DIRECT) per test module; tests reset it as they need."""
    from atr_tamp.sim.world import World

    with World(seed=0) as shared:
        yield shared


@pytest.fixture(scope="module")
def torch_single_thread():
    """Run a module's torch code on one thread: tiny networks only contend on two cores."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def tabletop_domain_path() -> Path:
    return REPO / "domains" / "tabletop.pddl"


@dataclass
class FakeEntryPoint:
    """An entry point as importlib.metadata gives one; ``load()`` returns or raises ``target``."""

    name: str
    value: str
    target: object

    def load(self):
        if isinstance(self.target, Exception):
            raise self.target
        return self.target


@pytest.fixture(autouse=True)
def small_audit_set(monkeypatch):
    """Label a small fixed set for the proposal audit's value_auc (the default labels
    some 300 tasks with the oracle per run, seconds that every tiny test run would pay).
    Runs in other processes (sweep trials) set ``audit_auc_draws`` themselves."""
    from atr_tamp import proposal_audit

    monkeypatch.setattr(proposal_audit, "AUC_PRIOR_DRAWS", 12)
