"""Tests for atr_tamp.pddl: loading, validation and error messages."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest
from pddlpy.pddl import And, EffAnd, Equality, Exists, Lit, Not, Or, Universal

from atr_tamp.pddl import (
    Action,
    Domain,
    PDDLError,
    Problem,
    load,
    load_domain,
    load_problem,
    make_problem,
)

REPO = Path(__file__).resolve().parents[1]
TABLETOP = REPO / "domains" / "tabletop.pddl"
PROBLEMS = sorted((REPO / "problems").glob("*.pddl"))
SALT = REPO / "problems" / "salt_in_container.pddl"


def _benchmarks_dir() -> Path | None:
    here = Path(__file__).resolve()
    for candidate in (
        here.parents[2] / "shared" / "pddl-benchmarks",
        here.parents[1] / ".." / "shared" / "pddl-benchmarks",
    ):
        if candidate.is_dir():
            return candidate.resolve()
    return None


def _benchmark_pairs() -> list:
    root = _benchmarks_dir()
    pairs = []
    if root is not None:
        for domain in sorted(root.glob("*/domain.pddl")):
            for problem in sorted(domain.parent.glob("*.pddl")):
                if problem != domain:
                    pairs.append(
                        pytest.param(domain, problem, id=f"{domain.parent.name}/{problem.name}")
                    )
    if not pairs:
        return [pytest.param(None, None, marks=pytest.mark.skip(reason="no pddl-benchmarks"))]
    return pairs


def _literals(goal) -> list:
    """Return a conjunction of literals as [atom] / [("not", atom)] in written order."""
    assert isinstance(goal, And)
    out = []
    for child in goal.children:
        if isinstance(child, Not):
            assert isinstance(child.child, Lit)
            out.append(("not", tuple(child.child.atom.predicate)))
        else:
            assert isinstance(child, Lit)
            out.append(tuple(child.atom.predicate))
    return out


@pytest.fixture(scope="module")
def tabletop() -> Domain:
    return load_domain(TABLETOP)


# A small typed domain; the broken variants below each change one thing in it.
TYPED = """\
(define (domain blocks)
  (:requirements :strips :typing)
  (:types block - object table - object)
  (:predicates (on ?x - block ?y - object) (clear ?x - object))
  (:action stack
    :parameters (?x - block ?y - block)
    :precondition (and (clear ?x) (clear ?y))
    :effect (and (on ?x ?y) (not (clear ?y)))))
"""

PROBLEM = """\
(define (problem two)
  (:domain blocks)
  (:objects a b - block t - table)
  (:init
    (clear a)
    (clear b))
  (:goal (and
    (on a b))))
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _domain_error(tmp_path: Path, text: str, name: str = "d.pddl") -> tuple[Path, PDDLError]:
    path = _write(tmp_path, name, text)
    with pytest.raises(PDDLError) as info:
        load_domain(path)
    return path, info.value


def _problem_error(tmp_path: Path, text: str, domain_text: str = TYPED) -> tuple[Path, PDDLError]:
    domain = load_domain(_write(tmp_path, "d.pddl", domain_text))
    path = _write(tmp_path, "p.pddl", text)
    with pytest.raises(PDDLError) as info:
        load_problem(path, domain)
    return path, info.value


def _assert_located(error: PDDLError, path: Path, line: int | None, *names: str) -> None:
    text = str(error)
    assert error.path == str(path)
    assert error.line == line
    assert text.startswith(f"{path}:{line}: " if line is not None else f"{path}: ")
    for name in names:
        assert name in error.message, (name, text)


# -- loading what we ship and the IPC benchmarks -------------------------------------------------


def test_the_small_fixtures_load(tmp_path: Path) -> None:
    domain = load_domain(_write(tmp_path, "d.pddl", TYPED))
    problem = load_problem(_write(tmp_path, "p.pddl", PROBLEM), domain)
    assert problem.objects == {"a": "block", "b": "block", "t": "table"}


def test_tabletop_domain(tabletop: Domain) -> None:
    assert tabletop.name == "tabletop"
    assert tabletop.path == str(TABLETOP)
    assert ":typing" in tabletop.requirements
    assert ":conditional-effects" in tabletop.requirements
    assert dict(tabletop.types) == {
        "object": (),
        "table": ("object",),
        "rack": ("object",),
        "movable": ("object",),
        "container": ("movable",),
        "hook": ("movable",),
        "box": ("movable",),
        "can": ("movable",),
    }
    assert dict(tabletop.predicates) == {
        "on": ("object", "object"),
        "under": ("object", "object"),
        "nextto": ("object", "object"),
        "inworkspace": ("object",),
        "beyondworkspace": ("object",),
    }
    assert dict(tabletop.constants) == {}
    assert list(tabletop.actions) == ["place-onto", "place-nextto", "push-under", "pull-with"]
    place = tabletop.actions["place-onto"]
    assert isinstance(place, Action)
    assert place.parameters == (("?i", "movable"), ("?j", "object"))
    assert tabletop.actions["pull-with"].parameters == (("?i", "movable"), ("?j", "hook"))


