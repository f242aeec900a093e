"""Round trips and errors of atr_tamp.scene_graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atr_tamp.scene_graph import (
    EnvironmentContext,
    SceneGraph,
    SceneGraphError,
    TaskVectorLayout,
    from_pddl_problem,
    to_pddl_problem,
)
from atr_tamp.vocabulary import (
    OBJECT_TYPES,
    PREDICATE_ARITY,
    RELATIONS,
    WORKSPACE_FACTS,
)

REPO = Path(__file__).resolve().parent.parent
SALT_PROBLEM = REPO / "problems" / "salt_in_container.pddl"

FAST = settings(max_examples=60, deadline=None, derandomize=True, database=None)

NAMES = ["salt", "sugar", "milk", "hook", "rack", "bowl", "cream-box", "can_2", "a", "z9"]
NON_TABLE_TYPES = [t for t in OBJECT_TYPES if t != "table"]

# Any finite float64 survives every encoding exactly; sizes are lengths, so >= 0.
lengths = st.floats(min_value=0.0, max_value=2.0, allow_nan=False, allow_infinity=False)
sizes = st.none() | st.tuples(lengths, lengths, lengths)
coordinates = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False, allow_infinity=False)


@st.composite
def scene_graphs(draw, max_extra: int = 5, one_support: bool = True) -> SceneGraph:
    """Draw a table plus up to ``max_extra`` objects with random relations.

    With ``one_support`` each object is ``on`` at most one and ``under`` at most one
    object, as the task vector requires; without it any relations are drawn.
    """
    names = draw(st.lists(st.sampled_from(NAMES), max_size=max_extra, unique=True))
    graph = SceneGraph()
    graph.add_object("table", "table", draw(sizes))
    for name in names:
        type_ = draw(st.sampled_from(NON_TABLE_TYPES))
        workspace = draw(st.sampled_from([None, *WORKSPACE_FACTS]))
        graph.add_object(name, type_, draw(sizes), workspace)
    everything = ["table", *names]
    for a in everything:
        others = [b for b in everything if b != a]
        if not others:
            continue
        for relation in RELATIONS:
            if one_support and relation in ("on", "under"):
                targets = draw(st.lists(st.sampled_from(others), max_size=1))
            else:
                targets = draw(st.lists(st.sampled_from(others), unique=True))
            for b in targets:
                graph.add_relation(relation, a, b)
    return graph


def atoms_over(objects: list[str]) -> st.SearchStrategy[tuple[str, ...]]:
    """Draw well-formed ground atoms over ``objects``."""
    unary = st.tuples(st.sampled_from(WORKSPACE_FACTS), st.sampled_from(objects))
    pairs = [(a, b) for a in objects for b in objects if a != b]
    if not pairs:
        return unary
    binary = st.builds(
        lambda relation, pair: (relation, *pair),
        st.sampled_from(RELATIONS),
        st.sampled_from(pairs),
    )
    return unary | binary


# The target is offset from the position so that the two always differ.
environments = st.builds(
    lambda position, offset, noise: EnvironmentContext(
        position, tuple(p + o for p, o in zip(position, offset, strict=True)), noise
    ),
    st.tuples(coordinates, coordinates, coordinates),
    st.tuples(st.floats(0.1, 2.0), coordinates, coordinates),
    st.floats(min_value=0.0, max_value=0.05, allow_nan=False),
)


@st.composite
def tasks(draw, layout: TaskVectorLayout):
    graph = draw(scene_graphs(max_extra=layout.max_objects - 1))
    names = list(graph.objects())
    context = st.tuples(
        st.sampled_from(layout.skills), st.sampled_from(names), st.sampled_from(names)
    )
    contexts = draw(st.lists(context, max_size=layout.max_skill_contexts))
    return graph, contexts, draw(environments)


def salt_scene(rack_size: tuple[float, float, float] | None = None,
               container_size: tuple[float, float, float] | None = None) -> SceneGraph:
    graph = SceneGraph()
    graph.add_object("table", "table")
    graph.add_object("rack", "rack", rack_size)
    graph.add_object("container", "container", container_size, workspace="inworkspace")
    graph.add_object("hook", "hook", workspace="inworkspace")
    graph.add_object("salt", "can", workspace="beyondworkspace")
    for obj in ("rack", "container", "hook", "salt"):
        graph.add_relation("on", obj, "table")
    return graph


# ------------------------------------------------------------------ round trips


@FAST
@given(scene_graphs(one_support=False))
def test_propositions_round_trip(graph: SceneGraph) -> None:
    atoms = graph.to_propositions()
    assert all(len(atom) == PREDICATE_ARITY[atom[0]] + 1 for atom in atoms)
    rebuilt = SceneGraph.from_propositions(graph.objects(), atoms, graph.sizes())
    assert rebuilt == graph
    assert rebuilt.to_propositions() == atoms


@FAST
@given(st.data())
def test_pddl_round_trip_with_goal_atoms(data: st.DataObject) -> None:
    start = data.draw(scene_graphs(one_support=False))
    goal = data.draw(st.frozensets(atoms_over(list(start.objects())), max_size=6))
    text = to_pddl_problem(start, goal, name="random-task")
    parsed = from_pddl_problem(text)
    assert parsed.start == start
    assert parsed.goal == goal
    assert parsed.name == "random-task"
    # Written text is canonical: writing the parsed problem again gives the same text.
    assert to_pddl_problem(parsed.start, parsed.goal, name=parsed.name) == text


@FAST
@given(st.data())
def test_pddl_round_trip_with_goal_graph(data: st.DataObject) -> None:
    start = data.draw(scene_graphs())
    goal = SceneGraph()
    for name, type_ in start.objects().items():
        goal.add_object(name, type_)
    for atom in data.draw(st.frozensets(atoms_over(list(start.objects())), max_size=4)):
        if atom[0] in WORKSPACE_FACTS:
            goal.set_workspace(atom[1], atom[0])
        else:
            goal.add_relation(*atom)
    start_copy, goal_atoms, name = from_pddl_problem(to_pddl_problem(start, goal))
    assert start_copy == start
    assert goal_atoms == goal.to_propositions()
    assert name == "task"


@pytest.mark.parametrize(
    "layout",
    [TaskVectorLayout(), TaskVectorLayout(max_skill_contexts=3), TaskVectorLayout(max_objects=4)],
    ids=["default", "three-contexts", "four-slots"],
)
def test_vector_round_trip(layout: TaskVectorLayout) -> None:
    @FAST
    @given(tasks(layout))
    def check(task) -> None:
        graph, contexts, env = task
        vector = layout.encode(graph, contexts, env)
        assert vector.dtype == np.float64
        assert vector.shape == (layout.length,)
        order = layout.slot_order(graph)
        assert order[0] == "table"
        decoded, decoded_contexts, decoded_env = layout.decode(vector, names=order)
        assert decoded == graph
        assert decoded_contexts == tuple(tuple(c) for c in contexts)
        assert decoded_env == env
        # Canonical names sort in slot order, so they encode to the same vector.
        canonical, canonical_contexts, _ = layout.decode(vector)
        assert np.array_equal(layout.encode(canonical, canonical_contexts, env), vector)
        assert len(canonical) == len(graph)

    check()


@FAST
@given(tasks(TaskVectorLayout(max_skill_contexts=2)))
def test_vector_length_and_scene_prefix(task) -> None:
    graph, contexts, env = task
    layout = TaskVectorLayout(max_skill_contexts=2)
    assert layout.length == 54 + 3 * 2 + 7
    assert TaskVectorLayout().length == 54 + 3 + 7
    vector = layout.encode(graph, contexts, env)
    bare = TaskVectorLayout(max_skill_contexts=0).encode(graph)
    assert bare.shape == (54 + 7,)
    # The scene part is the first 54 numbers whatever the contexts and environment.
    assert np.array_equal(vector[:54], bare[:54])
    assert np.array_equal(vector[:54], TaskVectorLayout().encode(graph)[:54])
    assert int(vector[:6].sum()) == len(graph)


def test_ranges_tile_the_vector() -> None:
    layout = TaskVectorLayout()
    ranges = layout.ranges()
    assert ranges["presence"] == slice(0, 6)
    assert ranges["size"] == slice(12, 30)
    assert ranges["nextto"] == slice(48, 54)
    assert ranges["skill_contexts"] == slice(54, 57)
    assert ranges["environment"] == slice(57, 64)
    covered = [i for block in ranges.values() for i in range(block.start, block.stop)]
    assert covered == list(range(layout.length))


# --------------------------------------------------------------------- the salt task


def test_salt_scene_matches_problem_file() -> None:
    start, goal, name = from_pddl_problem(SALT_PROBLEM.read_text(), str(SALT_PROBLEM))
    assert name == "salt-in-container"
    assert salt_scene().to_propositions() == start.to_propositions()
    # The file sizes its rack and container (``;; size`` comments); the rest keep their
    # defaults.
    assert start.sizes() == {"rack": (0.22, 0.40, 0.18), "container": (0.16, 0.16, 0.11)}
    assert salt_scene(rack_size=(0.22, 0.40, 0.18), container_size=(0.16, 0.16, 0.11)) == start
    assert goal == {("on", "salt", "container"), ("under", "container", "rack")}


def test_salt_scene_vector() -> None:
    layout = TaskVectorLayout()
    graph = salt_scene()
    assert layout.slot_order(graph) == ["table", "rack", "container", "hook", "salt"]
    vector = layout.encode(graph, [("pull-with", "salt", "hook")])
    assert vector[0:6].tolist() == [1, 1, 1, 1, 1, 0]
    assert vector[6:12].tolist() == [0, 1, 2, 3, 5, 0]
    assert vector[12:30].tolist() == [0.0] * 18
    assert vector[30:36].tolist() == [0, 0, 1, 1, 2, 0]
    assert vector[36:42].tolist() == [0, 1, 1, 1, 1, 0]
    assert vector[42:54].tolist() == [0] * 12
    assert vector[54:57].tolist() == [layout.skills.index("pull-with") + 1, 4, 3]
    assert vector[57:64].tolist() == [1.35, 0.0, 0.85, 0.45, 0.0, 0.0, 0.0]


def test_sizes_travel_in_pddl_comments() -> None:
    graph = salt_scene()
    graph.remove_object("salt")
    graph.add_object("salt", "can", (0.05, 0.05, 0.1), "beyondworkspace")
    text = to_pddl_problem(graph, [("on", "salt", "container")], name="sized")
    assert ";; size salt 0.05 0.05 0.1" in text
    assert from_pddl_problem(text).start.size("salt") == (0.05, 0.05, 0.1)


def test_reader_accepts_comments_and_case() -> None:
    text = """
    ; a comment (with parentheses)
    (DEFINE (PROBLEM Mixed-Case) ; trailing comment
      (:Domain TableTop)
      (:objects Table - TABLE  Milk Sugar - Box)
      (:init (ON milk table) (on sugar table) (InWorkspace milk))
      (:goal (NextTo Milk Sugar)))
    ;; SIZE milk 0.1 0.1 0.2
    """
    start, goal, name = from_pddl_problem(text)
    assert name == "mixed-case"
    assert start.objects() == {"table": "table", "milk": "box", "sugar": "box"}
    assert start.has("on", "milk", "table")
    assert start.workspace("milk") == "inworkspace"
    assert start.size("milk") == (0.1, 0.1, 0.2)
    assert goal == {("nextto", "milk", "sugar")}


def test_goal_literals_and_conditions_are_read_and_written_back() -> None:
    text = """(define (problem apart) (:domain tabletop)
      (:objects table - table milk sugar - box rack - rack)
      (:init (on milk table) (on sugar table) (on rack table) (nextto milk sugar)
             (not (on milk sugar)) (inworkspace rack))
      (:goal (and (on milk table) (and (not (nextto milk sugar)))
                  (or (on sugar milk) (Exists (?b - box) (on ?b rack)))
                  (imply (on sugar milk) (inworkspace milk)) (not (or (under milk rack))))))"""
    start, goal, name = from_pddl_problem(text)
    # As a set the goal holds the positive atoms, which single-atom callers look up.
    assert goal == {("on", "milk", "table")} and ("on", "milk", "table") in goal
    assert goal.negated == {("nextto", "milk", "sugar")}
    assert goal.conditions == ("(or (on sugar milk) (exists (?b - box) (on ?b rack)))",
                               "(imply (on sugar milk) (inworkspace milk))",
                               "(not (or (under milk rack)))")
    assert not goal.is_conjunction_of_literals
    # A negated init literal states what the closed world assumes: it is dropped.
    assert not start.has("on", "milk", "sugar")
    # A fixed object's workspace fact is kept in the scene's propositions.
    assert ("inworkspace", "rack") in start.to_propositions()
    written = to_pddl_problem(start, goal, name=name)
    assert "    (not (nextto milk sugar))\n" in written
    again = from_pddl_problem(written)
    assert again.start == start and again.goal == goal
    assert again.goal.negated == goal.negated and again.goal.conditions == goal.conditions
    assert to_pddl_problem(again.start, again.goal, name=name) == written


def test_negated_goal_atoms_round_trip_as_not_tuples() -> None:
    start = salt_scene()
    goal = [("on", "salt", "container"), ("not", ("on", "salt", "table"))]
    parsed = from_pddl_problem(to_pddl_problem(start, goal, name="negated"))
    assert parsed.goal == {("on", "salt", "container")}
    assert parsed.goal.negated == {("on", "salt", "table")}
    assert parsed.goal.literals == (("on", "salt", "container"),
                                    ("not", ("on", "salt", "table")))
    assert parsed.goal.is_conjunction_of_literals
    with pytest.raises(SceneGraphError, match="unknown object 'pepper'"):
        to_pddl_problem(start, [("not", ("on", "pepper", "table"))])


def test_fixed_objects_workspace_facts_survive_pddl_and_the_task_vector() -> None:
    graph = salt_scene()
    graph.set_workspace("rack", "beyondworkspace")
    graph.set_workspace("table", "inworkspace")
    parsed = from_pddl_problem(to_pddl_problem(graph, [("on", "salt", "container")]))
    assert parsed.start == graph
    assert {("beyondworkspace", "rack"), ("inworkspace", "table")} <= \
        parsed.start.to_propositions()
    layout = TaskVectorLayout()
    vector = layout.encode(parsed.start)
    assert vector[30:32].tolist() == [1, 2]  # table in, rack beyond the workspace
    assert layout.decode(vector, names=layout.slot_order(graph))[0] == graph


# ---------------------------------------------------------------------- graph API


def test_graph_basics() -> None:
    graph = salt_scene()
    assert len(graph) == 5 and "salt" in graph and "pepper" not in graph
    assert graph.has("on", "salt", "table") and not graph.has("on", "table", "salt")
    assert graph.has("beyondworkspace", "salt") and not graph.has("inworkspace", "salt")
    assert not graph.has("on", "pepper", "table")
    graph.add_relation("nextto", "salt", "hook")
    graph.add_relation("on", "salt", "hook")
    assert graph.targets("on", "salt") == ("hook", "table")
    assert graph.to_networkx().edges["salt", "hook"]["relations"] == {"nextto", "on"}
    copy = graph.copy()
    graph.remove_relation("on", "salt", "hook")
    assert copy != graph and copy.has("on", "salt", "hook")
    graph.remove_relation("nextto", "salt", "hook")
    assert not graph.to_networkx().has_edge("salt", "hook")
    assert graph == salt_scene()
    assert "salt - can" in repr(graph) and "(on salt table)" in repr(graph)
    graph.add_object("box", "box", (0.0, 0.0, 0.0))
    assert graph.size("box") is None


def test_equality_includes_sizes() -> None:
    a, b = SceneGraph(), SceneGraph()
    a.add_object("table", "table", (1.0, 1.0, 0.1))
    b.add_object("table", "table", (1.0, 1.0, 0.2))
    assert a != b


# --------------------------------------------------------------------------- errors


def test_error_is_value_error() -> None:
    assert issubclass(SceneGraphError, ValueError)


def test_seven_objects_do_not_fit() -> None:
    graph = SceneGraph()
    graph.add_object("table", "table")
    for k in range(6):
        graph.add_object(f"box{k}", "box")
    with pytest.raises(SceneGraphError, match=r"7 objects.*at most 6"):
        TaskVectorLayout().encode(graph)


def test_unknown_type_names_object_type_and_known_types() -> None:
    with pytest.raises(SceneGraphError) as error:
        SceneGraph().add_object("salt", "bottle")
    message = str(error.value)
    assert "'salt'" in message and "'bottle'" in message
    assert all(type_ in message for type_ in OBJECT_TYPES)


def test_unknown_relation_lists_known_relations() -> None:
    graph = salt_scene()
    with pytest.raises(SceneGraphError, match="'inside'.*on, under, nextto"):
        graph.add_relation("inside", "salt", "container")
    with pytest.raises(SceneGraphError, match="unknown predicate 'inside'"):
        SceneGraph.from_propositions({"salt": "can"}, [("inside", "salt")])


def test_relation_on_unknown_object() -> None:
    with pytest.raises(SceneGraphError, match="unknown object 'tabel'"):
        salt_scene().add_relation("on", "salt", "tabel")


def test_two_on_targets_cannot_be_encoded() -> None:
    graph = salt_scene()
    graph.add_relation("on", "salt", "container")
    with pytest.raises(SceneGraphError, match=r"'salt' is on 2 objects \(container, table\)"):
        TaskVectorLayout().encode(graph)


def test_encode_errors() -> None:
    layout = TaskVectorLayout()
    no_table = SceneGraph()
    no_table.add_object("salt", "can")
    with pytest.raises(SceneGraphError, match="no table"):
        layout.encode(no_table)
    with pytest.raises(SceneGraphError, match="unknown skill 'juggle'.*place-onto"):
        layout.encode(salt_scene(), [("juggle", "salt", "hook")])
    with pytest.raises(SceneGraphError, match="'pepper'"):
        layout.encode(salt_scene(), [("pull-with", "pepper", "hook")])
    with pytest.raises(SceneGraphError, match="at most 1"):
        layout.encode(salt_scene(), [("pull-with", "salt", "hook")] * 2)


def test_decode_rejects_malformed_vectors() -> None:
    layout = TaskVectorLayout()
    vector = layout.encode(salt_scene())
    with pytest.raises(SceneGraphError, match="shape"):
        layout.decode(vector[:-1])
    bad = vector.copy()
    bad[36 + 1] = 6  # rack on the empty slot 5
    with pytest.raises(SceneGraphError, match="not occupied"):
        layout.decode(bad)
    bad = vector.copy()
    bad[6 + 1] = 0.5
    with pytest.raises(SceneGraphError, match="whole number"):
        layout.decode(bad)
    with pytest.raises(SceneGraphError, match="2 names given for 5"):
        layout.decode(vector, names=["a", "b"])


def test_other_errors() -> None:
    with pytest.raises(SceneGraphError, match="both inworkspace and beyondworkspace"):
        SceneGraph.from_propositions(
            {"salt": "can"}, [("inworkspace", "salt"), ("beyondworkspace", "salt")]
        )
    with pytest.raises(SceneGraphError, match="already in the scene"):
        salt_scene().add_object("salt", "can")
    with pytest.raises(SceneGraphError, match="lowercase"):
        SceneGraph().add_object("Salt", "can")
    with pytest.raises(SceneGraphError, match="invalid size"):
        SceneGraph().add_object("salt", "can", (0.1, -0.1, 0.1))
    with pytest.raises(SceneGraphError, match="'pepper' is not in the start scene"):
        goal = SceneGraph()
        goal.add_object("pepper", "can")
        to_pddl_problem(salt_scene(), goal)
    with pytest.raises(SceneGraphError, match="must differ"):
        EnvironmentContext((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("(define (problem p) (:domain d) (:init) (:goal (and))", r"<pddl>:1: '\(' is never"),
        ("(define (problem p)\n (:domain d) (:init)) (:goal (and)))", r"<pddl>:2: unexpected"),
        (
            "(define (problem p) (:domain d)\n(:objects a - bottle) (:init) (:goal (and)))",
            r"<pddl>:2: .*unknown type 'bottle'",
        ),
        (
            "(define (problem p) (:domain d) (:objects a - can)\n(:init (in a)) (:goal (and)))",
            r"<pddl>:2: unknown predicate 'in'",
        ),
        (
            "(define (problem p) (:domain d) (:objects a - can)\n"
            "(:init (or (inworkspace a))) (:goal (and)))",
            r"<pddl>:2: \(or \.\.\.\) in :init: an initial state is a list of ground atoms",
        ),
        (
            "(define (problem p) (:domain d) (:objects a - can) (:init)\n"
            "(:goal (or (inworkspace a) (in a))))",
            r"<pddl>:2: unknown predicate 'in' in \(in a\)",
        ),
        (
            "(define (problem p) (:domain d) (:objects a - can) (:init)\n"
            "(:goal (exists (?x - box) (on ?x ?y))))",
            r"<pddl>:2: \(on \?x \?y\) uses variable '\?y', which no exists or forall binds",
        ),
        (
            "(define (problem p) (:domain d) (:objects a - can) (:init)\n"
            "(:goal (imply (inworkspace a))))",
            r"<pddl>:2: \(imply \.\.\.\) takes 2 argument\(s\), got 1",
        ),
        (
            "(define (problem p) (:domain d) (:objects a - can) (:init)\n"
            "(:goal (not (on a pepper))))",
            r"<pddl>:2: .*unknown object 'pepper'",
        ),
        ("(define (problem p) (:domain d) (:init))", r"missing \(:goal"),
        (
            "(define (problem p) (:domain d) (:init) (:goal (and)))\n;; size b 1 2 3",
            r"<pddl>:2: size comment for unknown object 'b'",
        ),
    ],
)
def test_pddl_reader_errors(text: str, message: str) -> None:
    with pytest.raises(SceneGraphError, match=message):
        from_pddl_problem(text)
