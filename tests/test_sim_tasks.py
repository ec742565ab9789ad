"""The four tasks: randomisation from the seed, success detectors (positive and negative cases set
by hand) and the experts' oracle."""

import mujoco
import numpy as np
import pytest

from lerobot_a0.sim.config import TASK_NAMES
from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.tasks import TASKS as TASKS_BY_NAME, available_tasks
from lerobot_a0.sim.tasks.open_drawer import DRAWER_TRAVEL
from lerobot_a0.sim.tasks.press_button import TRAVEL
from lerobot_a0.sim.tasks.wipe_board import ERASER_HALF, MARK_RADIUS

TASKS = list(TASK_NAMES)


def make(task, seed=0, robot="panda"):
    env = A0TabletopEnv(task=task, robot=robot, obs_mode="state")
    env.reset(seed=seed)
    return env


def set_free_body(env, body, position, quat=(1.0, 0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0)):
    joint = env.model.body(body).jntadr[0]
    qpos, dof = env.model.jnt_qposadr[joint], env.model.jnt_dofadr[joint]
    env.data.qpos[qpos : qpos + 3] = position
    env.data.qpos[qpos + 3 : qpos + 7] = quat
    env.data.qvel[dof : dof + 6] = 0.0
    env.data.qvel[dof : dof + 3] = velocity


def set_joint(env, joint, value):
    env.data.qpos[env.model.joint(joint).qposadr[0]] = value


def test_task_list():
    assert available_tasks() == TASKS
    assert [task_class.name for task_class in TASKS_BY_NAME.values()] == TASKS


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_scene_and_different_seeds_differ(task):
    a, b, c = make(task, 7), make(task, 7), make(task, 8)
    assert a.task_description == b.task_description
    np.testing.assert_array_equal(a.model.body_pos, b.model.body_pos)
    np.testing.assert_array_equal(a.model.geom_rgba, b.model.geom_rgba)
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    assert (
        a.model.nbody != c.model.nbody
        or not np.array_equal(a.data.qpos, c.data.qpos)
        or not np.array_equal(a.model.body_pos, c.model.body_pos)
    )
    # Ten seeds give more than one instruction and more than one layout.
    envs = [make(task, s) for s in range(10)]
    assert len({e.task_description for e in envs}) > 1
    assert len({tuple(np.round(e.task_oracle().contact_point, 4)) for e in envs}) == 10


@pytest.mark.parametrize("task", TASKS)
def test_instruction_names_the_target(task):
    for seed in range(5):
        env = make(task, seed)
        color = env.task_oracle().target_name.split()[0]
        assert color in env.task_description, (env.task_description, env.task_oracle().target_name)


@pytest.mark.parametrize("task", TASKS)
def test_nothing_succeeds_at_reset_and_the_scene_rests(task):
    for seed in range(3):
        env = make(task, seed)
        info = env.evaluate()
        assert info["is_success"] is False
        speeds = np.abs(env.data.qvel)
        assert speeds.max() < 0.05, f"scene still moving after settling: {speeds.max():.3f}"


# ---------------------------------------------------------------------------------- place_object
def _tcp_to(env, position, yaw):
    """Put the arm (kinematically) so the TCP is at position, top-down, via mink IK."""
    import mink

    spec = env.robot_spec
    configuration = mink.Configuration(env.model)
    configuration.update(env.data.qpos.copy())
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.column_stack([[c, s, 0], [s, -c, 0], [0, 0, -1]])
    task = mink.FrameTask(spec.tcp_site, "site", position_cost=1.0, orientation_cost=1.0)
    task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation), position))
    arm = [env.model.joint(j).id for j in spec.arm_joints]
    others = [j for j in range(env.model.njnt) if j not in arm]
    constraints = [
        mink.DofFreezingTask(
            env.model,
            dof_indices=[
                env.model.jnt_dofadr[j] + k
                for j in others
                for k in range(6 if env.model.jnt_type[j] == 0 else 1)
            ],
        )
    ]
    for _ in range(200):
        velocity = mink.solve_ik(configuration, [task], 0.05, "daqp", damping=1e-6, constraints=constraints)
        configuration.integrate_inplace(velocity, 0.05)
    env.data.qpos[env._arm_qpos] = configuration.q[env._arm_qpos]