def test_tabletop_action_trees(tabletop: Domain) -> None:
    place = tabletop.actions["place-onto"]
    pre = place.precondition
    assert isinstance(pre, And)
    first = pre.children[0]
    assert isinstance(first, Not) and isinstance(first.child, Equality)
    assert (first.child.left, first.child.right) == ("?i", "?j")
    assert isinstance(pre.children[-1], Or)
    assert isinstance(pre.children[3].child, Exists)
    assert pre.children[3].child.varlist == {"?x": "movable"}
    effect = place.effect
    assert isinstance(effect, EffAnd)
    assert isinstance(effect.children[0], Universal)
    assert tuple(effect.children[1].atom.predicate) == ("on", "?i", "?j")
    assert effect.children[1].add


def test_types(tabletop: Domain) -> None:
    assert tabletop.is_subtype("can", "can")
    assert tabletop.is_subtype("can", "movable")
    assert tabletop.is_subtype("can", "object")
    assert tabletop.is_subtype("can", None)
    assert tabletop.is_subtype("table", None)
    assert not tabletop.is_subtype("table", "movable")
    assert not tabletop.is_subtype("movable", "can")
    assert tabletop.ancestors("can") == ("movable", "object")
    assert tabletop.ancestors("table") == ("object",)
    assert tabletop.ancestors("object") == ()
    with pytest.raises(PDDLError, match="undefined type 'cup'"):
        tabletop.ancestors("cup")


def test_salt_problem_exactly(tabletop: Domain) -> None:
    problem = load_problem(SALT, tabletop)
    assert problem.name == "salt-in-container"
    assert problem.domain_name == "tabletop"
    assert problem.path == str(SALT)
    assert dict(problem.objects) == {
        "table": "table",
        "rack": "rack",
        "container": "container",
        "hook": "hook",
        "salt": "can",
    }
    assert problem.init == {
        ("on", "rack", "table"),
        ("on", "container", "table"),
        ("on", "hook", "table"),
        ("on", "salt", "table"),
        ("inworkspace", "container"),
        ("inworkspace", "hook"),
        ("beyondworkspace", "salt"),
    }
    assert isinstance(problem.init, frozenset)
    assert _literals(problem.goal) == [("on", "salt", "container"), ("under", "container", "rack")]
    assert problem.objects_of_type(tabletop, "movable") == ["container", "hook", "salt"]
    assert problem.objects_of_type(tabletop, "can") == ["salt"]
    assert problem.objects_of_type(tabletop, None) == sorted(problem.objects)
    assert problem.objects_of_type(tabletop, "object") == sorted(problem.objects)
    with pytest.raises(PDDLError, match="undefined type 'cup'"):
        problem.objects_of_type(tabletop, "cup")


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.name)
def test_shipped_problems_load(tabletop: Domain, path: Path) -> None:
    problem = load_problem(path, tabletop)
    assert problem.domain_name == "tabletop"
    assert problem.init
    assert _literals(problem.goal)
    for atom in problem.init:
        assert all(arg in problem.objects for arg in atom[1:])


@pytest.mark.parametrize(("domain_path", "problem_path"), _benchmark_pairs())
def test_ipc_benchmarks_load(domain_path: Path, problem_path: Path) -> None:
    domain, problem = load(domain_path, problem_path)
    assert domain.types == {}
    assert problem.domain_name == domain.name
    assert problem.init and problem.objects
    assert all(t is None for t in problem.objects.values())
    names = [domain.name, problem.name, *domain.predicates, *domain.actions, *problem.objects]
    assert all(name == name.lower() for name in names)
    for atom in problem.init:
        assert len(atom) - 1 == len(domain.predicates[atom[0]])
    assert _literals(problem.goal)
    assert problem.objects_of_type(domain, None) == sorted(problem.objects)


