"""atr-tamp: symbolic task planning with learned manipulation skills (Active Task Randomization).

The public surface of the package; everything else is an implementation detail.
"""

from atr_tamp.grounding import StripsTask, ground
from atr_tamp.pddl import Domain, PDDLError, Problem, load, load_domain, load_problem, make_problem
from atr_tamp.planner import PlanResult, plan, plan_task
from atr_tamp.scene_graph import (
    EnvironmentContext,
    SceneGraph,
    SceneGraphError,
    TaskVectorLayout,
    from_pddl_problem,
    to_pddl_problem,
)
from atr_tamp.vocabulary import default_domain_path

__version__ = "0.1.0"

__all__ = [
    "Domain",
    "EnvironmentContext",
    "PDDLError",
    "PlanResult",
    "Problem",
    "SceneGraph",
    "SceneGraphError",
    "StripsTask",
    "TaskVectorLayout",
    "__version__",
    "default_domain_path",
    "from_pddl_problem",
    "ground",
    "load",
    "load_domain",
    "load_problem",
    "make_problem",
    "plan",
    "plan_task",
    "to_pddl_problem",
]
