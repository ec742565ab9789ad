"""The UR5e, the arm no training scene shows (issue 21): Universal Robots' DH table, its home pose,
its 7-D actions in the env, its scenes in reach for seeds 0-4999 and the oracle on it."""

import mujoco
import numpy as np
import pytest
from gymnasium.utils import seeding

from lerobot_a0.planner.robot import load_robot
from lerobot_a0.robots import get_robot_spec
from lerobot_a0.sim.config import A0TabletopEnvConfig
from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.experts import ScriptedExpert
from lerobot_a0.sim.scene import robot_model
from lerobot_a0.sim.tasks import make_task

TASKS = ["place_object", "open_drawer", "press_button", "wipe_board"]
# Universal Robots' UR5e DH table (a, d, alpha), written here independently of the package.
UR5E_A = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]
UR5E_D = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]
UR5E_ALPHA = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]


def _classic_dh_flange(q):
    """UR's forward kinematics, in this package's base frame (turned by pi about z)."""
    pose = np.diag([-1.0, -1.0, 1.0, 1.0])
    for theta, a, d, alpha in zip(q, UR5E_A, UR5E_D, UR5E_ALPHA, strict=True):
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        pose = pose @ np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]]
        )
    return pose


def test_the_model_follows_universal_robots_dh_table():
    spec = get_robot_spec("ur5e")
    model = robot_model("ur5e")
    data = mujoco.MjData(model)
    flange = model.site("ur5e_flange").id
    for q in np.random.default_rng(0).uniform(-np.pi, np.pi, size=(5, 6)):
        for joint, angle in zip(spec.arm_joints, q, strict=True):
            data.qpos[model.joint(joint).qposadr[0]] = angle
        mujoco.mj_forward(model, data)
        expected = _classic_dh_flange(q)
        np.testing.assert_allclose(data.site_xpos[flange], expected[:3, 3], atol=1e-6)
        np.testing.assert_allclose(data.site_xmat[flange].reshape(3, 3), expected[:3, :3], atol=1e-6)


def test_home_is_top_down_above_the_table():
    spec = get_robot_spec("ur5e")
    tcp = load_robot("ur5e").kinematics.forward(spec.home)
    np.testing.assert_allclose(tcp[:3, 3], [0.45, 0.0, 0.40], atol=2e-3)
    np.testing.assert_allclose(tcp[:3, 2], [0.0, 0.0, -1.0], atol=2e-3)  # approach straight down
    np.testing.assert_allclose(np.abs(tcp[:3, 0]), [0.0, 1.0, 0.0], atol=2e-3)  # fingers close along y


def test_env_and_config_use_six_joints_and_the_gripper():
    env = A0TabletopEnv(task="press_button", robot="ur5e", obs_mode="state")
    observation, _ = env.reset(seed=0)
    assert observation["agent_pos"].shape == (7,) and env.action_space.shape == (7,)
    with pytest.raises(
        ValueError, match=r"Expected an action of shape \(7,\) \(6 joint targets \+ 1 gripper"
    ):
        env.step(np.zeros(8))
    env.close()
    features = A0TabletopEnvConfig(robot="ur5e").features
    assert features["action"].shape == (7,) and features["agent_pos"].shape == (7,)
    with pytest.raises(ValueError, match="has only the built-in model"):
        get_robot_spec("ur5e", "menagerie")


@pytest.mark.parametrize("task", TASKS)
def test_every_scene_of_seeds_0_to_4999_is_in_reach(task):
    spec = get_robot_spec("ur5e")
    for seed in range(5000):
        rng, _ = seeding.np_random(seed)
        episode = make_task(task, rng, spec)  # raises if no layout fits
        elements = [
            getattr(episode, name)
            for name in ("plate_xy", "center", "board_xy", "eraser_xy")
            if hasattr(episode, name)
        ]
        elements += list(getattr(episode, "centers", [])) + [o.xy for o in getattr(episode, "objects", [])]
        for xy in elements:
            # 10 cm to spare for the hand above it
            assert np.linalg.norm(np.append(xy, 0.0) - spec.reach_center) < spec.reach - 0.1


def test_the_scene_compiles_with_the_ur5e():
    env = A0TabletopEnv(
        task="open_drawer", robot="ur5e", obs_mode="rgb", observation_height=64, observation_width=64
    )
    for seed in (0, 1233, 4999):  # 1233: a redrawn layout
        observation, _ = env.reset(seed=seed)
        assert observation["pixels"]["front"].shape == (64, 64, 3)
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_the_oracle_succeeds_on_the_ur5e(task):
    env = A0TabletopEnv(task=task, robot="ur5e", observation_height=96, observation_width=96)
    rollout = ScriptedExpert(env).rollout(4000)
    env.close()
    assert rollout.failure is None and rollout.success
