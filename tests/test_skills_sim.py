"""Skills in real physics: scripted success rates, bad actions, success predicates."""

from __future__ import annotations

import math
from collections.abc import Iterator

import atr_tamp_skills.place_nextto as place_nextto_skill
import atr_tamp_skills.push_under as push_under_skill
import numpy as np
import pybullet
import pytest
from conftest import BUILTIN_SKILLS

from atr_tamp.grounding import applicable_groundings
from atr_tamp.pddl import load_domain, make_problem
from atr_tamp.plugin import PrimitiveRun, SkillWorld, grasp_yaw, hand_room
from atr_tamp.scene_graph import SceneGraph
from atr_tamp.sim import motions
from atr_tamp.sim.control import Panda
from atr_tamp.sim.env import SkillEnv
from atr_tamp.sim.handles import handles
from atr_tamp.sim.motions import reference_point
from atr_tamp.sim.objects import bbox_pose, create_object
from atr_tamp.sim.perception import under
from atr_tamp.sim.success import check, fallen
from atr_tamp.sim.tasks import (
    _random_scene,
    applicable,
    applicable_actions,
    realisable_effects,
    sample_task,
    task_from_problem,
)
from atr_tamp.sim.world import ARM_JOINTS, World
from atr_tamp.skill import get_skill
from atr_tamp.skill_action import skill_action
from atr_tamp.vocabulary import default_domain_path


def scripted(skill: str, world, i: str, j: str) -> np.ndarray:
    """Return the skill's scripted action."""
    return get_skill(skill).scripted_action(world, i, j)


def run(env: SkillEnv, seed: int, action: np.ndarray | None = None) -> tuple[float, dict]:
    env.reset(seed=seed)
    if action is None:
        action = env.scripted_action()
    _, reward, _, _, info = env.step(action)
    return reward, info


@pytest.fixture(scope="module")
def envs() -> Iterator[dict[str, SkillEnv]]:
    made = {skill: SkillEnv(skill, points_per_object=16) for skill in BUILTIN_SKILLS}
    yield made
    for env in made.values():
        env.close()


# ----------------------------------------------------------------------- tasks


def test_applicable_actions_follow_the_scene_as_it_changes() -> None:
    graph = SceneGraph()
    for name, type_ in (("table", "table"), ("sugar", "box"), ("cream", "box")):
        graph.add_object(name, type_, workspace=None if type_ == "table" else "inworkspace")
    graph.add_relation("on", "sugar", "table")
    graph.add_relation("on", "cream", "sugar")
    # The answer is remembered per scene, and a changed scene is another scene.
    for _ in range(2):
        assert ("sugar", "cream") not in applicable_actions(graph, "place-onto")
    graph.remove_relation("on", "cream", "sugar")
    graph.add_relation("on", "cream", "table")
    assert ("sugar", "cream") in applicable_actions(graph, "place-onto")
    answer = applicable_actions(graph, "place-onto")
    answer.clear()
    assert applicable_actions(graph, "place-onto")



@pytest.mark.parametrize("skill", BUILTIN_SKILLS)
def test_applicable_actions_renamed_for_the_cache_are_the_groundings_of_the_scene(
        skill: str) -> None:
    """The cache answers per structure, renamed back: the direct grounding's answer."""
    domain = load_domain(default_domain_path())
    rng = np.random.default_rng(3)
    for _ in range(60):
        graph = _random_scene(rng, skill_action(skill), beside_rack_chance=0.3)
        facts = graph.to_propositions()
        problem = make_problem(domain, graph.objects(), facts, sorted(facts)[:1])
        direct = [(args[0], args[1])
                  for args in applicable_groundings(domain, problem, skill)]
        assert applicable_actions(graph, skill) == direct

@pytest.mark.parametrize("skill", BUILTIN_SKILLS)
def test_sampled_tasks_are_symbolically_applicable(skill: str) -> None:
    rng = np.random.default_rng(1)
    for _ in range(5):
        task = sample_task(skill, rng)
        assert applicable(task.scene, skill, task.i, task.j)
        assert 3 <= len(task.scene.objects()) <= 6
        assert not skill_action(skill).goal_held(task.scene, task.i, task.j)


