from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import BUILTIN_SKILLS, REPO, FakeEntryPoint

from atr_tamp.pddl import load_domain
from atr_tamp.plugin import Outcome
from atr_tamp.skill import REGISTRY, Skill, SkillError, SkillRegistry, get_skill

DOMAIN = load_domain(REPO / "domains" / "tabletop.pddl")


def _primitive(world, arm, i, j, action):
    return Outcome(True, False, np.asarray(action), 0)


def _skill(name="wipe", **changes) -> Skill:
    skill = Skill(name=name, primitive=_primitive, succeeded=lambda before, w, i, j: True,
                  bounds=get_skill("place-onto").bounds,
                  scripted_policy=lambda w, i, j: np.zeros(6))
    return replace(skill, **changes)


def test_builtin_skills_register_through_the_entry_point_group():
    assert set(BUILTIN_SKILLS) <= set(REGISTRY.names())
    REGISTRY.check_domain(DOMAIN, BUILTIN_SKILLS)
    for name in BUILTIN_SKILLS:
        skill = REGISTRY.get(name)
        assert skill.name == name and skill.arity == 2
        assert "atr_tamp_skills" in REGISTRY._origins[name]


def test_fake_entry_points_load_and_check_against_a_domain():
    registry = SkillRegistry()
    registry.load_entry_points([FakeEntryPoint("place-onto", "pkg.mod:skill",
                                               _skill("place-onto"))])
    assert registry.names() == ["place-onto"]
    registry.check_domain(DOMAIN)


def test_entry_point_may_be_a_factory():
    registry = SkillRegistry()
    registry.load_entry_points([FakeEntryPoint("wipe", "pkg.mod:make", lambda: _skill())])
    assert registry.get("wipe").name == "wipe"


@pytest.mark.parametrize("target, message", [
    (ImportError("No module named 'pkg'"), "failed to load: ImportError"),
    (SimpleNamespace(name="wipe"), "not an atr_tamp.plugin.Skill"),
    (_skill(primitive="not callable"), "its primitive is not callable"),
    (_skill(bounds=SimpleNamespace(low=(0,) * 6, high=(1,) * 6)), "6-D ActionBounds"),
    (_skill(name="Wipe It"), "not a lowercase PDDL action name"),
    (_skill(arity=3), "arity is 3"),
    (_skill(name="scrub"), "registered as 'wipe' but its skill is named 'scrub'"),
])
def test_bad_plugins_are_reported_by_name_and_the_others_load(target, message):
    registry = SkillRegistry()
    registry.load_entry_points([FakeEntryPoint("wipe", "badpkg.skills:skill", target),
                                FakeEntryPoint("place-onto", "good.skills:skill",
                                               _skill("place-onto"))])
    assert registry.names() == ["place-onto"]
    failure = registry.failures["wipe"]
    assert "'wipe' (badpkg.skills:skill)" in failure and message in failure
    # Only asking for the broken skill fails, with the reason.
    with pytest.raises(SkillError) as error:
        registry.get("wipe")
    assert str(error.value) == failure


def _empty_registry() -> SkillRegistry:
    registry = SkillRegistry()
    registry.load_entry_points([])
    return registry


def test_two_plugins_cannot_share_a_name():
    registry = _empty_registry()
    registry.register(_skill(), origin="first-plugin")
    with pytest.raises(SkillError, match="first-plugin registered already"):
        registry.register(_skill(), origin="second-plugin")


def test_domain_check_names_missing_actions_and_wrong_arity():
    registry = _empty_registry()
    registry.register(_skill("wipe"))
    with pytest.raises(SkillError, match=r"'wipe' .* has no action in the PDDL domain"):
        registry.check_domain(DOMAIN)
    registry = _empty_registry()
    registry.register(_skill("place-onto"))
    object.__setattr__(registry._skills["place-onto"], "arity", 1)
    with pytest.raises(SkillError, match="takes 1 targets but the action"):
        registry.check_domain(DOMAIN)


def test_unknown_skill_error_lists_the_registered_ones():
    registry = _empty_registry()
    registry.register(_skill())
    with pytest.raises(SkillError, match=r"unknown skill 'mop'; registered skills: wipe"):
        registry.get("mop")


def _fake_world(**types):
    objects = {name: SimpleNamespace(type=type_, size=(0.05, 0.05, 0.1), properties={})
               for name, type_ in types.items()}
    return SimpleNamespace(objects=objects)


def test_execute_validates_the_call_and_clips_the_action():
    world = _fake_world(salt="can", rack="rack")
    skill = _skill("place-onto")
    outcome = skill.execute(world, None, "salt", "rack", np.full(6, 0.05))
    assert outcome.completed and not outcome.clipped
    outcome = skill.execute(world, None, "salt", "table", np.full(6, 5.0))
    assert outcome.clipped and np.all(outcome.action <= np.asarray(skill.bounds.high))
    with pytest.raises(SkillError, match="target j='pan' is not in the world"):
        skill.execute(world, None, "salt", "pan", np.zeros(6))
    with pytest.raises(SkillError, match="must differ"):
        skill.execute(world, None, "salt", "salt", np.zeros(6))
    with pytest.raises(SkillError, match="has 6 numbers"):
        skill.execute(world, None, "salt", "rack", np.zeros(5))
    with pytest.raises(SkillError, match="non-finite"):
        skill.execute(world, None, "salt", "rack", np.array([0, 0, 0, 0, 0, np.nan]))


def test_targets_the_pddl_action_excludes_fail_without_running_the_primitive():
    ran = []
    skill = _skill("pull-with", primitive=lambda *args: ran.append(args))
    # pull-with's ?j is a hook: a rack is not one.
    outcome = skill.execute(_fake_world(salt="can", rack="rack"), None, "salt", "rack",
                            np.zeros(6))
    assert not outcome.completed and "cannot use the rack 'rack' as target j" in outcome.message
    assert ran == []
