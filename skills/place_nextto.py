"""The built-in ``place-nextto`` skill: pick object i and put it on the table next to object j."""

from pathlib import Path

from atr_tamp.sim.builtin import builtin_skill

#: The skill this plugin registers.
skill = builtin_skill(
    "place-nextto",
    "Pick object i and put it on the table next to object j.",
    checkpoint=Path(__file__).with_name("place_nextto.pt"),
)