def test_every_single_step_push_under_problem_fits_under_its_rack(repo) -> None:
    # A problem no push can solve (a load taller than the gap under the plate) would cap
    # every policy's evaluation on it.
    paths = sorted((repo / "problems/single_step/push-under").glob("*.pddl"))
    assert paths
    for path in paths:
        task = task_from_problem(path)
        pair = (task.i, task.j)
        assert realisable_effects(task.scene, skill_action("push-under"), [pair]) == [pair], \
            path.name


def test_problem_file_gives_its_targets(repo) -> None:
    task = task_from_problem(repo / "problems/single_step/place-onto/cream_onto_sugar.pddl")
    assert (task.skill, task.i, task.j) == ("place-onto", "cream", "sugar")
    assert task.goal == (("on", "cream", "sugar"),)


# ------------------------------------------------------------- scripted policies


@pytest.mark.parametrize("skill", ["place-onto", "place-nextto"])
def test_scripted_policy_succeeds_on_most_seeded_tasks(envs, skill: str) -> None:
    rewards = [run(envs[skill], seed)[0] for seed in range(5)]
    assert sum(rewards) >= 4, rewards


def test_scripted_push_moves_the_object_toward_the_rack(envs) -> None:
    env = envs["push-under"]
    closer = 0
    for seed in range(3):
        env.reset(seed=seed)
        i, j = env.task.i, env.task.j
        before = np.linalg.norm(bbox_pose(env.world, i)[0][:2] - bbox_pose(env.world, j)[0][:2])
        env.step(env.scripted_action())
        after = np.linalg.norm(bbox_pose(env.world, i)[0][:2] - bbox_pose(env.world, j)[0][:2])
        closer += after < before - 0.05
    assert closer >= 2


def _rack_and_box(box_xy: tuple[float, float]) -> World:
    world = World()
    create_object(world, "rack", "rack", (0.22, 0.40, 0.13), (0.55, 0.0, 0.065), 0.0)
    create_object(world, "box", "box", (0.06, 0.06, 0.08), (*box_xy, 0.04), 0.0)
    return world


def test_a_carried_object_passes_above_what_stands_in_its_way() -> None:
    # The box (0.08 high, gripped 2 cm below its top) carried across the rack at y = 0.
    world = _rack_and_box((0.55, -0.35))
    try:
        grasp, release = np.array([0.55, -0.35, 0.06]), np.array([0.55, 0.35, 0.06])
        height = motions.carry_height(world, "box", grasp, release)
        assert height == pytest.approx(0.13 + motions.CARRY_CLEARANCE + 0.06, abs=2e-3)
        # Carried beside the rack instead, only the table is below it.
        assert motions.carry_height(world, "box", grasp, np.array([0.30, -0.35, 0.06])) \
            == pytest.approx(motions.CARRY_CLEARANCE + 0.06, abs=2e-3)
    finally:
        world.close()


def test_a_push_is_one_straight_line_from_the_action_s_start_to_its_end(monkeypatch) -> None:
    world = _rack_and_box((0.45, 0.40))
    try:
        pushes = []

        def record(run, i, j, first, last, yaw):
            pushes.append((first.copy(), last.copy(), yaw))
            return ""

        monkeypatch.setattr(push_under_skill, "push_line", record)
        # From beside the rack's +y end, diagonally behind the box, aimed at the opening:
        # one push, along that diagonal, with no lining up first and no finishing push.
        start, end = np.array([0.40, 0.45, 0.05]), np.array([0.55, 0.23, 0.05])
        action = np.concatenate([start - reference_point(world, "box"),
                                 end - reference_point(world, "rack")])
        outcome = get_skill("push-under").execute(world, Panda(world), "box", "rack", action)
        assert outcome.completed, outcome.message
        [(first, last, yaw)] = pushes
        assert np.allclose(first, start) and np.allclose(last, end)
        assert yaw == pytest.approx(math.atan2(-0.22, 0.15))  # along the steep push
    finally:
        world.close()