def test_place_object_success_and_failures():
    env = make("place_object", seed=3)
    episode = env.episode
    target = episode.target
    on_plate = [*episode.plate_xy, episode.plate_top + target.half_height - 0.0005]  # resting contact
    assert env.evaluate()["is_success"] is False  # where it starts

    set_free_body(env, target.body, on_plate)
    assert env.evaluate()["is_success"] is True

    set_free_body(env, target.body, on_plate, velocity=(0.3, 0.0, 0.0))
    assert env.evaluate()["is_success"] is False  # not resting

    off_rim = [episode.plate_xy[0] + 0.1, episode.plate_xy[1], target.half_height]
    set_free_body(env, target.body, off_rim)
    assert env.evaluate()["is_success"] is False  # beside the plate

    hovering = [*episode.plate_xy, episode.plate_top + target.half_height + 0.03]
    set_free_body(env, target.body, hovering)
    assert env.evaluate()["is_success"] is False  # above the plate, not on it


def test_place_object_is_not_success_while_still_held():
    env = make("place_object", seed=3)
    episode, target = env.episode, env.episode.target
    set_free_body(env, target.body, [*episode.plate_xy, episode.plate_top + target.half_height - 0.0005])
    assert env.evaluate()["is_success"] is True
    _tcp_to(env, np.array([*episode.plate_xy, episode.plate_top + target.half_height]), yaw=np.pi / 2)
    closure = (env.robot_spec.max_opening - 2 * target.half_width) / 2 + 0.0005  # pads just touching
    for joint in env.robot_spec.gripper_joints:
        set_joint(env, joint, closure)
    assert env.evaluate()["is_success"] is False


# ----------------------------------------------------------------------------------- open_drawer
def test_open_drawer_success_threshold():
    env = make("open_drawer", seed=1)
    for fraction, expected in [(0.0, False), (0.3, False), (0.49, False), (0.51, True), (0.9, True)]:
        set_joint(env, "drawer_slide", fraction * DRAWER_TRAVEL)
        info = env.evaluate()
        assert info["is_success"] is expected, fraction
        assert info["drawer_open_fraction"] == pytest.approx(fraction)


def test_drawer_slides_towards_its_pull_direction():
    env = make("open_drawer", seed=2)
    before = env.task_oracle().contact_point
    set_joint(env, "drawer_slide", 0.1)
    env.evaluate()
    after = env.task_oracle().contact_point
    np.testing.assert_allclose(after - before, [*(0.1 * env.episode.pull_direction), 0.0], atol=1e-9)


# ---------------------------------------------------------------------------------- press_button
def test_press_button_target_only():
    env = make("press_button", seed=0)
    assert len(env.episode.colors) >= 2
    set_joint(env, "button0_slide", -0.3 * TRAVEL)
    assert env.evaluate()["is_success"] is False  # not far enough
    set_joint(env, "button0_slide", -0.8 * TRAVEL)
    assert env.evaluate()["is_success"] is True
    set_joint(env, "button0_slide", 0.0)
    assert env.evaluate()["is_success"] is True  # the press is latched


def test_press_button_distractor_spoils_the_episode():
    env = make("press_button", seed=0)
    set_joint(env, "button1_slide", -0.8 * TRAVEL)
    info = env.evaluate()
    assert info["is_success"] is False and info["distractors_pressed"] == 1.0
    set_joint(env, "button1_slide", 0.0)
    set_joint(env, "button0_slide", -0.8 * TRAVEL)
    assert env.evaluate()["is_success"] is False  # the distractor was pressed first


def test_button_springs_back():
    env = make("press_button", seed=0)
    set_joint(env, "button0_slide", -TRAVEL)
    for _ in range(200):
        mujoco.mj_step(env.model, env.data)
    assert abs(env.data.qpos[env.model.joint("button0_slide").qposadr[0]]) < 1e-3


# ------------------------------------------------------------------------------------ wipe_board
def _marks(env):
    return env.episode.marks_world


