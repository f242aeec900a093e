"""The public plugin API: its surface is pinned, versioned, and the plugins use only it."""

import ast

import pytest
from conftest import REPO

import atr_tamp.plugin as plugin

#: The names of plugin API 1.0. Removing or changing one is a new major version; adding
#: one a new minor version (and this list grows with it).
SURFACE_1_0 = sorted([
    "API_VERSION", "APPROACH_HEIGHT", "CARRY_CLEARANCE", "CLEAR_HEIGHT", "CONTACT_SPEED",
    "FINGERTIP_DEPTH", "FINGER_HOLD", "FINGER_REACH", "HAND_CLEARANCE", "HAND_HALF_EXTENTS",
    "HAND_ROOM", "MAX_GRIP_WIDTH", "MIN_PUSH_HEIGHT", "PUSH_REACH", "TABLE_REFERENCE",
    "TIP_RATIO", "WORKSPACE", "ActionBounds", "Arm", "ObjectInfo", "Outcome",
    "PluginAPIError", "PrimitiveRun", "SceneGraph", "Skill", "SkillError", "SkillWorld",
    "Verdict", "Workspace", "above", "carry_height", "carry_yaw", "clearance", "fallen",
    "footprint_distance", "footprint_excess", "footprint_room", "free_table_spot",
    "grasp_yaw", "grip_height", "half_extents", "hand_room", "heading", "hook_grasp_yaw",
    "hook_inner_face", "nearest_wall", "object_reach", "object_yaw", "perceive", "pick",
    "pick_offset", "place", "push_line", "reference_point", "release_height",
    "require_api", "still_moving", "support_top", "tallest", "turned", "upright",
    "within_reach", "workspace_depth",
])


def test_the_surface_is_pinned():
    assert plugin.API_VERSION == "1.0"
    assert sorted(plugin.__all__) == SURFACE_1_0
    for name in SURFACE_1_0:
        assert hasattr(plugin, name), name


def test_the_arm_and_world_handles_hold_no_simulator_client():
    public = {name for cls in (plugin.SkillWorld, plugin.Arm) for name in vars(cls)
              if not name.startswith("_")}
    assert "client" not in public and "robot" not in public
    assert {"frame", "reference_point", "aabb", "settle", "perceive", "objects"} <= (
        public | {"objects"})
    assert {"move_to", "move_linear", "grasp", "release", "open_gripper",
            "close_gripper"} <= public


@pytest.mark.parametrize("version", ["1.0", "1"])
def test_require_api_accepts_what_it_offers(version):
    if version == "1":
        with pytest.raises(ValueError, match="MAJOR.MINOR"):
            plugin.require_api(version)
    else:
        plugin.require_api(version)


@pytest.mark.parametrize("version", ["1.1", "2.0", "0.9"])
def test_require_api_refuses_what_it_does_not_offer(version):
    with pytest.raises(plugin.PluginAPIError, match=f"needs atr-tamp's plugin API {version}"):
        plugin.require_api(version)


def _atr_tamp_imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(
                "atr_tamp"):
            yield node.module
        elif isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names if alias.name.startswith("atr_tamp"))


@pytest.mark.parametrize("path", [*sorted((REPO / "skills").glob("*.py")),
                                  REPO / "examples/plugin_skill/src/atr_push_nextto/__init__.py"],
                         ids=lambda path: path.name if path.name != "__init__.py"
                         else path.parent.name)
def test_plugins_import_only_the_plugin_api(path):
    assert set(_atr_tamp_imports(path)) <= {"atr_tamp.plugin"}, path


def test_no_library_module_names_a_builtin_skill():
    import re

    names = re.compile(r"[\"'](place-onto|place-nextto|push-under|pull-with)[\"']")
    offenders = [str(path.relative_to(REPO)) for path in (REPO / "atr_tamp").rglob("*.py")
                 if names.search(path.read_text())]
    assert offenders == []