def test_a_nearly_square_push_turns_the_hand_square_to_the_side() -> None:
    world = _rack_and_box((0.30, 0.05))
    try:
        view = SkillWorld(world)
        # Into the rack's -x side (at x = 0.44): square, and 8 degrees off square.
        square = push_under_skill.push_yaw(view, "rack", np.array([0.24, 0.05]),
                                           np.array([0.41, 0.05]))
        slanted = push_under_skill.push_yaw(view, "rack", np.array([0.24, 0.03]),
                                            np.array([0.41, 0.03 + 0.17 * math.tan(0.14)]))
        steep = push_under_skill.push_yaw(view, "rack", np.array([0.24, -0.10]),
                                          np.array([0.41, 0.05]))
        assert square == pytest.approx(0.0) and slanted == pytest.approx(0.0)
        assert steep == pytest.approx(math.atan2(0.15, 0.17))
    finally:
        world.close()


def test_an_object_left_half_under_the_plate_is_pushed_straight_in() -> None:
    # The box's centre 1.5 cm outside the rack's -x edge (x = 0.44) and 10 cm off its
    # middle: its front is under the plate, as a push that fell short leaves it.
    world = _rack_and_box((0.425, 0.10))
    try:
        action = scripted("push-under", world, "box", "rack")
        start = reference_point(world, "box") + action[:3]
        end = reference_point(world, "rack") + action[3:]
        # Straight in along +x from behind the box; not slanted toward the rack's middle.
        assert start[0] < 0.425 - 0.03 and abs(start[1] - 0.10) < 1e-6
        assert abs(end[1] - 0.10) < 1e-6 and end[0] < 0.44
        outcome = get_skill("push-under").execute(world, Panda(world), "box", "rack", action)
        assert outcome.completed, outcome.message
        assert under(world, "box", "rack")
    finally:
        world.close()


def test_a_push_whose_path_crosses_another_object_is_not_clear() -> None:
    world = _rack_and_box((0.30, 0.05))
    try:
        stages = [(np.array([0.24, 0.05, 0.05]), np.array([0.41, 0.05, 0.05]),
                   np.array([1.0, 0.0]))]
        assert push_under_skill._path_clear(world, "box", "rack", stages)
        # A can beside the box, within the hand's width of the push: it would be swept.
        create_object(world, "can", "can", (0.05, 0.05, 0.10), (0.36, 0.13, 0.05), 0.0)
        assert not push_under_skill._path_clear(world, "box", "rack", stages)
    finally:
        world.close()


def test_failed_primitives_leave_the_hand_where_it_was_above_the_scene() -> None:
    world = _rack_and_box((0.45, 0.40))
    try:
        arm = Panda(world)
        height = arm.grasp_pose()[0][2]
        assert height > arm.config.safe_height
        # A push that starts beyond the arm's reach fails without moving; retried, it must
        # not lift the hand any higher each time.
        action = np.array([0.0, 0.25, 0.0, 0.0, 0.35, 0.0])
        for _ in range(3):
            outcome = get_skill("push-under").execute(world, arm, "box", "rack", action)
            assert not outcome.completed and "reach" in outcome.message
            assert abs(arm.grasp_pose()[0][2] - height) < 0.01
    finally:
        world.close()