def test_wipe_board_success_when_eraser_passes_over_the_marks():
    env = make("wipe_board", seed=4)
    z = env.episode.board_top + ERASER_HALF[2]
    marks = _marks(env)
    for mark in marks:
        set_free_body(env, "eraser", [*mark, z])
        env.evaluate()
    info = env.evaluate()
    assert info["wiped_share"] == 1.0 and info["is_success"] is True
    mark_ids = [env.model.geom(f"mark{k}").id for k in range(len(marks))]
    assert np.all(env.model.geom_rgba[mark_ids, 3] == 0.0)  # wiped marks vanish from the image


def test_wipe_board_failures():
    env = make("wipe_board", seed=4)
    marks = _marks(env)
    hover = env.episode.board_top + ERASER_HALF[2] + 0.02
    for mark in marks:
        set_free_body(env, "eraser", [*mark, hover])
        env.evaluate()
    assert env.evaluate()["wiped_share"] == 0.0  # too high above the board

    tipped = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)  # on its side
    for mark in marks:
        set_free_body(env, "eraser", [*mark, env.episode.board_top + ERASER_HALF[1]], quat=tipped)
        env.evaluate()
    assert env.evaluate()["wiped_share"] == 0.0  # the felt does not face the board

    # One pass at the edge of the cluster wipes exactly the marks under the felt (axis-aligned
    # eraser: half extents plus half a mark radius), not enough for success.

    edge = marks[np.argmin(marks[:, 0])]
    center = edge - np.array([ERASER_HALF[0] - 0.005, 0.0])
    set_free_body(env, "eraser", [*center, env.episode.board_top + ERASER_HALF[2]])
    info = env.evaluate()
    under = np.all(np.abs(marks - center) <= np.array(ERASER_HALF[:2]) + MARK_RADIUS / 2, axis=1)
    assert under.any()
    assert info["wiped_share"] == pytest.approx(under.mean())
    np.testing.assert_array_equal(env.episode.wiped, under)
    assert info["wiped_share"] < 0.75 and info["is_success"] is False


# ------------------------------------------------------------------------------------- oracles
@pytest.mark.parametrize("task", TASKS)
def test_oracle_is_consistent(task):
    for seed in range(3):
        env = make(task, seed)
        oracle = env.task_oracle()
        assert oracle.interaction == ("press" if task == "press_button" else "grasp")
        assert oracle.contact_point.shape == (3,) and oracle.object_path.shape[1] == 3
        assert len(oracle.object_path) >= 2
        np.testing.assert_allclose(oracle.object_path[0], oracle.contact_point)
        assert -np.pi / 2 <= oracle.grasp_yaw < np.pi / 2
        assert 0.0 < oracle.contact_point[2] < 0.15
        assert oracle.grasp_point[2] <= oracle.contact_point[2]
        body = env.data.xpos[env.model.body(oracle.target_body).id]
        assert np.linalg.norm(body[:2] - oracle.contact_point[:2]) < 0.2
        assert np.all(oracle.object_path[:, 2] > 0.0)


def test_place_oracle_ends_above_the_plate():
    env = make("place_object", seed=5)
    oracle = env.task_oracle()
    np.testing.assert_allclose(oracle.object_path[-1][:2], env.episode.plate_xy)
    assert oracle.object_path[1][2] > oracle.contact_point[2] + 0.1  # lifted first
    assert oracle.release_at_end


def test_wipe_oracle_sweeps_over_every_mark():
    env = make("wipe_board", seed=6)
    oracle = env.task_oracle()
    wiping = oracle.object_path[oracle.object_path[:, 2] < oracle.contact_point[2] + 0.01]
    # Replay the stroke polyline densely with the eraser at the grasped yaw: everything gets wiped.
    z = env.episode.board_top + ERASER_HALF[2]
    quat = env.data.qpos[env.model.jnt_qposadr[env.model.body("eraser").jntadr[0]] + 3 :][:4].copy()
    for start, end in zip(wiping[:-1], wiping[1:], strict=True):
        for t in np.linspace(0, 1, 20):
            set_free_body(env, "eraser", [*(start + t * (end - start))[:2], z], quat=quat)
            env.evaluate()
    assert env.evaluate()["wiped_share"] == 1.0
