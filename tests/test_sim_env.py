"""A0TabletopEnv: observations, actions, camera geometry and LeRobot / gymnasium registration."""

from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import lerobot_a0  # noqa: F401  (registers the env)
from lerobot_a0.camera import deproject, intrinsics_from_fovy, project
from lerobot_a0.sim import GYM_ID, A0TabletopEnvConfig
from lerobot_a0.sim.config import CAMERA
from lerobot_a0.sim.env import A0TabletopEnv


@pytest.fixture(scope="module")
def env():
    env = A0TabletopEnv(task="press_button", robot="panda")
    yield env
    env.close()


def _segmentation(env):
    renderer = mujoco.Renderer(env.model, *env.image_size)
    renderer.enable_segmentation_rendering()
    renderer.update_scene(env.data, CAMERA)
    ids = renderer.render()
    renderer.close()
    return ids  # (H, W, 2): object id, object type


def test_observation_layout_and_dtypes(env):
    obs, info = env.reset(seed=0)
    assert set(obs) == {"pixels", "depth", "agent_pos", "camera_intrinsics", "camera_extrinsics"}
    assert obs["pixels"]["front"].shape == (224, 224, 3) and obs["pixels"]["front"].dtype == np.uint8
    assert obs["depth"].shape == (224, 224) and obs["depth"].dtype == np.float32
    assert obs["agent_pos"].shape == (8,) and obs["agent_pos"].dtype == np.float32
    assert obs["camera_intrinsics"].shape == (9,) and obs["camera_extrinsics"].shape == (16,)
    assert env.observation_space.contains(obs)
    np.testing.assert_allclose(obs["agent_pos"][:7], env.robot_spec.home, atol=1e-3)
    assert obs["agent_pos"][7] == pytest.approx(env.robot_spec.max_opening, abs=1e-4)
    assert info["is_success"] is False
    assert obs["depth"].min() > 0.3 and obs["depth"].max() < 10.0  # metres; the floor fills the view
    np.testing.assert_array_equal(env.render(), obs["pixels"]["front"])
    assert env.metadata["render_fps"] == 10


@pytest.mark.parametrize("obs_mode,keys", [("rgb", {"pixels"}), ("state", set())])
def test_obs_modes(obs_mode, keys):
    env = A0TabletopEnv(task="open_drawer", obs_mode=obs_mode, observation_height=96, observation_width=128)
    obs, _ = env.reset(seed=1)
    assert set(obs) == keys | {"agent_pos", "camera_intrinsics", "camera_extrinsics"}
    assert env.observation_space.contains(obs)
    assert env.render().shape == (96, 128, 3)  # render() still works without image observations
    env.close()


def test_intrinsics_follow_mujoco_fovy():
    k = intrinsics_from_fovy(90.0, 100, 200)
    np.testing.assert_allclose(k, [[50.0, 0, 99.5], [0, 50.0, 49.5], [0, 0, 1]])


def test_extrinsics_are_opencv_camera_to_world(env):
    obs, _ = env.reset(seed=0)
    extrinsics = obs["camera_extrinsics"].reshape(4, 4).astype(float)
    rotation = extrinsics[:3, :3]
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-6)
    np.testing.assert_allclose(extrinsics[3], [0, 0, 0, 1])
    np.testing.assert_allclose(extrinsics[:3, 3], env.camera.position, atol=1e-6)
    forward = rotation[:, 2]  # OpenCV z looks at the scene ...
    target = np.array(env.camera.target) - np.array(env.camera.position)
    np.testing.assert_allclose(forward, target / np.linalg.norm(target), atol=1e-6)
    assert rotation[2, 1] < 0  # ... and image y (down) points down in the world


def test_projected_point_lands_on_the_pixel_where_it_renders(env):
    env.reset(seed=2)
    segmentation = _segmentation(env)
    for k in range(len(env.episode.colors)):
        cap = env.model.geom(f"button{k}_cap").id
        top = env.data.geom_xpos[cap] + [0, 0, 0.01]
        u, v = np.round(env.project_points(top[None])[0]).astype(int)
        # The cap's top centre is drawn by the cap itself, and its neighbourhood too.
        window = segmentation[v - 1 : v + 2, u - 1 : u + 2]
        assert np.all(window[..., 0] == cap), f"button {k}: pixel ({u}, {v}) shows {window[..., 0].tolist()}"