def test_the_grasp_descent_near_the_base_stays_on_its_line() -> None:
    # The arm as a pull left it (milk_beside_sugar, seed 32), then a 6 cm box 0.35 m from
    # the base: the open fingers clear its sides by 1 cm. Lowered at 1 m/s the grasp
    # point drifted 2 cm off its line there and a finger caught the box.
    world = World()
    try:
        arm = Panda(world)
        after_pull = (-0.1637, -0.0117, -0.1558, -2.6636, -0.0045, 2.6513, 0.632)
        for joint, angle in zip(ARM_JOINTS, after_pull, strict=True):
            pybullet.resetJointState(world.robot, joint, angle, 0.0,
                                     physicsClientId=world.client)
        arm.move_linear(arm.grasp_pose()[0])
        create_object(world, "box", "box", (0.06, 0.06, 0.07), (0.174, -0.304, 0.035), -1.78)
        target = np.array([0.174, -0.304, 0.039])
        arm.open_gripper()
        assert arm.move_to(motions.above(target), -1.78)
        drift = []
        step = world.step

        def tracked_step(n: int = 1) -> None:
            step(n)
            drift.append(float(np.linalg.norm(arm.grasp_pose()[0][:2] - target[:2])))

        world.step = tracked_step
        run = PrimitiveRun(*handles(world, arm), np.zeros(6))
        assert motions.pick(run, "box", target, -1.78) == ""
        assert arm.holding == "box"
        assert max(drift) < 0.01
    finally:
        world.close()


def test_the_grasp_descent_keeps_the_yaw_the_hand_has_above_the_object(monkeypatch) -> None:
    # Wherever the wrist planner would flip a symmetric gripper by pi (as it does when the
    # wrist turns out to be outside its band above the object), the flip must happen
    # before the descent: flipped on the way down, the open fingers sweep across the box.
    world = World()
    try:
        arm = Panda(world)
        create_object(world, "box", "box", (0.06, 0.06, 0.07), (0.45, 0.0, 0.035), 0.3)
        target = np.array([0.45, 0.0, 0.045])
        plan_turn = Panda._plan_turn

        def flipping(self, start, start_yaw, goal, yaw, symmetric=True):
            turn = plan_turn(self, start, start_yaw, goal, yaw, symmetric)
            return turn + np.pi if symmetric and abs(turn) < 0.05 else turn

        monkeypatch.setattr(Panda, "_plan_turn", flipping)
        above = motions.above(target)
        yaws = []
        step = world.step

        def tracked_step(n: int = 1) -> None:
            step(n)
            if arm.grasp_pose()[0][2] < above[2] - 0.005:  # on the way down
                yaws.append(arm.grasp_yaw())

        world.step = tracked_step
        run = PrimitiveRun(*handles(world, arm), np.zeros(6))
        assert motions.pick(run, "box", target, 0.3) == ""
        assert arm.holding == "box"
        assert yaws and max(abs(math.remainder(y - yaws[0], 2 * math.pi)) for y in yaws) < 0.05
    finally:
        world.close()


def test_the_grasp_leaves_the_hand_room_where_it_lets_go() -> None:
    # A box in the open, to be put beside the end of a rack: gripped with the hand's long
    # side pointing at the rack, the hand would come down on its plate.
    world = World()
    try:
        create_object(world, "rack", "rack", (0.22, 0.40, 0.13), (0.50, 0.0, 0.065), 0.0)
        create_object(world, "box", "box", (0.06, 0.06, 0.07), (0.40, -0.35, 0.035), 0.0)
        grasp, release = np.array([0.40, -0.35, 0.045]), np.array([0.60, -0.245, 0.057])
        anywhere = grasp_yaw(world, "box", grasp)
        beside = grasp_yaw(world, "box", grasp, release)
        assert hand_room(world, "box", release, anywhere) == 0.0
        assert hand_room(world, "box", release, beside) > 0.0
    finally:
        world.close()


def test_a_container_is_gripped_across_the_wall_nearest_the_grasp_point() -> None:
    world = World()
    try:
        yaw = 0.3
        create_object(world, "bin", "container", (0.20, 0.26, 0.08), (0.45, 0.0, 0.04), yaw)
        x_axis, y_axis = np.array([math.cos(yaw), math.sin(yaw)]), np.array(
            [-math.sin(yaw), math.cos(yaw)])
        for wall, closing in ((0.095 * x_axis, x_axis), (-0.125 * y_axis, y_axis)):
            grasp = np.array([0.45 + wall[0], wall[1], 0.06])
            gripper = grasp_yaw(world, "bin", grasp)
            # The fingers close along the gripper's y axis: across the wall.
            assert abs(np.dot([-math.sin(gripper), math.cos(gripper)], closing)) == \
                pytest.approx(1.0, abs=1e-6)
    finally:
        world.close()


