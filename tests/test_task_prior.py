"""The prior p(w): well-formed, seeded, and proposing feasible and infeasible tasks alike."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import BUILTIN_SKILLS

from atr_tamp.scene_graph import SceneGraph, SceneGraphError, TaskVectorLayout
from atr_tamp.sim.generate import InfeasibleScene, check_realisable
from atr_tamp.sim.objects import SIZE_RANGES
from atr_tamp.sim.tasks import SkillTask, applicable
from atr_tamp.task import PRIOR_TYPES, PriorConfig, TaskParams, TaskPrior, to_vectors
from atr_tamp.vocabulary import MOVABLE_TYPES


def _feasible(task: TaskParams) -> bool:
    try:
        check_realisable(task.scene)
    except InfeasibleScene:
        return False
    return applicable(task.scene, task.skill, task.i, task.j)


def test_prior_proposes_feasible_and_infeasible_tasks():
    prior = TaskPrior(np.random.default_rng(0))
    tasks = [prior.sample(BUILTIN_SKILLS[k % len(BUILTIN_SKILLS)]) for k in range(200)]
    feasible = sum(_feasible(task) for task in tasks)
    print(f"feasible {feasible} / infeasible {len(tasks) - feasible} of {len(tasks)}")
    assert feasible > 0
    assert len(tasks) - feasible > 0


def test_samples_are_well_formed_and_round_trip():
    layout = TaskVectorLayout()
    prior = TaskPrior(np.random.default_rng(1), layout=layout)
    for k in range(200):
        skill = BUILTIN_SKILLS[k % len(BUILTIN_SKILLS)]
        task = prior.sample(skill)
        objects = task.objects
        assert 2 <= len(objects) <= 6
        assert objects["table"] == "table"
        assert task.skill_contexts == ((skill, task.i, task.j),)
        assert task.i != task.j and task.i in objects and task.j in objects
        for name, type_ in objects.items():
            low, high = SIZE_RANGES[type_]
            size = task.scene.size(name)
            bounds = zip(size, low, high, strict=True)
            assert all(lo - 1e-9 <= v <= hi + 1e-9 for v, lo, hi in bounds)
            if type_ == "table":
                assert all(not task.scene.targets(r, name) for r in ("on", "under", "nextto"))
                continue
            assert len(task.scene.targets("on", name)) == 1
            assert len(task.scene.targets("under", name)) <= 1
            assert (task.scene.workspace(name) is None) == (type_ not in MOVABLE_TYPES)
        vector = task.to_vector(layout)
        assert vector.shape == (layout.length,)
        assert TaskParams.from_vector(vector, layout) == task
    assert to_vectors([], layout).shape == (0, layout.length)


def test_prior_is_seeded_and_covers_its_space():
    first = TaskPrior(np.random.default_rng(7)).sample_batch("place-onto", 300)
    second = TaskPrior(np.random.default_rng(7)).sample_batch("place-onto", 300)
    assert first == second
    types = {type_ for task in first for type_ in task.objects.values()}
    assert types == {"table", *PRIOR_TYPES}
    assert any(task.i == "table" for task in first)  # nonsense contexts too
    assert {len(task.objects) for task in first} == {2, 3, 4, 5, 6}
    relations = {atom[0] for task in first for atom in task.relations}
    assert {"on", "under", "nextto", "inworkspace", "beyondworkspace"} <= relations
    cameras = {task.env_context.camera_position for task in first}
    assert len(cameras) == len(first)


def test_prior_checks_its_arguments():
    prior = TaskPrior(np.random.default_rng(0))
    with pytest.raises(KeyError, match="known skills"):
        prior.sample("juggle")
    with pytest.raises(ValueError, match="max_objects"):
        TaskPrior(np.random.default_rng(0), PriorConfig(max_objects=9))
    small = TaskPrior(np.random.default_rng(0), PriorConfig(min_objects=3, max_objects=3))
    assert {len(task.objects) for task in small.sample_batch("push-under", 20)} == {3}


def test_task_params_copies_its_scene_and_checks_contexts():
    scene = SceneGraph()
    scene.add_object("table", "table")
    scene.add_object("salt", "can", (0.05, 0.05, 0.1), "inworkspace")
    scene.add_relation("on", "salt", "table")
    task = TaskParams(scene, [("place-onto", "salt", "table")])
    scene.remove_object("salt")
    assert "salt" in task.objects
    assert (task.skill, task.i, task.j) == ("place-onto", "salt", "table")
    skill_task = task.to_skill_task()
    assert isinstance(skill_task, SkillTask) and skill_task.goal == (("on", "salt", "table"),)
    with pytest.raises(SceneGraphError, match="not in the scene"):
        TaskParams(task.scene, (("place-onto", "salt", "milk"),))
    with pytest.raises(ValueError, match="no skill context"):
        _ = TaskParams(task.scene).skill


def test_typed_targets_draw_objects_that_fit_the_skill():
    import numpy as np

    from atr_tamp.task import PriorConfig, TaskPrior

    prior = TaskPrior(np.random.default_rng(0), PriorConfig(typed_targets=True))
    kinds = []
    for _ in range(200):
        task = prior.sample("pull-with")
        objects = task.scene.objects()
        kinds.append((objects[task.i], objects[task.j]))
    with_hook = [pair for pair in kinds if pair[1] == "hook"]
    assert len(with_hook) > 50  # every scene that has a hook gets it as j
    assert all(kind_i not in ("table", "rack") for kind_i, kind_j in with_hook)


@pytest.mark.parametrize("skill", ["place-onto", "pull-with"])
def test_p_generator_mixes_in_feasible_tasks_with_canonical_names(skill):
    layout = TaskVectorLayout()
    prior = TaskPrior(np.random.default_rng(0), PriorConfig(p_generator=1.0), layout)
    for _ in range(5):
        task = prior.sample(skill)
        assert _feasible(task)
        assert set(task.objects) == set(layout.canonical_names(list(task.objects.values())))
        assert TaskParams.from_vector(task.to_vector(layout), layout) == task
    mixed = TaskPrior(np.random.default_rng(0), PriorConfig(p_generator=0.5))
    assert 5 < sum(_feasible(mixed.sample(skill)) for _ in range(30)) < 30


def test_batch_vectors_are_the_batchs_draws_and_their_vectors():
    config = PriorConfig(typed_targets=True, p_generator=0.5)
    tasks = TaskPrior(np.random.default_rng(8), config).sample_batch("push-under", 40)
    again, vectors = TaskPrior(np.random.default_rng(8), config).sample_batch_vectors(
        "push-under", 40)
    assert list(again) == tasks and again[1:3] == tasks[1:3] and len(again) == 40
    np.testing.assert_array_equal(vectors, to_vectors(tasks))
    assert 5 < sum(_feasible(task) for task in tasks) < 40  # both kinds of draw
    with pytest.raises(KeyError, match="unknown skill"):
        TaskPrior(np.random.default_rng(8), config).sample_batch_vectors("fly", 2)


def _generated_push_under_tasks(seed: int, **chances: float | None) -> list[TaskParams]:
    """Return 20 push-under draws of the evaluation generator with the given chances."""
    prior = TaskPrior(np.random.default_rng(seed), PriorConfig(p_generator=1.0, **chances))
    tasks = [prior.sample("push-under") for _ in range(20)]
    assert all(_feasible(task) for task in tasks)
    return tasks


def test_generator_container_chance_sets_how_often_a_feasible_scene_holds_a_container():
    def containers(chance):
        tasks = _generated_push_under_tasks(1, generator_container_chance=chance)
        return sum("container" in task.objects.values() for task in tasks)

    assert containers(0.0) == 0
    assert containers(1.0) == 20
    assert 0 < containers(None) < 10


def test_generator_beside_rack_chance_puts_an_object_next_to_the_rack():
    def beside_rack(chance):
        tasks = _generated_push_under_tasks(2, generator_beside_rack_chance=chance)
        return sum(any(task.objects[b] == "rack" for _, _, b in task.scene.relations("nextto"))
                   for task in tasks)

    assert beside_rack(None) == beside_rack(0.0) == 0
    assert beside_rack(1.0) == 20
    assert 5 < beside_rack(0.5) < 15


def test_the_generator_s_tasks_have_the_prior_s_environment_contexts():
    """Its camera and noise come from the prior's distribution, so they reveal nothing."""
    from atr_tamp.scene_graph import EnvironmentContext

    layout = TaskVectorLayout()
    env = layout.ranges()["environment"]

    def contexts(p_generator: float) -> np.ndarray:
        prior = TaskPrior(np.random.default_rng(5), PriorConfig(p_generator=p_generator))
        return np.array([prior.sample("place-onto").to_vector(layout)[env]
                         for _ in range(200)])

    generated, prior = contexts(1.0), contexts(0.0)
    default_target = np.asarray(EnvironmentContext().camera_target)
    # The generator's own camera target never moves; here every target is jittered.
    assert not np.any(np.all(np.isclose(generated[:, 3:6], default_target), axis=1))
    assert np.allclose(generated.mean(0), prior.mean(0), atol=0.01)
    assert np.allclose(generated.std(0), prior.std(0), atol=0.01)


