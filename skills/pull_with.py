"""The built-in ``pull-with`` skill: pull object i into the workspace with hook j."""

from pathlib import Path

from atr_tamp.sim.builtin import builtin_skill

#: The skill this plugin registers.
skill = builtin_skill(
    "pull-with",
    "Grasp hook j, put its head beyond object i and pull i into the workspace.",
    checkpoint=Path(__file__).with_name("pull_with.pt"),
)
