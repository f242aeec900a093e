"""atr-tamp: symbolic task planning with learned manipulation skills (Active Task Randomization).

The public surface of the package; everything else is an implementation detail. The
simulator (``atr_tamp.sim``), the closed-loop executor (``atr_tamp.executor``) and the
learning parts (``atr_tamp.task``, ``atr_tamp.samplers``) are imported on their own, and
the scene-graph and skill names below are imported when first used (they need networkx and
numpy), so that ``import atr_tamp`` and symbolic planning stay light.
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

from atr_tamp.grounding import StripsTask, ground
from atr_tamp.pddl import Domain, PDDLError, Problem, load, load_domain, load_problem, make_problem
from atr_tamp.planner import PlanResult, plan, plan_task
from atr_tamp.vocabulary import default_domain_path

if TYPE_CHECKING:
    from atr_tamp.scene_graph import (
        EnvironmentContext,
        SceneGraph,
        SceneGraphError,
        TaskVectorLayout,
        from_pddl_problem,
        to_pddl_problem,
    )
    from atr_tamp.skill import (
        ActionBounds,
        Skill,
        SkillError,
        SkillRegistry,
        get_skill,
        register_skill,
        skill_names,
    )

#: The names imported on first use, and the module each comes from.
_LAZY = {
    **dict.fromkeys(("EnvironmentContext", "SceneGraph", "SceneGraphError", "TaskVectorLayout",
                     "from_pddl_problem", "to_pddl_problem"), "atr_tamp.scene_graph"),
    **dict.fromkeys(("ActionBounds", "Skill", "SkillError", "SkillRegistry", "get_skill",
                     "register_skill", "skill_names"), "atr_tamp.skill"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'atr_tamp' has no attribute {name!r}")

__version__ = "0.1.0"

__all__ = [
    "ActionBounds",
    "Domain",
    "EnvironmentContext",
    "PDDLError",
    "PlanResult",
    "Problem",
    "SceneGraph",
    "SceneGraphError",
    "Skill",
    "SkillError",
    "SkillRegistry",
    "StripsTask",
    "TaskVectorLayout",
    "__version__",
    "default_domain_path",
    "from_pddl_problem",
    "get_skill",
    "ground",
    "load",
    "load_domain",
    "load_problem",
    "make_problem",
    "plan",
    "plan_task",
    "register_skill",
    "skill_names",
    "to_pddl_problem",
]