def test_loading_prints_nothing(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    load(TABLETOP, SALT)
    _domain_error(tmp_path, TYPED.replace(":effect", ":effekt"))
    _domain_error(tmp_path, TYPED.replace("(clear ?y))\n", "(clear ?y)\n"))
    assert capfd.readouterr() == ("", "")


def test_names_are_lowercased(tmp_path: Path) -> None:
    domain = load_domain(_write(tmp_path, "d.pddl", TYPED.upper()))
    assert domain.name == "blocks"
    assert list(domain.actions) == ["stack"]
    assert domain.actions["stack"].parameters == (("?x", "block"), ("?y", "block"))
    first = domain.actions["stack"].precondition.children[0]
    assert tuple(first.atom.predicate) == ("clear", "?x")
    problem = load_problem(_write(tmp_path, "p.pddl", PROBLEM.upper()), domain)
    assert problem.init == {("clear", "a"), ("clear", "b")}
    assert _literals(problem.goal) == [("on", "a", "b")]


def test_parameters_keep_their_written_order(tmp_path: Path) -> None:
    text = TYPED.replace("(?x - block ?y - block)", "(?x ?y - block ?z)")
    assert load_domain(_write(tmp_path, "d.pddl", text)).actions["stack"].parameters == (
        ("?x", "block"),
        ("?y", "block"),
        ("?z", "object"),
    )


def test_negative_goals_and_init_literals(tmp_path: Path) -> None:
    text = PROBLEM.replace("(clear b))", "(clear b) (not (on b a)))").replace(
        "(on a b))))", "(on a b) (not (clear b)))))"
    )
    domain = load_domain(_write(tmp_path, "d.pddl", TYPED))
    problem = load_problem(_write(tmp_path, "p.pddl", text), domain)
    assert problem.init == {("clear", "a"), ("clear", "b")}
    assert _literals(problem.goal) == [("on", "a", "b"), ("not", ("clear", "b"))]


def test_goal_is_kept_as_written(tmp_path: Path) -> None:
    domain = load_domain(_write(tmp_path, "d.pddl", TYPED))
    single = PROBLEM.replace("(:goal (and\n    (on a b))))", "(:goal (on a b)))")
    goal = load_problem(_write(tmp_path, "p.pddl", single), domain).goal
    assert isinstance(goal, Lit) and tuple(goal.atom.predicate) == ("on", "a", "b")
    empty = PROBLEM.replace("(:goal (and\n    (on a b))))", "(:goal (and)))")
    goal = load_problem(_write(tmp_path, "p.pddl", empty), domain).goal
    assert isinstance(goal, And) and goal.children == []
    quantified = PROBLEM.replace("(on a b)", "(forall (?x - block) (clear ?x))")
    goal = load_problem(_write(tmp_path, "p.pddl", quantified), domain).goal
    assert goal.children[0].varlist == {"?x": "block"}


def test_constants_and_untyped_objects(tmp_path: Path) -> None:
    text = TYPED.replace("(:predicates", "(:constants floor - table)\n  (:predicates").replace(
        "(clear ?x) (clear ?y))", "(clear ?x) (clear ?y) (clear floor))"
    )
    domain = load_domain(_write(tmp_path, "d.pddl", text))
    assert dict(domain.constants) == {"floor": "table"}
    problem = load_problem(_write(tmp_path, "p.pddl", PROBLEM.replace("t - table", "t")), domain)
    assert dict(problem.objects) == {"floor": "table", "a": "block", "b": "block", "t": "object"}


def test_missing_precondition_and_effect(tmp_path: Path) -> None:
    text = TYPED.replace(
        ":precondition (and (clear ?x) (clear ?y))\n    :effect (and (on ?x ?y) (not (clear ?y)))",
        ":effect ()",
    )
    action = load_domain(_write(tmp_path, "d.pddl", text)).actions["stack"]
    assert action.precondition is None
    assert isinstance(action.effect, EffAnd) and action.effect.children == []


def test_domain_and_problem_are_frozen_and_picklable(tabletop: Domain) -> None:
    problem = load_problem(SALT, tabletop)
    with pytest.raises(TypeError):
        tabletop.types["cup"] = "movable"  # type: ignore[index]
    with pytest.raises(AttributeError):
        tabletop.name = "other"  # type: ignore[misc]
    assert {tabletop: 1, problem: 2}
    copy = pickle.loads(pickle.dumps(problem))
    assert copy.objects == problem.objects and copy.init == problem.init
    assert pickle.loads(pickle.dumps(tabletop)).predicates == tabletop.predicates


# -- make_problem ---------------------------------------------------------------------------------


def test_make_problem_matches_the_parsed_salt_problem(tabletop: Domain) -> None:
    parsed = load_problem(SALT, tabletop)
    made = make_problem(
        tabletop,
        dict(parsed.objects),
        parsed.init,
        [("on", "salt", "container"), ("under", "container", "rack")],
        name="salt-in-container",
    )
    assert isinstance(made, Problem)
    assert made.path is None
    assert made.name == parsed.name and made.domain_name == "tabletop"
    assert made.objects == parsed.objects
    assert made.init == parsed.init
    assert _literals(made.goal) == _literals(parsed.goal)


def test_make_problem_negative_goal_and_case(tabletop: Domain) -> None:
    made = make_problem(
        tabletop,
        {"Table": "table", "salt": "CAN"},
        [("ON", "salt", "table")],
        [("not", ("on", "salt", "table"))],
    )
    assert made.name == "generated"
    assert made.objects == {"table": "table", "salt": "can"}
    assert made.init == {("on", "salt", "table")}
    assert _literals(made.goal) == [("not", ("on", "salt", "table"))]


@pytest.mark.parametrize(
    ("objects", "init", "goal", "names"),
    [
        ({"salt": "cup"}, [], [], ["undefined type 'cup'", "object 'salt'"]),
        (
            {"salt": "can"},
            [("on", "salt", "shelf")],
            [],
            ["undefined object 'shelf'", "(on salt shelf)"],
        ),
        (
            {"salt": "can"},
            [("onn", "salt")],
            [],
            ["undefined predicate 'onn'", "did you mean 'on'"],
        ),
        ({"salt": "can"}, [], [("on", "salt")], ["predicate 'on' takes 2", "(on salt) gives 1"]),
        ({"salt": "can"}, [], [("not", ("under", "salt", "bowl"))], ["undefined object 'bowl'"]),
        ({"salt": "can"}, ["on salt table"], [], ["bad atom 'on salt table'"]),
    ],
)
def test_make_problem_errors(tabletop: Domain, objects, init, goal, names) -> None:
    with pytest.raises(PDDLError) as info:
        make_problem(tabletop, {"table": "table", **objects}, init, goal)
    assert info.value.path is None and info.value.line is None
    for name in names:
        assert name in str(info.value)


def test_make_problem_type_mismatch(tmp_path: Path) -> None:
    domain = load_domain(_write(tmp_path, "d.pddl", TYPED))
    with pytest.raises(PDDLError) as info:
        make_problem(domain, {"a": "block", "t": "table"}, [], [("on", "t", "a")])
    for name in ["(on t a)", "object 't'", "'table'", "'block'"]:
        assert name in str(info.value)


# -- PDDLError ------------------------------------------------------------------------------------


def test_error_formatting() -> None:
    assert str(PDDLError("d.pddl", 3, "bad")) == "d.pddl:3: bad"
    assert str(PDDLError("d.pddl", None, "bad")) == "d.pddl: bad"
    assert str(PDDLError(None, 3, "bad")) == "line 3: bad"
    assert str(PDDLError(None, None, "bad")) == "bad"
    error = PDDLError(Path("d.pddl"), 3, "bad")
    assert (error.path, error.line, error.message) == ("d.pddl", 3, "bad")
    assert isinstance(error, ValueError)
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.path, copy.line, copy.message) == ("d.pddl", 3, "bad")


