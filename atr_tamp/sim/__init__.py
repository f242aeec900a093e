"""The PyBullet tabletop world: objects, procedural task generation, perception, control."""