def test_deprojecting_table_pixels_from_rendered_depth_within_3mm(env):
    obs, _ = env.reset(seed=0)
    segmentation = _segmentation(env)
    table = env.model.geom("table_top").id
    rows, cols = np.nonzero(
        (segmentation[..., 0] == table) & (segmentation[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
    )
    assert len(rows) > 5000
    pixels = np.stack([cols, rows], axis=1).astype(float)
    k = obs["camera_intrinsics"].reshape(3, 3).astype(float)
    extrinsics = obs["camera_extrinsics"].reshape(4, 4).astype(float)
    points = deproject(pixels, obs["depth"][rows, cols], k, extrinsics)
    assert np.abs(points[:, 2]).max() < 3e-3  # the table top is the plane z = 0
    # Round trip: the deprojected points project back onto their pixels.
    back, depth = project(points, k, extrinsics)
    np.testing.assert_allclose(back, pixels, atol=1e-3)
    np.testing.assert_allclose(depth, obs["depth"][rows, cols], rtol=1e-5)


def test_contact_points_are_visible_at_reset():
    # The oracle's contact point is what a policy must point at: not hidden behind anything.
    for task in ["place_object", "open_drawer", "press_button", "wipe_board"]:
        env = A0TabletopEnv(task=task)
        for seed in range(3):
            obs, _ = env.reset(seed=seed)
            point = env.task_oracle().contact_point
            pixel, depth = project(point[None], env.camera_intrinsics, env.camera_extrinsics)
            u, v = np.round(pixel[0]).astype(int)
            assert 0 <= u < 224 and 0 <= v < 224, (task, seed, pixel)
            assert abs(obs["depth"][v, u] - depth[0]) < 0.01, (task, seed)
        env.close()


def test_step_follows_joint_targets_and_gripper(env):
    env.reset(seed=0)
    target = env.robot_spec.home + np.array([0.1, 0.1, 0.0, 0.1, 0.0, -0.1, 0.0])
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(np.append(target, 1.0).astype(np.float32))
    np.testing.assert_allclose(obs["agent_pos"][:7], target, atol=5e-3)
    assert obs["agent_pos"][7] < 5e-3  # closed
    assert reward == 0.0 and not terminated and not truncated


def test_actions_are_clipped_to_the_joint_limits(env):
    env.reset(seed=0)
    far = np.append(env.robot_spec.joint_limits[:, 1] + 1.0, 2.0)
    env.step(far)
    np.testing.assert_allclose(env.data.ctrl[env._arm_actuators], env.robot_spec.joint_limits[:, 1])
    assert env.data.ctrl[env._gripper_actuator] == 1.0


def test_bad_actions_are_refused(env):
    env.reset(seed=0)
    with pytest.raises(
        ValueError,
        match=r"shape \(8,\) \(7 joint targets \+ 1 gripper command for the panda\), got \(7,\)",
    ):
        env.step(np.zeros(7))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.full(8, np.nan))


def test_success_terminates_with_reward():
    env = A0TabletopEnv(task="open_drawer", obs_mode="state")
    env.reset(seed=0)
    env.data.qpos[env.model.joint("drawer_slide").qposadr[0]] = 0.12
    hold = np.append(env.joint_positions(), 0.0)
    _, reward, terminated, _, info = env.step(hold)
    assert info["is_success"] and reward == 1.0 and terminated
    lazy = A0TabletopEnv(task="open_drawer", obs_mode="state", terminate_on_success=False)
    lazy.reset(seed=0)
    lazy.data.qpos[lazy.model.joint("drawer_slide").qposadr[0]] = 0.12
    assert lazy.step(hold)[2] is False


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"task": "stack_blocks"}, "Unknown a0_tabletop task 'stack_blocks'; choose one of"),
        ({"robot": "ur5"}, r"Unknown robot 'ur5'; choose one of \['kinova_gen3', 'panda', 'ur5e'\]"),
        ({"fps": 7}, r"fps=7 does not divide the physics rate \(500 Hz\)"),
        ({"obs_mode": "depth"}, "Unknown obs_mode 'depth'"),
        ({"render_mode": "human"}, "Unsupported render_mode 'human'"),
    ],
)
def test_bad_configuration_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        A0TabletopEnv(**kwargs)


def test_step_before_reset_is_refused():
    with pytest.raises(RuntimeError, match=r"Call reset\(\) before step\(\)"):
        A0TabletopEnv(obs_mode="state").step(np.zeros(8))