# -- errors in files ------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.pddl"
    with pytest.raises(PDDLError) as info:
        load_domain(path)
    _assert_located(info.value, path, None, "cannot read")
    with pytest.raises(PDDLError) as info:
        load_domain(tmp_path)
    _assert_located(info.value, tmp_path, None, "cannot read")


@pytest.mark.parametrize("text", ["", "  \n\n", ";; only a comment\n"])
def test_empty_file(tmp_path: Path, text: str) -> None:
    path, error = _domain_error(tmp_path, text)
    _assert_located(error, path, None, "empty")


@pytest.mark.parametrize(
    ("broken", "line", "names"),
    [
        (TYPED.replace(":effect", ":effekt"), 8, ["syntax error", ":effek"]),
        (TYPED.replace("(clear ?x - object)", "(clear ?x - object %)"), 4, ["syntax error", "%"]),
        (TYPED.replace("(:predicates (on", "(:predicates on"), 4, ["syntax error"]),
        (TYPED[:-2], 8, ["syntax error", "end of file"]),
        (TYPED + "(extra)\n", 9, ["syntax error", "'('", "after the end of the domain"]),
    ],
    ids=["bad-keyword", "bad-character", "missing-paren", "unclosed", "trailing-text"],
)
def test_syntax_errors(tmp_path: Path, broken: str, line: int, names: list[str]) -> None:
    path, error = _domain_error(tmp_path, broken)
    _assert_located(error, path, line, *names)


def test_syntax_error_in_problem(tmp_path: Path) -> None:
    path, error = _problem_error(tmp_path, PROBLEM.replace("(clear b))", "(clear b)) (:goal"))
    _assert_located(error, path, 7, "syntax error", "':goal'")


def test_wrong_kind_of_file(tmp_path: Path) -> None:
    path, error = _domain_error(tmp_path, PROBLEM)
    _assert_located(error, path, 1, "problem file", "load_problem")
    domain = load_domain(_write(tmp_path, "d.pddl", TYPED))
    with pytest.raises(PDDLError) as info:
        load_problem(tmp_path / "d.pddl", domain)
    _assert_located(info.value, tmp_path / "d.pddl", 1, "domain file", "load_domain")


