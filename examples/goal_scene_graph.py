"""Solve a task given as start and goal scene graphs, without writing PDDL.

Run:  python examples/goal_scene_graph.py [--simulate]

The start scene has a yogurt and a milk box, a container and a rack on the table; the
goal graph asks for the yogurt on the rack and the milk next to the container. The
script plans symbolically and, with --simulate, runs the closed loop in PyBullet with
the scripted skills.
"""

import argparse

from atr_tamp import SceneGraph, load_domain, make_problem, plan
from atr_tamp.vocabulary import default_domain_path


def build_start() -> SceneGraph:
    """Return the start scene: table, rack, container and two boxes, all reachable."""
    start = SceneGraph()
    start.add_object("table", "table")
    start.add_object("rack", "rack")
    start.add_object("container", "container", workspace="inworkspace")
    start.add_object("yogurt", "box", size=(0.06, 0.06, 0.07), workspace="inworkspace")
    start.add_object("milk", "box", size=(0.06, 0.06, 0.095), workspace="inworkspace")
    for name in ("rack", "container", "yogurt", "milk"):
        start.add_relation("on", name, "table")
    return start


def build_goal(start: SceneGraph) -> SceneGraph:
    """Return the goal graph: the same objects, with only the relations asked for."""
    goal = SceneGraph()
    for name, type_ in start.objects().items():
        goal.add_object(name, type_)
    goal.add_relation("on", "yogurt", "rack")
    goal.add_relation("nextto", "milk", "container")
    return goal


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--simulate", action="store_true", help="also execute in PyBullet")
    args = parser.parse_args()
    start = build_start()
    goal = build_goal(start)
    domain = load_domain(default_domain_path())
    problem = make_problem(domain, start.objects(), start.to_propositions(),
                           goal.to_propositions(), name="yogurt-on-rack")
    result = plan(domain, problem)
    print("plan:", ", ".join(f"{a}({', '.join(args_)})" for a, *args_ in result.plan))
    if args.simulate:
        from atr_tamp.executor import execute_problem

        execution, _ = execute_problem(domain, problem, sizes=start.sizes(), policy="scripted")
        for step in execution.steps:
            print(f"  {step.action[0]}({step.action[1]}, {step.action[2]}):",
                  "success" if step.success else "failure")
        print("goal reached" if execution.success else f"goal not reached: {execution.reason}")


if __name__ == "__main__":
    main()