def test_gym_make_with_time_limit():
    env = gym.make(GYM_ID, task="wipe_board", robot="kinova_gen3", obs_mode="state", max_episode_steps=3)
    obs, _ = env.reset(seed=0)
    assert "wipe" in env.unwrapped.task_description or "erase" in env.unwrapped.task_description
    hold = np.append(env.unwrapped.robot_spec.home, 0.0)
    truncated = [env.step(hold)[3] for _ in range(3)]
    assert truncated == [False, False, True]
    env.close()


def test_lerobot_make_env_and_preprocess_observation():
    from lerobot.envs.factory import make_env, make_env_config
    from lerobot.envs.utils import env_to_policy_features, preprocess_observation

    cfg = make_env_config(
        "a0_tabletop",
        task="place_object",
        robot="kinova_gen3",
        episode_length=5,
        observation_height=64,
        observation_width=80,
    )
    assert isinstance(cfg, A0TabletopEnvConfig)
    assert cfg.gym_kwargs["max_episode_steps"] == 5 and cfg.gym_kwargs["robot"] == "kinova_gen3"
    vec = make_env(cfg, n_envs=2)["a0_tabletop"][0]
    obs, _ = vec.reset(seed=[0, 1])
    batch = preprocess_observation(obs)
    assert batch["observation.images.front"].shape == (2, 3, 64, 80)
    assert batch["observation.depth"].shape == (2, 64, 80)
    assert batch["observation.state"].shape == (2, 8)
    assert batch["observation.camera_intrinsics"].shape == (2, 9)
    assert batch["observation.camera_extrinsics"].shape == (2, 16)
    assert len(set(vec.call("task_description"))) >= 1 and vec.call("task") == (
        "place_object",
        "place_object",
    )
    assert vec.call("_max_episode_steps") == (5, 5)
    features = env_to_policy_features(cfg)
    assert features["observation.images.front"].shape == (3, 64, 80)
    assert set(features) == {
        "action",
        "observation.state",
        "observation.images.front",
        "observation.depth",
        "observation.camera_intrinsics",
        "observation.camera_extrinsics",
    }
    vec.close()


def test_env_config_refuses_unknown_choices():
    with pytest.raises(
        ValueError,
        match=r"Unknown robot 'ur5'; choose one of \['panda', 'kinova_gen3', 'ur5e'\] \(--env.robot\)",
    ):
        A0TabletopEnvConfig(robot="ur5")
    with pytest.raises(ValueError, match=r"Unknown a0_tabletop task 'fold_towel'"):
        A0TabletopEnvConfig(task="fold_towel")


def test_cli_flags_parse_into_the_env_config():
    import draccus
    from lerobot.envs.configs import EnvConfig

    @dataclass
    class EvalLike:
        env: EnvConfig | None = None

    cfg = draccus.parse(
        EvalLike,
        args=[
            "--env.type=a0_tabletop",
            "--env.task=open_drawer",
            "--env.robot=kinova_gen3",
            "--env.episode_length=50",
        ],
    )
    assert isinstance(cfg.env, A0TabletopEnvConfig)
    assert cfg.env.gym_kwargs == {
        "task": "open_drawer",
        "robot": "kinova_gen3",
        "fps": 10,
        "observation_height": 224,
        "observation_width": 224,
        "obs_mode": "rgbd",
        "render_mode": "rgb_array",
        "terminate_on_success": True,
        "max_episode_steps": 50,
    }


def test_render_task_pictures_with_the_oracle_drawn(tmp_path):
    from PIL import Image

    from lerobot_a0.benchmarks.tabletop.task_pictures import draw_oracle, render_task_pictures

    plain = render_task_pictures(tmp_path / "plain", seed=1, size=112, tasks=["place_object", "press_button"])
    drawn = render_task_pictures(
        tmp_path / "drawn", seed=1, size=112, annotate=draw_oracle, tasks=["place_object", "press_button"]
    )
    assert [p.name for p in drawn] == ["place_object.png", "press_button.png"]
    for a, b in zip(plain, drawn, strict=True):
        image_a, image_b = np.asarray(Image.open(a)), np.asarray(Image.open(b))
        assert image_a.shape == image_b.shape == (112, 112, 3)
        changed = np.any(image_a != image_b, axis=2)
        assert 20 < changed.sum() < 0.2 * changed.size  # the ring and the path, nothing else
        assert np.any(np.all(image_b == (255, 0, 60), axis=2))  # the contact ring's colour