@pytest.mark.parametrize(
    ("old", "new", "line", "names"),
    [
        (
            "(clear ?x) (clear ?y))",
            "(clear ?x) (clean ?y))",
            7,
            ["undefined predicate 'clean'", "action 'stack'", "clear, on"],
        ),
        (
            "(not (clear ?y))",
            "(not (free ?y))",
            8,
            ["undefined predicate 'free'", "action 'stack'"],
        ),
        ("(and (on ?x ?y)", "(and (on ?x)", 8, ["predicate 'on' takes 2", "(on ?x) gives 1"]),
        ("(clear ?x) (clear ?y))", "(clear ?x ?y) (clear ?y))", 7, ["'clear' takes 1", "gives 2"]),
        (
            "(clear ?x) (clear ?y))",
            "(clear ?x) (clear ?z))",
            7,
            ["undeclared variable '?z'", "action 'stack'"],
        ),
        ("(not (clear ?y))", "(not (clear ?w))", 8, ["undeclared variable '?w'", "action 'stack'"]),
        ("(clear ?x) (clear ?y))", "(clear ?x) (clear floor))", 7, ["undefined constant 'floor'"]),
        (
            "(?x - block ?y - block)",
            "(?x - block ?y - brick)",
            6,
            ["undefined type 'brick'", "action 'stack'"],
        ),
        (
            "(?x - block ?y - block)",
            "(?x - block ?x - block)",
            6,
            ["variable '?x' is declared twice"],
        ),
        (
            "(clear ?x) (clear ?y))",
            "(clear ?x) (exists (?z - cube) (clear ?z)))",
            7,
            ["undefined type 'cube'"],
        ),
        (
            "(on ?x - block ?y - object)",
            "(on ?x - brick ?y - object)",
            4,
            ["undefined type 'brick'", "predicate 'on'"],
        ),
        (
            "block - object table",
            "block - thing table",
            3,
            ["undefined type 'thing'", ":types declaration of 'block'"],
        ),
        ("block - object table - object", "block - table table - block", 3, ["cycle"]),
        (
            "(clear ?x - object))",
            "(clear ?x - object) (on ?a ?b))",
            4,
            ["predicate 'on' is declared twice"],
        ),
    ],
)
def test_domain_errors(tmp_path: Path, old: str, new: str, line: int, names: list[str]) -> None:
    assert old in TYPED
    path, error = _domain_error(tmp_path, TYPED.replace(old, new))
    _assert_located(error, path, line, *names)


def test_quantified_variables_are_in_scope(tmp_path: Path) -> None:
    text = TYPED.replace(
        "(clear ?x) (clear ?y))",
        "(clear ?x) (forall (?z - block) (not (on ?z ?x))))",
    ).replace("(not (clear ?y))", "(forall (?w - block) (not (on ?w ?y)))")
    load_domain(_write(tmp_path, "d.pddl", text))
    outside = text.replace("(not (on ?z ?x))))", "(not (on ?z ?x))) (clear ?z))")
    path, error = _domain_error(tmp_path, outside)
    _assert_located(error, path, 7, "undeclared variable '?z'")


def test_duplicate_action(tmp_path: Path) -> None:
    action = TYPED[TYPED.index("  (:action") : -2]
    path, error = _domain_error(tmp_path, TYPED[:-2] + "\n" + action + ")\n")
    _assert_located(error, path, 9, "action 'stack' is defined twice", "line 5")


@pytest.mark.parametrize(
    ("old", "new", "line", "names"),
    [
        (
            "  (:action stack",
            "  (:durative-action slide :parameters (?x - block) :duration (= ?duration 1)\n"
            "    :condition (at start (clear ?x)) :effect (at end (clear ?x)))\n  (:action stack",
            5,
            ["durative action 'slide'", "not supported"],
        ),
        (
            "(clear ?x) (clear ?y))",
            "(clear ?x) (> (weight ?x) 1))",
            7,
            ["numeric", "action 'stack'", "not supported"],
        ),
        (
            "(not (clear ?y))",
            "(increase (weight ?x) 1)",
            8,
            ["numeric", "action 'stack'", "not supported"],
        ),
    ],
    ids=["durative", "numeric-condition", "numeric-effect"],
)
def test_unsupported_domain_features(
    tmp_path: Path, old: str, new: str, line: int, names: list[str]
) -> None:
    path, error = _domain_error(tmp_path, TYPED.replace(old, new))
    _assert_located(error, path, line, *names)


