"""The built-in ``push-under`` skill: push object i from behind until it stands under rack j."""

from pathlib import Path

from atr_tamp.sim.builtin import builtin_skill

#: The skill this plugin registers.
skill = builtin_skill(
    "push-under",
    "Push object i from behind until it stands under rack j.",
    checkpoint=Path(__file__).with_name("push_under.pt"),
)