@pytest.mark.parametrize("skill", ["place-nextto", "place-onto"])
def test_a_container_carried_by_its_wall_lands_where_the_action_puts_it(skill: str) -> None:
    # Wider than the open gripper, the container is gripped by a wall's rim and carried
    # without a half turn: a turn would swing it about the grasp point to the other side.
    world = World()
    try:
        create_object(world, "bin", "container", (0.18, 0.24, 0.08), (0.45, 0.25, 0.04), 0.2)
        create_object(world, "box", "box", (0.06, 0.06, 0.08), (0.45, -0.30, 0.04), 0.0)
        target = "box" if skill == "place-nextto" else "table"
        action = scripted(skill, world, "bin", target)
        assert np.linalg.norm(action[:2]) > motions.OFF_CENTRE_GRASP  # at a wall
        start, start_yaw = reference_point(world, "bin"), motions.object_yaw(world, "bin")
        outcome = get_skill(skill).execute(world, Panda(world), "bin", target, action)
        assert outcome.completed and outcome.grasped, outcome.message
        end = reference_point(world, "bin")
        assert np.linalg.norm(end[:2] - start[:2]) > 0.1
        expected = reference_point(world, target)[:2] + action[3:5] - action[:2]
        assert np.linalg.norm(end[:2] - expected) < 0.03
        turned = math.remainder(motions.object_yaw(world, "bin") - start_yaw, 2 * math.pi)
        assert abs(turned) < 0.15
        assert check(world, skill, "bin", target).success
    finally:
        world.close()


def test_scripted_place_nextto_puts_a_large_object_where_all_of_it_lands_clear() -> None:
    # A container to go beside a box. On the box's side that faces it, the spot has room
    # at the container's centre, but the container's footprint would cover the cream.
    world = World()
    try:
        create_object(world, "bin", "container", (0.18, 0.24, 0.08), (0.45, 0.40, 0.04), 0.0)
        create_object(world, "box", "box", (0.06, 0.06, 0.08), (0.45, 0.0, 0.04), 0.0)
        create_object(world, "cream", "box", (0.05, 0.05, 0.08), (0.54, 0.17, 0.04), 0.0)
        facing = np.array([0.45, 0.165, 0.0])
        assert motions.clearance(world, facing, {"bin", "box"}) > place_nextto_skill.NEXTTO_ROOM
        assert place_nextto_skill._landing_room(world, "bin", "box", facing) == 0.0
        action = scripted("place-nextto", world, "bin", "box")
        spot = reference_point(world, "box")[:2] + action[3:5] - action[:2]
        assert np.linalg.norm(spot - facing[:2]) > 0.05
        assert place_nextto_skill._landing_room(world, "bin", "box", spot) > 0.0
    finally:
        world.close()


def test_scripted_place_nextto_picks_the_end_of_the_side_of_j_nearer_i() -> None:
    # Every side of the box in the open has room: i goes on the one it stands beyond, at
    # that side's end nearer i, its footprint ending where j's does.
    for where, side, along in (((0.45, -0.25), (0.0, -1.0), (-1.0, 0.0)),
                               ((0.62, 0.05), (1.0, 0.0), (0.0, 1.0)),
                               ((0.40, 0.22), (0.0, 1.0), (-1.0, 0.0))):
        world = World()
        try:
            create_object(world, "j", "box", (0.08, 0.12, 0.08), (0.48, 0.0, 0.04), 0.0)
            create_object(world, "i", "box", (0.05, 0.05, 0.07), (*where, 0.035), 0.0)
            p_j = scripted("place-nextto", world, "i", "j")[3:5]
            half_j, half_along = (0.04, 0.06) if side[0] else (0.06, 0.04)
            np.testing.assert_allclose(
                p_j, np.array(side) * (half_j + 0.025 + place_nextto_skill.NEXTTO_GAP)
                + np.array(along) * (half_along - 0.025), atol=1e-6)
        finally:
            world.close()


