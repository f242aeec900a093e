"""The public plugin API of atr-tamp: every name a skill plugin needs, and its version.

A skill plugin imports only from this module. It writes:

* a PDDL action, in a fragment file that extends the tabletop domain (``Skill.domain``);
  the action's parameter types are the skill's target types, and its effect on the
  parameters is the skill's goal (``(on ?i ?j)``; a deleted ``(nextto ?i ?j)``: a goal
  that separates them). A plugin adds actions, not predicates or object types: those
  would need a classifier in perception to be read back from a simulated scene;
* a primitive ``primitive(world, arm, i, j, action) -> Outcome`` that runs the skill's
  motion for a 6-D action ``(p_i, p_j)``, built from the shared motions below on the
  handles it receives (:class:`SkillWorld`, :class:`Arm`: never the simulator itself);
* its :class:`ActionBounds`;
* optionally a success predicate ``succeeded(before, world, i, j) -> bool | Verdict``,
  checked on top of the PDDL effect, which atr-tamp always checks in the perceived
  scene graph together with the physical checks every skill shares (upright objects,
  none fallen off the table, the goal not already holding before);
* optionally a scripted policy ``scripted_policy(world, i, j) -> action``, a heuristic
  that may read the simulator's true object sizes and poses through the handle: an
  oracle, used only for bootstrapping data when a user names it, and in tests;
* optionally a trained checkpoint, shipped in the plugin's package (``Skill.checkpoint``).

Frames: an action's two positions are offsets from the targets' reference points
(:meth:`SkillWorld.reference_point`), and a skill orients its motion by the targets'
frames (:meth:`SkillWorld.frame`). Where those come from (today the simulator's poses,
later perception's estimates) is the handle's business: a plugin that reads them through
the handle keeps working when that changes.

The module carries a version: ``API_VERSION``. A plugin that needs a feature added in a
later version calls :func:`require_api` at import; a major version that differs means
names were removed or changed, and the plugin fails to load with a clear message.
"""

from __future__ import annotations

from atr_tamp.scene_graph import SceneGraph
from atr_tamp.sim.grips import (
    FINGERTIP_DEPTH,
    free_table_spot,
    grip_height,
    half_extents,
    pick_offset,
    release_height,
    support_top,
    workspace_depth,
)
from atr_tamp.sim.handles import Arm, ObjectInfo, SkillWorld
from atr_tamp.sim.layout import WORKSPACE, Workspace
from atr_tamp.sim.motions import (
    APPROACH_HEIGHT,
    CARRY_CLEARANCE,
    CLEAR_HEIGHT,
    CONTACT_SPEED,
    FINGER_HOLD,
    FINGER_REACH,
    HAND_CLEARANCE,
    HAND_ROOM,
    MAX_GRIP_WIDTH,
    MIN_PUSH_HEIGHT,
    PUSH_REACH,
    TABLE_REFERENCE,
    TIP_RATIO,
    Outcome,
    PrimitiveRun,
    above,
    carry_height,
    carry_yaw,
    clearance,
    footprint_room,
    grasp_yaw,
    hand_room,
    heading,
    hook_grasp_yaw,
    hook_inner_face,
    nearest_wall,
    object_reach,
    object_yaw,
    pick,
    place,
    push_line,
    reference_point,
    tallest,
    turned,
    within_reach,
)
from atr_tamp.sim.objects import footprint_distance, footprint_excess
from atr_tamp.sim.success import Verdict, fallen, still_moving, upright
from atr_tamp.sim.world import HAND_HALF_EXTENTS
from atr_tamp.skill import ActionBounds, Skill, SkillError

#: The plugin API's version, ``"MAJOR.MINOR"``: a minor version adds names, a major one
#: removes or changes some.
API_VERSION = "1.0"


class PluginAPIError(ImportError):
    """The installed atr-tamp does not offer the plugin API version a plugin requires."""


def _parse(version: str) -> tuple[int, int]:
    try:
        major, minor = (int(part) for part in version.split("."))
    except ValueError as error:
        raise ValueError(f"a plugin API version is 'MAJOR.MINOR', got {version!r}") from error
    return major, minor


def require_api(version: str) -> None:
    """Fail unless this atr-tamp offers plugin API ``version`` (same major, minor at least).

    Raises:
        PluginAPIError: Naming both versions, when they do not fit.
        ValueError: If ``version`` is not ``"MAJOR.MINOR"``.
    """
    wanted, offered = _parse(version), _parse(API_VERSION)
    if wanted[0] != offered[0] or wanted[1] > offered[1]:
        raise PluginAPIError(f"the plugin needs atr-tamp's plugin API {version}; this "
                             f"atr-tamp offers {API_VERSION}: install an atr-tamp whose "
                             f"plugin API has major version {wanted[0]}")


def perceive(world: SkillWorld) -> SceneGraph:
    """Return the scene graph perceived in ``world``'s current state."""
    return world.perceive()


__all__ = [
    "API_VERSION",
    "APPROACH_HEIGHT",
    "CARRY_CLEARANCE",
    "CLEAR_HEIGHT",
    "CONTACT_SPEED",
    "FINGERTIP_DEPTH",
    "FINGER_HOLD",
    "FINGER_REACH",
    "HAND_CLEARANCE",
    "HAND_HALF_EXTENTS",
    "HAND_ROOM",
    "MAX_GRIP_WIDTH",
    "MIN_PUSH_HEIGHT",
    "PUSH_REACH",
    "TABLE_REFERENCE",
    "TIP_RATIO",
    "WORKSPACE",
    "ActionBounds",
    "Arm",
    "ObjectInfo",
    "Outcome",
    "PluginAPIError",
    "PrimitiveRun",
    "SceneGraph",
    "Skill",
    "SkillError",
    "SkillWorld",
    "Verdict",
    "Workspace",
    "above",
    "carry_height",
    "carry_yaw",
    "clearance",
    "fallen",
    "footprint_distance",
    "footprint_excess",
    "footprint_room",
    "free_table_spot",
    "grasp_yaw",
    "grip_height",
    "half_extents",
    "hand_room",
    "heading",
    "hook_grasp_yaw",
    "hook_inner_face",
    "nearest_wall",
    "object_reach",
    "object_yaw",
    "perceive",
    "pick",
    "pick_offset",
    "place",
    "push_line",
    "reference_point",
    "release_height",
    "require_api",
    "still_moving",
    "support_top",
    "tallest",
    "turned",
    "upright",
    "within_reach",
    "workspace_depth",
]