@pytest.mark.parametrize(
    ("old", "new", "line", "names"),
    [
        ("(clear b))", "(clear b) (= (weight a) 2))", 6, ["undefined function 'weight'", ":init"]),
        (
            "(clear b))",
            "(clear b) (at 5 (clear a)))",
            6,
            ["timed initial literal", "not supported"],
        ),
        ("(on a b))", "(> (weight a) 1))", 8, ["numeric condition", ":goal", "not supported"]),
        (
            "(on a b))))",
            "(on a b)))\n  (:metric minimize (total-cost)))",
            9,
            [":metric minimize (total-cost)", "declare (:functions (total-cost)"],
        ),
        (
            "(on a b))))",
            "(on a b)))\n  (:metric maximize (total-cost)))",
            9,
            ["metric (:metric maximize (total-cost))", "not supported"],
        ),
    ],
    ids=["undeclared-function", "timed-literal", "numeric-goal", "metric-without-cost",
         "other-metric"],
)
def test_unsupported_problem_features(
    tmp_path: Path, old: str, new: str, line: int, names: list[str]
) -> None:
    path, error = _problem_error(tmp_path, PROBLEM.replace(old, new))
    _assert_located(error, path, line, *names)


def test_problem_for_another_domain(tmp_path: Path) -> None:
    path, error = _problem_error(tmp_path, PROBLEM.replace("(:domain blocks)", "(:domain towers)"))
    domain_path = tmp_path / "d.pddl"
    _assert_located(error, path, 2)
    assert error.message == (
        f"problem {path} is for domain 'towers' but the domain file {domain_path} defines 'blocks'"
    )


@pytest.mark.parametrize(
    ("old", "new", "line", "names"),
    [
        ("(clear b))", "(clear c))", 6, ["undefined object 'c'", ":init", "(clear c)", "a, b, t"]),
        ("(on a b))", "(on a c))", 8, ["undefined object 'c'", ":goal", "(on a c)"]),
        ("(clear b))", "(clean b))", 6, ["undefined predicate 'clean'", ":init", "clear, on"]),
        ("(on a b))", "(under a b))", 8, ["undefined predicate 'under'", ":goal"]),
        ("(clear b))", "(clear a b))", 6, ["predicate 'clear' takes 1", "(clear a b) gives 2"]),
        ("(on a b))", "(on a))", 8, ["predicate 'on' takes 2", "(on a) gives 1"]),
        ("a b - block", "a b - brick", 3, ["undefined type 'brick'", "object 'a'"]),
        ("(on a b))", "(forall (?x - cube) (clear ?x)))", 8, ["undefined type 'cube'", ":goal"]),
        (
            "(on a b))",
            "(forall (?x - block) (clear ?y)))",
            8,
            ["undeclared variable '?y'", ":goal"],
        ),
        ("(clear b))", "(clear b) (on t a))", 6, ["(on t a)", "object 't'", "'table'", "'block'"]),
        ("(on a b))", "(on t a))", 8, ["(on t a)", "object 't'", "'table'", "'block'"]),
        ("t - table)", "t - table a - table)", 3, ["object 'a'", "two types"]),
    ],
)
def test_problem_errors(tmp_path: Path, old: str, new: str, line: int, names: list[str]) -> None:
    assert old in PROBLEM
    path, error = _problem_error(tmp_path, PROBLEM.replace(old, new))
    _assert_located(error, path, line, *names)


def test_typed_objects_in_an_untyped_domain(tmp_path: Path) -> None:
    untyped = "(define (domain u) (:predicates (p ?x)) (:action a :parameters (?x) :effect (p ?x)))"
    domain = load_domain(_write(tmp_path, "u.pddl", untyped))
    assert domain.types == {} and domain.predicates == {"p": (None,)}
    assert domain.actions["a"].parameters == (("?x", None),)
    path = _write(
        tmp_path,
        "p.pddl",
        "(define (problem q) (:domain u)\n(:objects x - thing)\n(:init) (:goal (p x)))",
    )
    with pytest.raises(PDDLError) as info:
        load_problem(path, domain)
    _assert_located(info.value, path, 2, "undefined type 'thing'", "no :types")


# -- pddlpy's own reader as the reference ---------------------------------------------------------


def _shape(node):
    """Return a pddlpy tree as nested tuples of class names and attributes, for comparison."""
    if node is None or isinstance(node, (str, int, float, bool)):
        return node
    if isinstance(node, (list, tuple)):
        return tuple(_shape(item) for item in node)
    if isinstance(node, dict):  # a quantifier's variables; pddlpy leaves untyped ones None
        return tuple((name, t or "object") for name, t in node.items())
    return (type(node).__name__, tuple(sorted((k, _shape(v)) for k, v in vars(node).items())))


def _antlr_tree(path: Path, rule: str):
    """Parse ``path`` with pddlpy's ANTLR grammar; return the tree, or None if it cannot."""
    from antlr4 import CommonTokenStream, InputStream
    from pddlpy.pddlLexer import pddlLexer
    from pddlpy.pddlParser import pddlParser

    lexer = pddlLexer(InputStream(path.read_text().lower()))
    lexer.removeErrorListeners()
    parser = pddlParser(CommonTokenStream(lexer))
    parser.removeErrorListeners()
    tree = getattr(parser, rule)()
    return None if parser.getNumberOfSyntaxErrors() else tree