def test_scripted_pull_succeeds_on_some_seeded_tasks(envs) -> None:
    rewards = [run(envs["pull-with"], seed)[0] for seed in (5, 6, 7)]
    assert sum(rewards) >= 1, rewards


@pytest.mark.parametrize("skill", BUILTIN_SKILLS)
def test_a_grasp_or_push_far_from_the_object_fails(envs, skill: str) -> None:
    env = envs[skill]
    env.reset(seed=3)
    action = env.scripted_action()
    # Aim everything at the far corner of the action bounds: nothing is grasped or pushed
    # where it should be.
    wrong = np.array(env.action_space.high, dtype=float)
    wrong[2] = action[2]
    _, reward, _, _, info = env.step(wrong)
    assert reward == 0.0, info


@pytest.mark.slow
@pytest.mark.parametrize("skill", BUILTIN_SKILLS)
def test_scripted_success_rate_over_30_episodes(skill: str) -> None:
    env = SkillEnv(skill, points_per_object=16)
    try:
        rate = np.mean([run(env, 100 + seed)[0] for seed in range(30)])
    finally:
        env.close()
    print(f"{skill}: scripted success rate {rate:.2f} over 30 episodes")
    if skill != "push-under":
        assert rate >= 0.8
    else:
        # 23/30 on these seeds (18/30 while racks in the workspace faced the robot); the
        # misses are tipped objects, the pushed one or one in its path that no push
        # avoids. On 290 episodes of five other samples: 0.84.
        assert rate >= 0.75


# ------------------------------------------------------------ success predicates


def test_fresh_scene_does_not_count_as_success(envs) -> None:
    env = envs["place-onto"]
    env.reset(seed=4)
    verdict = check(env.world, "place-onto", env.task.i, env.task.j)
    assert not verdict
    [goal] = skill_action("place-onto").goal(env.task.i, env.task.j)
    assert f"({' '.join(goal)}) is not perceived" in verdict.reasons


def test_an_object_knocked_off_the_table_fails_every_skill(envs) -> None:
    env = envs["place-nextto"]
    env.reset(seed=4)
    name = env.task.j if env.task.j in env.world.objects else env.task.i
    body = env.world.objects[name].body
    pybullet.resetBasePositionAndOrientation(body, [0.5, 0.9, -0.3], [0, 0, 0, 1],
                                             physicsClientId=env.world.client)
    assert name in fallen(env.world)
    verdict = check(env.world, "place-nextto", env.task.i, env.task.j, settle=False)
    assert any("off the table" in reason for reason in verdict.reasons)


@pytest.mark.parametrize("skill", ["place-onto", "pull-with"])
def test_a_toppled_object_fails_the_skill(envs, skill: str) -> None:
    # Knocked over by the skill, whichever object it is: the scene graph would still
    # read the goal, but the next skill fails on a can lying on its side.
    env = envs[skill]
    env.reset(seed=1)
    run(env, 1)
    for name in (env.task.i, next(n for n in env.world.objects
                                  if n not in (env.task.i, env.task.j))):
        body = env.world.objects[name].body
        position, upright_pose = pybullet.getBasePositionAndOrientation(
            body, physicsClientId=env.world.client)
        tilted = pybullet.getQuaternionFromEuler([np.pi / 2, 0, 0])
        pybullet.resetBasePositionAndOrientation(body, position, tilted,
                                                 physicsClientId=env.world.client)
        verdict = check(env.world, skill, env.task.i, env.task.j, settle=False)
        assert f"not upright: {name}" in verdict.reasons
        pybullet.resetBasePositionAndOrientation(body, position, upright_pose,
                                                 physicsClientId=env.world.client)


