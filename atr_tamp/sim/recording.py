"""Rollouts as pictures: frames rendered while the simulation runs, written as a GIF."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from atr_tamp.files import atomic_write
from atr_tamp.sim._bullet import pybullet
from atr_tamp.sim.perception import Camera
from atr_tamp.sim.world import World

#: The viewer: a three-quarter view of the workspace from the robot's right.
VIEW = dict(position=(1.25, -0.9, 0.9), target=(0.45, 0.0, 0.05))
#: Frames per second of written GIFs.
GIF_FPS = 12


def frame_every(physics_hz: int) -> int:
    """Return the physics steps between frames that make a GIF play in real time."""
    return max(1, round(physics_hz / GIF_FPS))


class RecordingWorld(World):
    """A world that calls ``on_frame`` every ``every`` physics steps, when set."""

    on_frame: Callable[[], None] | None = None
    every: int = 1

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps, calling ``on_frame`` on schedule."""
        if self.on_frame is None:
            super().step(n)
            return
        for _ in range(n):
            super().step(1)
            if self.steps % self.every == 0:
                self.on_frame()


class Recorder:
    """Collects frames of a ``RecordingWorld`` from the viewer camera while attached."""

    def __init__(self, world: RecordingWorld, every: int | None = None, width: int = 192,
                 height: int = 144) -> None:
        """Capture every ``every`` physics steps; by default, ``frame_every`` of the world."""
        self.world = world
        self.every = every if every is not None else frame_every(world.physics_hz)
        self.camera = Camera(**VIEW, width=width, height=height)
        self.frames: list[np.ndarray] = []

    def frame(self) -> np.ndarray:
        """Return an RGB frame (height, width, 3) uint8 of the world now."""
        camera = self.camera
        _, _, rgb, _, _ = pybullet.getCameraImage(
            camera.width, camera.height, camera.view_matrix(), camera.projection_matrix(),
            renderer=pybullet.ER_TINY_RENDERER, physicsClientId=self.world.client)
        return np.asarray(rgb, dtype=np.uint8).reshape(camera.height, camera.width, 4)[..., :3]

    def capture(self) -> None:
        """Append the current frame."""
        self.frames.append(self.frame())

    def __enter__(self) -> Recorder:
        self.world.every = self.every
        self.world.on_frame = self.capture
        self.capture()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.world.on_frame = None
        self.capture()


def write_gif(path: str | Path, frames: Sequence[np.ndarray], fps: int = GIF_FPS) -> None:
    """Write RGB frames as an animated GIF, atomically (temp file, then rename).

    Raises:
        ValueError: if there are no frames.
    """
    from PIL import Image

    if not frames:
        raise ValueError(f"no frames to write to {path}")
    images = [Image.fromarray(frame) for frame in frames]
    atomic_write(path, lambda stream: images[0].save(
        stream, format="GIF", save_all=True, append_images=images[1:],
        duration=round(1000 / fps), loop=0))
