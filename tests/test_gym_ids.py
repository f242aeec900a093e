"""Gymnasium ids for every registered skill (atr_tamp.envs)."""

import subprocess
import sys

import gymnasium
import pytest
from conftest import BUILTIN_SKILLS, REPO
from gymnasium.utils.env_checker import check_env

import atr_tamp.envs as envs


def _python(code: str) -> str:
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120, cwd=REPO)
    assert result.returncode == 0, result.stderr
    return result.stdout.strip().splitlines()[-1]


def test_every_builtin_skill_has_an_id():
    assert {envs.env_id(name) for name in BUILTIN_SKILLS} <= set(envs.ENV_IDS)
    assert envs.env_id("place-onto") == "atr_tamp/place-onto-v0"
    for name in BUILTIN_SKILLS:
        assert gymnasium.spec(envs.env_id(name)).kwargs == {"skill": name}


def test_registering_imports_no_simulator_and_atr_tamp_no_gymnasium():
    assert _python("import sys, atr_tamp.envs; print('pybullet' in sys.modules)") == "False"
    assert _python("import sys, atr_tamp; print('gymnasium' in sys.modules)") == "False"


@pytest.mark.parametrize("skill", ["place-onto", "pull-with"])
def test_a_made_env_passes_check_env_and_runs_an_episode(skill):
    env = gymnasium.make(envs.env_id(skill), points_per_object=16)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        observation, info = env.reset(seed=3)
        assert env.observation_space.contains(observation)
        _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert terminated and not truncated and reward in (0.0, 1.0)
    finally:
        env.close()


def test_make_imports_the_module_itself():
    code = ("import gymnasium; env = gymnasium.make('atr_tamp.envs:atr_tamp/push-under-v0', "
            "points_per_object=16); print(type(env.unwrapped).__name__, env.unwrapped.skill)")
    assert _python(code) == "SkillEnv push-under"


def test_a_skill_registered_in_a_script_gets_an_id_on_request():
    try:
        assert envs.register_envs(["place-onto", "made-up"])[1] == "atr_tamp/made-up-v0"
        assert gymnasium.spec("atr_tamp/made-up-v0").kwargs == {"skill": "made-up"}
    finally:
        gymnasium.registry.pop("atr_tamp/made-up-v0", None)