def test_an_object_the_skill_displaced_fails_it(envs) -> None:
    # Its own effect holds, but another object now stands elsewhere (a box shoved under
    # the rack with i, here one stacked on i): the plan the planner made no longer fits.
    env = envs["place-onto"]
    for seed in range(20):
        reward, _ = run(env, 300 + seed)
        others = [name for name, obj in env.world.objects.items()
                  if name not in (env.task.i, env.task.j) and obj.type in ("box", "can")]
        if reward > 0 and others:
            break
    else:
        pytest.fail("no successful place-onto beside another box in 20 seeds")
    assert check(env.world, "place-onto", env.task.i, env.task.j, before=env._before)
    other = others[0]
    top = env.world.aabb(env.task.i)[1][2]
    height = env.world.objects[other].size[2]
    position = [*env.world.frame(env.task.i)[0][:2], top + height / 2 + 0.002]
    pybullet.resetBasePositionAndOrientation(env.world.objects[other].body, position,
                                             [0, 0, 0, 1], physicsClientId=env.world.client)
    verdict = check(env.world, "place-onto", env.task.i, env.task.j, settle=False,
                    before=env._before)
    assert not verdict
    assert any(reason.startswith(f"{other} was displaced") and
               f"(on {other} {env.task.i}) now holds" in reason for reason in verdict.reasons)


def test_displaced_names_each_object_but_the_moved_one_whose_standing_changed() -> None:
    from atr_tamp.sim.success import displaced

    objects = {"table": "table", "rack": "rack", "sugar": "box", "cream": "box"}
    before = SceneGraph.from_propositions(objects, [
        ("on", "rack", "table"), ("on", "sugar", "table"), ("on", "cream", "table"),
        ("nextto", "cream", "rack"), ("nextto", "rack", "cream")])
    after = SceneGraph.from_propositions(objects, [
        ("on", "rack", "table"), ("on", "sugar", "table"), ("on", "cream", "table"),
        ("under", "sugar", "rack"), ("under", "cream", "rack")])
    # The moved object's own change, and proximity, are the action's effect to judge.
    assert displaced(before, after, "sugar") == [
        "cream was displaced: (under cream rack) now holds"]
    assert displaced(before, before, "sugar") == []


@pytest.mark.parametrize("skill, i, j", [
    ("place-onto", "table", "box"),       # the table is never picked
    ("push-under", "box", "table"),       # only a rack has room under it
    ("pull-with", "box", "table"),        # only a hook pulls
])
def test_impossible_targets_fail_at_once_without_moving(world, skill, i, j):

    world.reset(seed=0)
    create_object(world, "box", "box", (0.05, 0.05, 0.08), (0.45, 0.0, 0.04))
    world.settle()
    before = world.steps
    action = scripted(skill, world, i, j)
    assert np.all(action == get_skill(skill).bounds.clip(np.zeros(6))[0])
    outcome = get_skill(skill).execute(world, None, i, j, action)
    assert not outcome.completed and outcome.steps == 0 and world.steps == before
    assert "cannot use" in outcome.message or "twice" in outcome.message


def test_a_goal_that_held_before_the_skill_is_no_success(world):
    from atr_tamp.scene_graph import SceneGraph
    from atr_tamp.sim.generate import generate_scene
    from atr_tamp.sim.perception import perceive

    graph = SceneGraph()
    graph.add_object("table", "table")
    graph.add_object("salt", "can", workspace="inworkspace")
    graph.add_relation("on", "salt", "table")
    world.reset(seed=0)
    generate_scene(world, graph, world.rng)
    before = perceive(world)
    # (on salt table) holds already: doing nothing must not count as place-onto's success.
    verdict = check(world, "place-onto", "salt", "table", before=before)
    assert not verdict.success and any("held before" in r for r in verdict.reasons)
    assert check(world, "place-onto", "salt", "table").success
