"""The built-in ``place-onto`` skill: pick object i and put it on, or into, object j."""

from pathlib import Path

from atr_tamp.sim.builtin import builtin_skill

#: The skill this plugin registers.
skill = builtin_skill(
    "place-onto",
    "Pick object i and put it on, or into, object j.",
    checkpoint=Path(__file__).with_name("place_onto.pt"),
)
