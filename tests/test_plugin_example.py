"""The worked third-party plugin in examples/plugin_skill, loaded as atr-tamp loads plugins."""

from importlib import metadata

import pytest
from conftest import REPO

from atr_tamp.executor import Executor, goal_atoms, initial_scene
from atr_tamp.pddl import PDDLError, extend_domain, load_problem
from atr_tamp.planner import plan
from atr_tamp.sim.generate import generate_scene
from atr_tamp.skill import ENTRY_POINT_GROUP, SkillRegistry

PLUGIN = REPO / "examples" / "plugin_skill"
PROBLEM = PLUGIN / "src" / "atr_push_nextto" / "problems" / "container_beside_rack.pddl"
TABLETOP = REPO / "domains" / "tabletop.pddl"


def _declared_entry_points() -> list[metadata.EntryPoint]:
    """Read the plugin's own pyproject.toml, as pip would when installing it."""
    tomllib = pytest.importorskip("tomllib")
    project = tomllib.loads((PLUGIN / "pyproject.toml").read_text())["project"]
    declared = project["entry-points"][ENTRY_POINT_GROUP]
    return [metadata.EntryPoint(name, value, ENTRY_POINT_GROUP)
            for name, value in declared.items()]


@pytest.fixture
def registry(monkeypatch) -> SkillRegistry:
    monkeypatch.syspath_prepend(str(PLUGIN / "src"))
    installed = list(metadata.entry_points(group=ENTRY_POINT_GROUP))
    registry = SkillRegistry()
    registry.load_entry_points([*installed, *_declared_entry_points()])
    return registry


def test_the_plugin_registers_a_fifth_skill_with_its_action(registry):
    assert "push-nextto" in registry.names()
    skill = registry.get("push-nextto")
    domain = extend_domain(TABLETOP, [skill.domain])
    assert "push-nextto" in domain.actions and "place-onto" in domain.actions
    registry.check_domain(domain)


def test_the_planner_needs_the_plugin_action(registry):
    domain = extend_domain(TABLETOP, [registry.get("push-nextto").domain])
    problem = load_problem(PROBLEM, domain)
    assert plan(domain, problem).plan == [("push-nextto", "container", "rack")]
    # Without the plugin the container must be unloaded first: a longer plan.
    from atr_tamp.pddl import load

    base_plan = plan(*load(TABLETOP, PROBLEM)).plan
    assert len(base_plan) > 1 and all(step[0] != "push-nextto" for step in base_plan)


def test_the_plugin_skill_executes_in_closed_loop(registry, world):
    domain = extend_domain(TABLETOP, [registry.get("push-nextto").domain])
    problem = load_problem(PROBLEM, domain)
    # The example's scripted push reaches the goal in one skill on 6 of seeds 0-9 (one
    # straight push; on the others the container stops short or turns), so the test
    # asks for one such run among three seeds.
    reasons = []
    for seed in (0, 1, 2):
        world.reset(seed=seed)
        generate_scene(world, initial_scene(problem), world.rng)
        execution = Executor(world, domain, policy="scripted", registry=registry).run(
            goal_atoms(problem))
        actions = [step.action for step in execution.steps]
        if execution.success and actions == [("push-nextto", "container", "rack")]:
            return
        reasons.append((seed, execution.reason, actions))
    pytest.fail(f"no seed reached the goal with one push-nextto: {reasons}")


def test_a_broken_fragment_is_reported_with_its_own_file_and_line(tmp_path):
    fragment = tmp_path / "broken.pddl"
    fragment.write_text("(:action wipe\n  :parameters (?i - movable)\n"
                        "  :precondition (shiny ?i)\n  :effect (clean ?i))\n")
    with pytest.raises(PDDLError) as error:
        extend_domain(TABLETOP, [fragment])
    assert error.value.path == str(fragment) and error.value.line == 3
    assert "shiny" in str(error.value)


def test_the_plugin_ships_a_trained_checkpoint_that_acts(registry, monkeypatch):
    """Trained by atr-train with ATR (examples/plugin_skill/training.yaml, with aids)."""
    from atr_tamp import skill as skill_module
    from atr_tamp.acting import SkillPolicies
    from atr_tamp.sim.env import SkillEnv

    monkeypatch.setattr(skill_module, "REGISTRY", registry)
    skill = registry.get("push-nextto")
    assert skill.checkpoint is not None and skill.checkpoint.is_file()
    policies = SkillPolicies("learned", [skill])
    network = policies.learned["push-nextto"]
    assert "push-nextto" in network.layout.skills
    assert {"name": "p_generator", "value": 0.5} in network.aids
    env = SkillEnv("push-nextto", points_per_object=network.points_per_object,
                   layout=network.layout)
    try:
        successes = 0
        for seed in range(1000, 1010):
            env.reset(seed=seed)
            policies.reseed(seed)
            action = policies(skill, env.world, env.task.i, env.task.j, env.task.env_context)
            successes += env.execute(action)[0]
    finally:
        env.close()
    # On 50 generated tasks it succeeds on 0.72-0.78 (README); on these ten, seeded, on 8.
    assert successes >= 6
