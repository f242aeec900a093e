"""Fuzz tests (hypothesis) of the PDDL reader and of the scene graph's PDDL conversions.

Whatever the text, reading it either gives a domain or problem or raises the located
error of its kind (``PDDLError``, ``SceneGraphError``), never another exception; what reads
is planned within small bounds without one. Formulas that pddlpy's grammar reads too are
read into the same trees, and scene graphs survive the round trip through PDDL text.
A bounded run is in the default suite; ``--runslow`` runs many more examples.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import REPO
from hypothesis import assume, event, given
from hypothesis import strategies as st

from atr_tamp.limits import Limits
from atr_tamp.pddl import PDDLError, load_domain, load_problem
from atr_tamp.planner import plan
from atr_tamp.scene_graph import (
    SceneGraph,
    SceneGraphError,
    from_pddl_problem,
    to_pddl_problem,
)
from atr_tamp.vocabulary import OBJECT_TYPES, RELATIONS, WORKSPACE_FACTS

TABLETOP = load_domain(REPO / "domains" / "tabletop.pddl")
SHIPPED = [REPO / "domains" / "tabletop.pddl", *sorted((REPO / "problems").rglob("*.pddl"))]
#: Words of PDDL, of the tabletop domain and some that are not words at all.
WORDS = ["(", ")", "(", ")", "define", "domain", "problem", "tabletop", ":domain", ":objects",
         ":init", ":goal", ":action", ":parameters", ":precondition", ":effect", ":types",
         ":predicates", ":constants", ":functions", ":requirements", ":metric", ":strips",
         ":derived", "and", "or", "not", "imply", "exists", "forall", "when", "increase",
         "total-cost", "minimize", "=", "-", "either", "number", "at", "?x", "?y", "?", "on",
         "under", "nextto", "inworkspace", "table", "rack", "box", "can", "movable", "object",
         "salt", "sugar", "0", "5", "-3", "1.5", "1e308", ";", "\n", "%", "é", "\x00", "\t",
         "?x-y", "a?b", "((", "))"]


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return path


def _read_and_plan(folder: Path, domain_text: str | None, problem_text: str) -> None:
    """Read (and plan, within bounds) a domain and a problem; only PDDLError may escape."""
    try:
        domain = TABLETOP
        if domain_text is not None:
            domain = load_domain(_write(folder, "domain.pddl", domain_text))
        problem = load_problem(_write(folder, "problem.pddl", problem_text), domain)
    except PDDLError as error:
        assert error.path is not None and error.message
        event("refused with a PDDLError")
        return
    try:
        result = plan(domain, problem, limits=Limits(0.5, max_memory_mb=None))
    except PDDLError:
        event("read, not planned (PDDLError)")
        return
    event(f"read and planned: {result.status}")
    assert result.status in ("solved", "unsolvable", "timeout")


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@given(st.lists(st.sampled_from(WORDS), max_size=60), st.booleans())
def test_any_words_read_or_raise_a_located_pddl_error(folder, words, as_domain):
    text = " ".join(words)
    if as_domain:
        _read_and_plan(folder, text, (REPO / "problems" / "salt_in_container.pddl").read_text())
    else:
        _read_and_plan(folder, None, text)


def _mutate(text: str, edits: list[tuple[int, int, str]]) -> str:
    """Apply (kind, position, word) edits to the words of ``text``."""
    words = text.replace("(", " ( ").replace(")", " ) ").split()
    for kind, position, word in edits:
        at = position % (len(words) + 1)
        if kind == 0 and words:
            del words[min(at, len(words) - 1)]
        elif kind == 1:
            words.insert(at, word)
        elif kind == 2 and words:
            words[min(at, len(words) - 1)] = word
        elif kind == 3 and words:
            words.insert(at, words[(at * 7) % len(words)])
        else:
            words[at:at] = ["(not"] * (position % 300) + [word] + [")"] * (position % 300)
    return " ".join(words).replace("(not", "(not ")


@given(st.sampled_from(SHIPPED), st.lists(
    st.tuples(st.integers(0, 4), st.integers(0, 10_000), st.sampled_from(WORDS)),
    min_size=1, max_size=6))
def test_mutated_shipped_files_read_or_raise_a_located_pddl_error(folder, path, edits):
    text = _mutate(path.read_text(), edits)
    salt = (REPO / "problems" / "salt_in_container.pddl").read_text()
    if path.parent.name == "domains":
        _read_and_plan(folder, text, salt)
    else:
        _read_and_plan(folder, None, text)


OBJECTS = {"table": "table", "rack": "rack", "salt": "can", "sugar": "box", "hook": "hook"}


def _atoms(objects: list[str]):
    binary = st.tuples(st.sampled_from([*RELATIONS, "onn"]), st.sampled_from(objects),
                       st.sampled_from(objects))
    unary = st.tuples(st.sampled_from(WORKSPACE_FACTS), st.sampled_from(objects))
    return st.one_of(binary, unary).map(lambda atom: "(" + " ".join(atom) + ")")


def _formulas():
    names = [*OBJECTS, "?x", "?y", "ghost"]
    quantified = st.tuples(st.sampled_from(["exists", "forall"]), st.sampled_from(["?x", "?y"]),
                           st.sampled_from(["movable", "box", "object", "cup"]))
    return st.recursive(_atoms(names), lambda inner: st.one_of(
        st.lists(inner, max_size=3).map(lambda fs: "(and " + " ".join(fs) + ")"),
        st.lists(inner, min_size=1, max_size=3).map(lambda fs: "(or " + " ".join(fs) + ")"),
        inner.map(lambda f: f"(not {f})"),
        st.tuples(inner, inner).map(lambda fs: f"(imply {fs[0]} {fs[1]})"),
        st.tuples(quantified, inner).map(
            lambda q: f"({q[0][0]} ({q[0][1]} - {q[0][2]}) {q[1]})"),
        st.tuples(st.sampled_from(names), st.sampled_from(names)).map(
            lambda pair: f"(= {pair[0]} {pair[1]})"),
    ), max_leaves=12)


def _problem_text(goal: str) -> str:
    objects = " ".join(f"{name} - {kind}" for name, kind in OBJECTS.items())
    return (f"(define (problem fuzz) (:domain tabletop) (:objects {objects})\n"
            " (:init (on rack table) (on salt table) (on sugar table) (on hook table)"
            " (inworkspace salt) (beyondworkspace sugar) (inworkspace hook))\n"
            f" (:goal {goal}))\n")


@given(_formulas())
def test_goal_formulas_read_as_pddlpy_reads_them_and_plan(folder, goal):
    from test_pddl import _antlr_tree, _shape

    path = _write(folder, "goal.pddl", _problem_text(goal))
    try:
        problem = load_problem(path, TABLETOP)
    except PDDLError as error:
        assert error.line is not None and error.message
        event("refused with a PDDLError")
        return
    tree = _antlr_tree(path, "problem")
    event("pddlpy reads it too" if tree is not None else "pddlpy cannot read it")
    if tree is not None:
        from pddlpy.pddl import _build_condition

        assert _shape(_build_condition(tree.goal().goalDesc())) == _shape(problem.goal)
    result = plan(TABLETOP, problem, limits=Limits(2.0))
    assert result.status in ("solved", "unsolvable", "timeout")


# -- the scene graph's PDDL conversions -----------------------------------------------------------

_NAMES = st.from_regex(r"[a-z][a-z0-9_-]{0,6}", fullmatch=True)
_LENGTH = st.floats(0.0, 2.0, allow_nan=False) | st.sampled_from([0.0, 1e-300, 1e300])


@st.composite
def _scenes(draw):
    graph = SceneGraph()
    graph.add_object("table", "table")
    for name in draw(st.lists(_NAMES, max_size=6, unique=True)):
        kind = draw(st.sampled_from(OBJECT_TYPES[1:]))
        size = draw(st.none() | st.tuples(_LENGTH, _LENGTH, _LENGTH))
        workspace = None if kind == "rack" else draw(st.sampled_from(WORKSPACE_FACTS))
        try:
            graph.add_object(name, kind, size=size, workspace=workspace)
        except SceneGraphError:
            continue  # a reserved name, or one taken: refused, as the API says
    names = list(graph.objects())
    for relation in draw(st.lists(st.sampled_from(RELATIONS), max_size=8)):
        a, b = draw(st.sampled_from(names)), draw(st.sampled_from(names))
        try:
            graph.add_relation(relation, a, b)
        except SceneGraphError:
            continue
    return graph


@given(_scenes(), st.data())
def test_scene_graphs_survive_the_round_trip_through_pddl(folder, graph, data):
    atoms = sorted(graph.to_propositions())
    goal = data.draw(st.lists(st.sampled_from(atoms), max_size=3)) if atoms else []
    negated = [("not", atom) for atom in data.draw(st.lists(st.sampled_from(atoms),
                                                            max_size=2))] if atoms else []
    text = to_pddl_problem(graph, [*goal, *negated], name="round-trip")
    parsed = from_pddl_problem(text, "round-trip.pddl")
    assert parsed.start == graph and parsed.name == "round-trip"
    assert set(parsed.goal) == set(goal)
    problem = load_problem(_write(folder, "scene.pddl", text), TABLETOP)
    assert problem.init == graph.to_propositions()
    assert dict(problem.objects) == graph.objects()


@given(st.lists(st.sampled_from([*WORDS, ";; size salt 1 2 3\n", ";; size salt x 1 1\n"]),
                max_size=60))
def test_any_text_reads_as_a_scene_or_raises_a_scene_graph_error(words):
    text = " ".join(words)
    try:
        parsed = from_pddl_problem(text, "fuzz.pddl")
    except SceneGraphError as error:
        assert str(error)
        return
    assume(parsed.start is not None)
    assert isinstance(parsed.start, SceneGraph)


@pytest.mark.parametrize("depth", [150, 5000])
def test_deep_goals_are_refused_by_the_scene_graph_reader(depth):
    text = _problem_text("(not " * depth + "(inworkspace salt)" + ")" * depth)
    with pytest.raises(SceneGraphError, match="levels deep"):
        from_pddl_problem(text, "deep.pddl")
