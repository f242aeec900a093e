"""The observation a skill's policy acts on, read from a simulated world.

One function builds it for training (``SkillEnv``) and for acting in closed loop (the
learned policies of ``atr_tamp.acting``), so that a checkpoint sees at execution time
exactly what it was trained on. Objects are in the task vector's slot order, the table
in slot 0:

* ``points``: ``(MAX_OBJECTS, P, 3)`` float32, each object's segmented point cloud in
  the robot's base frame; zeros for empty slots and unseen objects;
* ``mask``: ``(MAX_OBJECTS,)`` int8, 1 where a slot holds an object;
* ``targets``: the slot indices of the skill's targets ``(i, j)``;
* ``scene``: the task vector (a ``TaskVectorLayout`` of one skill context) of the
  perceived scene, with the objects' sizes as perception estimates them from the
  clouds (not the simulator's), float32.
"""

from __future__ import annotations

import numpy as np

from atr_tamp.scene_graph import EnvironmentContext, SceneGraph, TaskVectorLayout
from atr_tamp.sim.handles import SkillWorld, view_from_clouds
from atr_tamp.sim.perception import TABLE, Camera, perceive, segmented_point_clouds
from atr_tamp.sim.world import World
from atr_tamp.vocabulary import MAX_OBJECTS

#: Bound on every coordinate of a point and every task-vector entry.
POINT_LIMIT = 5.0
SCENE_LIMIT = 100.0


def skill_observation(world: World, skill: str, i: str, j: str,
                      env_context: EnvironmentContext, points_per_object: int,
                      rng: np.random.Generator, layout: TaskVectorLayout,
                      ) -> tuple[dict[str, np.ndarray], SceneGraph, SkillWorld]:
    """Return the observation of skill ``(skill, i, j)``, the scene and perception's view.

    One camera image (the environment context's; ``rng`` draws the points of each
    cloud and their noise) gives the policy's clouds and perception's estimate of every
    object (:func:`~atr_tamp.sim.handles.view_from_clouds`): the scene graph carries the
    estimated sizes, not the simulator's, in the task vector ``scene`` that ``layout``
    (one skill context; the layout the observing policy was trained with) encodes, and
    the returned view is the handle the skill acts on.

    Raises:
        ValueError: if ``i`` or ``j`` is not an object of the perceived scene.
    """
    scene = perceive(world)
    order = layout.slot_order(scene)
    for role, name in (("i", i), ("j", j)):
        if name not in order:
            raise ValueError(f"{skill}: target {role}={name!r} is not in the perceived scene "
                             f"(objects: {', '.join(order)})")
    clouds = segmented_point_clouds(world, Camera.from_context(env_context),
                                    points_per_object, rng=rng)
    view = view_from_clouds(world, clouds, scene)
    for name in scene.objects():
        if name != TABLE:
            scene.set_size(name, view.objects[name].size if name in view.objects else None)
    points = np.zeros((MAX_OBJECTS, points_per_object, 3), dtype=np.float32)
    mask = np.zeros(MAX_OBJECTS, dtype=np.int8)
    for slot, name in enumerate(order):
        points[slot] = np.clip(clouds[name], -POINT_LIMIT, POINT_LIMIT)
        mask[slot] = 1
    vector = layout.encode(scene, [(skill, i, j)], env_context)
    observation = {
        "points": points,
        "mask": mask,
        "targets": np.array([order.index(i), order.index(j)], dtype=np.int64),
        "scene": np.clip(vector, -SCENE_LIMIT, SCENE_LIMIT).astype(np.float32),
    }
    return observation, scene, view