def _reference_files() -> list:
    root = _benchmarks_dir()
    pairs = [(TABLETOP, path) for path in PROBLEMS]
    one_language = REPO / "tests" / "data" / "one_language"
    pairs += [(TABLETOP, path) for path in sorted(one_language.glob("*.pddl"))]
    if root is not None:
        for domain in sorted(root.glob("**/*domain.pddl")):
            problems = sorted(p for p in domain.parent.glob("*.pddl") if "domain" not in p.name)
            pairs += [(domain, problem) for problem in problems[:2]]
    return [pytest.param(d, p, id=f"{d.parent.name}/{p.name}") for d, p in pairs]


@pytest.mark.parametrize(("domain_path", "problem_path"), _reference_files())
def test_pddlpy_reads_the_same_trees(domain_path: Path, problem_path: Path) -> None:
    from antlr4 import ParseTreeWalker
    from pddlpy.pddl import DomainListener, _build_condition

    domain, problem = load(domain_path, problem_path)
    tree = _antlr_tree(domain_path, "domain")
    if tree is not None:
        listener = DomainListener()
        ParseTreeWalker().walk(listener, tree)
        assert list(listener.operators) == list(domain.actions)
        for name, operator in listener.operators.items():
            action = domain.actions[name]
            assert _shape(operator.precondition_tree) == _shape(action.precondition), name
            if operator.effect_tree is not None:
                assert _shape(operator.effect_tree) == _shape(action.effect), name
    tree = _antlr_tree(problem_path, "problem")
    if tree is not None:
        assert _shape(_build_condition(tree.goal().goalDesc())) == _shape(problem.goal)


# -- bounds: nesting depth -------------------------------------------------------------------------


@pytest.mark.parametrize("depth", [200, 5000, 100_000])
def test_deep_nesting_is_refused_at_its_line(tmp_path: Path, depth: int) -> None:
    from atr_tamp.pddl_text import MAX_DEPTH

    goal = "(not " * depth + "(clear a)" + ")" * depth
    text = PROBLEM.replace("(on a b)", "\n" + goal)
    path, error = _problem_error(tmp_path, text)
    _assert_located(error, path, 9, f"more than {MAX_DEPTH} levels")
    _, error = _domain_error(tmp_path, TYPED.replace("(clear ?x) (clear ?y)", goal))
    assert error.line == 7 and "deep" in error.message