@pytest.mark.parametrize("skill", ["pull-with", "push-under"])
def test_applicable_targets_draw_only_tasks_the_skill_applies_to(skill):
    plain = TaskPrior(np.random.default_rng(3))
    conditioned = TaskPrior(np.random.default_rng(3), PriorConfig(applicable_targets=True))
    plain_tasks = [plain.sample(skill) for _ in range(60)]
    tasks = [conditioned.sample(skill) for _ in range(60)]
    assert sum(applicable(t.scene, skill, t.i, t.j) for t in plain_tasks) < 20
    assert all(applicable(t.scene, skill, t.i, t.j) for t in tasks)
    assert len({t.to_vector().tobytes() for t in tasks}) == 60  # still a spread of scenes
    again = TaskPrior(np.random.default_rng(3), PriorConfig(applicable_targets=True))
    assert [again.sample(skill) for _ in range(60)] == tasks  # seeded
    # Some are still physically unbuildable: that stays the sampler's to learn.
    assert 0 < sum(_feasible(t) for t in tasks) < 60


@pytest.mark.parametrize("skill", BUILTIN_SKILLS)
def test_the_cheap_applicability_check_never_rules_out_a_scene_the_action_applies_in(skill):
    """``may_apply`` skips grounding only where the full grounding finds no pair."""
    from atr_tamp.grounding import applicable_groundings
    from atr_tamp.pddl import make_problem
    from atr_tamp.skill_action import skill_action

    action = skill_action(skill)
    prior = TaskPrior(np.random.default_rng(5))
    ruled_out = applying = 0
    for _ in range(300):
        scene, _, _ = prior._scene()
        objects, facts = scene.objects(), scene.to_propositions()
        problem = make_problem(action.domain, objects, facts, sorted(facts)[:1])
        direct = sorted((args[0], args[1])
                        for args in applicable_groundings(action.domain, problem, skill))
        assert action.applicable_actions(scene) == direct
        if not action.may_apply(objects, facts):
            ruled_out += 1
            assert direct == []
        applying += bool(direct)
    assert applying > 0
    if action.required_types or action.target_facts:
        assert ruled_out > 0


@pytest.mark.parametrize("skill", ["pull-with", "push-under"])
def test_a_drawn_plan_states_the_facts_of_the_scene_it_builds(skill):
    from atr_tamp.skill_action import skill_action

    prior = TaskPrior(np.random.default_rng(7), PriorConfig(applicable_targets=True))
    action = skill_action(skill)
    applying = 0
    for _ in range(300):
        plan = prior._scene_plan()
        scene = plan.build()
        assert plan.facts == scene.to_propositions() and plan.objects == scene.objects()
        assert scene.sizes() == dict(zip(plan.names, plan.sizes, strict=True))
        pairs = action.applicable_pairs(plan.objects, plan.facts)
        assert pairs == action.applicable_actions(scene)
        applying += bool(pairs)
    assert 0 < applying < 300  # both kinds of scene were checked