def test_nesting_within_the_limit_is_read_and_planned(tmp_path: Path) -> None:
    from atr_tamp.pddl_text import MAX_DEPTH
    from atr_tamp.planner import plan

    levels = (MAX_DEPTH - 4) // 2  # define, :goal and the atom take the other levels
    goal = "(and (not (not " * (levels // 2) + "(on a b)" + ")))" * (levels // 2)
    domain = load_domain(_write(tmp_path, "d.pddl", TYPED))
    problem = load_problem(_write(tmp_path, "p.pddl", PROBLEM.replace("(on a b)", goal)), domain)
    assert plan(domain, problem).plan == [("stack", "a", "b")]


# -- the rest of the optimal tracks' syntax ------------------------------------------------------

COSTED = """\
(define (domain roads)
  (:requirements :typing :action-costs)
  (:predicates (at ?p - place) (road ?a ?b - place))
  (:types place - object)
  (:functions (total-cost) - number (length ?a ?b - place) - number)
  (:action drive
    :parameters (?a ?b - place)
    :precondition (and (at?a) (road ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (increase (total-cost) (length ?a ?b))))
  (:action fly
    :parameters (?a ?b - place)
    :precondition (at ?a)
    :effect (and (not (at ?a)) (at ?b) (increase (total-cost) 10))))
"""

COSTED_PROBLEM = """\
(define (problem trip) (:domain roads)
  (:metric minimize (total-cost))
  (:goal (at c))
  (:init (at a) (road a b) (road b c) (= (length a b) 2) (= (length b c) 3)
         (= (total-cost) 0))
  (:objects a b c - place))
"""


def test_sections_in_any_order_costs_and_names_before_variables(tmp_path: Path) -> None:
    domain = load_domain(_write(tmp_path, "d.pddl", COSTED))
    assert list(domain.types) == ["object", "place"]
    assert dict(domain.functions) == {"total-cost": (), "length": ("place", "place")}
    assert domain.actions["drive"].cost == ("length", "?a", "?b")
    assert domain.actions["fly"].cost == 10
    assert tuple(domain.actions["drive"].precondition.children[0].atom.predicate) == ("at", "?a")
    problem = load_problem(_write(tmp_path, "p.pddl", COSTED_PROBLEM), domain)
    assert problem.cost_metric
    assert dict(problem.values) == {("length", "a", "b"): 2, ("length", "b", "c"): 3,
                                    ("total-cost",): 0}


def test_either_types_and_a_type_under_two_parents(tmp_path: Path) -> None:
    text = TYPED.replace("(:types block - object table - object)",
                         "(:types block - object table - object slab - block slab - table)")
    text = text.replace("(on ?x - block ?y - object)", "(on ?x - (either block table) ?y)")
    domain = load_domain(_write(tmp_path, "d.pddl", text))
    assert domain.types["slab"] == ("block", "table")
    assert domain.ancestors("slab") == ("block", "table", "object")
    assert domain.is_subtype("slab", "table") and domain.is_subtype("slab", "block")
    assert domain.predicates["on"] == ("(either block table)", "object")
    assert domain.is_subtype("table", "(either block table)")
    assert not domain.is_subtype("object", "(either block table)")
    problem = load_problem(_write(tmp_path, "p.pddl", PROBLEM.replace("t - table", "t - slab")),
                           domain)
    assert problem.objects_of_type(domain, "(either block table)") == ["a", "b", "t"]


@pytest.mark.parametrize(
    ("old", "new", "line", "names"),
    [
        ("(= (length b c) 3)", "(= (length b c) -3)", 4, ["value -3", "non-negative integers"]),
        ("(= (length b c) 3)", "(= (length b c) 1.5)", 4, ["value 1.5", "not supported"]),
        ("(= (length b c) 3)", "(= (width b c) 3)", 4, ["undefined function 'width'"]),
        ("(= (length b c) 3)", "(= (length b) 3)", 4, ["function 'length' takes 2"]),
        ("(:metric minimize (total-cost))", "(:metric minimize (length a b))", 2, ["metric"]),
        ("(:objects a b c - place))", "(:objects a b c - place) (:goal (at a)))", 6,
         ["section :goal is given twice (first at line 3)"]),
    ],
)
def test_cost_errors_in_problems(tmp_path: Path, old, new, line, names) -> None:
    domain = load_domain(_write(tmp_path, "d.pddl", COSTED))
    assert old in COSTED_PROBLEM
    path = _write(tmp_path, "p.pddl", COSTED_PROBLEM.replace(old, new))
    with pytest.raises(PDDLError) as info:
        load_problem(path, domain)
    _assert_located(info.value, path, line, *names)


@pytest.mark.parametrize(
    ("old", "new", "line", "names"),
    [
        ("(increase (total-cost) 10)", "(increase (total-cost) -1)", 13, ["cost '-1'"]),
        ("(increase (total-cost) 10)", "(increase (total-cost) (+ 1 2))", 13,
         ["undefined function '+'"]),
        ("(increase (total-cost) 10)", "(increase (total-cost) 1) (increase (total-cost) 2)",
         13, ["increases (total-cost) twice"]),
        ("(increase (total-cost) 10)", "(when (at ?b) (increase (total-cost) 1))", 13,
         ["under a when or forall", "not supported"]),
        ("(increase (total-cost) 10)", "(decrease (total-cost) 1)", 13,
         ["numeric effect (decrease (total-cost) 1)", "not supported"]),
        ("(increase (total-cost) 10)", "(increase (length ?a ?b) 1)", 13,
         ["numeric effect (increase (length ?a ?b) 1)", "not supported"]),
        ("(total-cost) - number (length", "(length", 9, ["declares no (:functions (total-cost)"]),
        ("(:types place - object)", "(:types place - object) (:types road)", 4,
         ["section :types is given twice"]),
        ("?b - place)", "?b - (either place))", 5, []),
    ],
)
def test_cost_errors_in_domains(tmp_path: Path, old, new, line, names) -> None:
    assert old in COSTED
    text = COSTED.replace(old, new)
    if not names:  # a one-member either is that type
        assert load_domain(_write(tmp_path, "d.pddl", text)).functions["length"][1] == "place"
        return
    path, error = _domain_error(tmp_path, text)
    _assert_located(error, path, line, *names)


def test_a_missing_cost_value_is_reported_when_grounding(tmp_path: Path) -> None:
    from atr_tamp.grounding import ground

    domain = load_domain(_write(tmp_path, "d.pddl", COSTED))
    path = _write(tmp_path, "p.pddl", COSTED_PROBLEM.replace("(= (length b c) 3)", ""))
    with pytest.raises(PDDLError) as info:
        ground(domain, load_problem(path, domain))
    assert info.value.path == str(path)
    assert "the cost (length b c) of (drive b c) is not given in :init" in info.value.message
