"""The a0_metaworld env on LeRobot's Meta-World env: its extra keys, its geometry in LeRobot's image
convention, the mocap controller on the real Sawyer, and expert labels on the named object."""

import numpy as np
import pytest

from lerobot_a0.data.contract import (
    ENV_CAMERA_EXTRINSICS,
    ENV_CAMERA_INTRINSICS,
    ENV_DEPTH,
    ENV_PIXELS,
    ENV_STATE,
)
from lerobot_a0.planner.mocap import OPEN, MocapMotion, mocap_actions

pytest.importorskip("metaworld", reason="Meta-World is not installed (pip install -e '.[metaworld]')")

SIZE = 64  # px: the observation size of these tests (the geometry does not depend on it)


@pytest.fixture(scope="module")
def push_env():
    from lerobot_a0.metaworld.env import A0MetaworldEnv

    env = A0MetaworldEnv("push-v3", observation_size=SIZE)
    yield env
    env.close()


def test_the_env_gives_rgbd_state_and_calibration_in_lerobots_image_convention(push_env):
    import mujoco

    from lerobot_a0.camera import project

    observation, info = push_env.reset(seed=1000)
    assert (
        observation[ENV_PIXELS]["top"].shape == (SIZE, SIZE, 3)
        and observation[ENV_PIXELS]["top"].dtype == np.uint8
    )
    assert observation[ENV_DEPTH].shape == (SIZE, SIZE) and observation[ENV_STATE].shape == (4,)
    assert observation[ENV_CAMERA_INTRINSICS].shape == (9,) and observation[ENV_CAMERA_EXTRINSICS].shape == (
        16,
    )
    assert info["is_success"] is False and info["park_steps"] == push_env.park_steps > 0
    sawyer = push_env.sawyer
    np.testing.assert_allclose(observation[ENV_STATE][:3], sawyer.get_endeff_pos(), atol=1e-6)
    # The puck projects onto itself in the (turned) segmentation, and depth there is its surface.
    intrinsics, camera_to_world = push_env.calibration()
    pixel, camera_z = project(sawyer._get_pos_objects()[None], intrinsics, camera_to_world)
    renderer = mujoco.Renderer(sawyer.model, SIZE, SIZE)
    renderer.enable_segmentation_rendering()
    renderer.update_scene(sawyer.data, camera="corner2")
    segmentation = renderer.render()[::-1, ::-1, 0]
    renderer.close()
    column, row = np.round(pixel[0]).astype(int)
    puck_geoms = {
        g for g in range(sawyer.model.ngeom) if sawyer.model.geom_bodyid[g] == sawyer.model.body("obj").id
    }
    assert segmentation[row, column] in puck_geoms
    assert abs(observation[ENV_DEPTH][row, column] - camera_z[0]) < 0.03
    # What lerobot-eval films is the frame the policy saw.
    np.testing.assert_array_equal(push_env.render(), observation[ENV_PIXELS]["top"])


def test_the_controller_reaches_a_target_within_5_mm(push_env):
    observation, _ = push_env.reset(seed=1001)
    start = observation[ENV_STATE][:3].astype(np.float64)
    target = start + [0.08, 0.06, -0.05]  # in free space above the table
    motion = MocapMotion(episode_steps=60)
    for action in mocap_actions(start, target[None], [OPEN], motion):
        observation, *_ = push_env.step(action.astype(np.float32))
    assert np.linalg.norm(observation[ENV_STATE][:3] - target) < 0.005


def test_expert_labels_land_on_the_object_and_leave_the_scene_as_it_was(push_env):
    from lerobot_a0.camera import project
    from lerobot_a0.metaworld.labels import expert_waypoints

    observation, _ = push_env.reset(seed=1002)
    sawyer = push_env.sawyer
    before = sawyer.data.qpos.copy(), sawyer.curr_path_length
    waypoints, track = expert_waypoints(push_env)
    assert track.success and waypoints.shape == (5, 2) and waypoints.dtype == np.float32
    np.testing.assert_array_equal(sawyer.data.qpos, before[0])
    assert sawyer.curr_path_length == before[1]
    intrinsics, camera_to_world = push_env.calibration()
    puck_pixel, _ = project(sawyer._get_pos_objects()[None], intrinsics, camera_to_world)
    assert np.linalg.norm(waypoints[0] * SIZE - puck_pixel[0]) < 0.05 * SIZE  # the contact is at the puck
    goal_pixel, _ = project(sawyer._target_pos[None], intrinsics, camera_to_world)
    assert np.linalg.norm(waypoints[-1] * SIZE - goal_pixel[0]) < 0.08 * SIZE  # the path ends at the goal
    assert np.linalg.norm(waypoints[-1] - waypoints[0]) > 0.1  # and it goes somewhere


def test_the_first_frame_is_taken_with_the_hand_parked_and_the_parking_counts_against_the_episode(push_env):
    from lerobot_a0.metaworld.env import PARK

    observation, info = push_env.reset(seed=1003)
    assert np.linalg.norm(push_env.sawyer.data.body("hand").xpos - PARK) < 0.01 and push_env.hand_parked()
    assert push_env.sawyer.curr_path_length == info["park_steps"]
    np.testing.assert_allclose(observation[ENV_STATE][:3], push_env.sawyer.get_endeff_pos(), atol=1e-6)
    assert observation[ENV_STATE][3] > 0.9  # parked with the fingers open
    # LeRobot's reset state is kept: the hand started at Meta-World's own start pose, the puck as now.
    start = push_env.start_state.physics
    push_env.start_state.restore(push_env.sawyer)
    np.testing.assert_allclose(push_env.sawyer.data.mocap_pos[0], push_env.sawyer.hand_init_pos, atol=1e-6)
    assert push_env.sawyer.curr_path_length == 0
    np.testing.assert_array_equal(push_env.start_state.physics, start)


def test_the_oracle_relabels_the_frame_at_which_the_hand_comes_back_to_the_park_pose():
    from lerobot_a0.data.contract import ENV_ORACLE_WAYPOINTS
    from lerobot_a0.metaworld.env import PARK, A0MetaworldEnv
    from lerobot_a0.metaworld.labels import ExpertWaypoints

    env = ExpertWaypoints(A0MetaworldEnv("push-v3", observation_size=SIZE))
    try:
        observation, info = env.reset(seed=1004)
        first = observation[ENV_ORACLE_WAYPOINTS].copy()
        assert info["expert_success"]
        # Push the puck aside by hand-written moves, then come back: the labels follow the puck.
        sawyer = env.unwrapped.sawyer
        puck = sawyer._get_pos_objects().copy()
        start = observation[ENV_STATE][:3].astype(np.float64)
        lift = np.array([0.0, 0.0, MocapMotion().tcp_below_hand])
        keyframes = np.array([puck + [0.08, 0, 0.1], puck + [0.08, 0, 0.01], puck + [-0.04, 0, 0.01]]) + lift
        keyframes = np.vstack([keyframes, keyframes[-1] + [0, 0, 0.1], PARK])
        moves = mocap_actions(start, keyframes, [1.0] * len(keyframes), MocapMotion(), hold=False)
        for action in moves:
            observation, _, terminated, truncated, _ = env.step(action.astype(np.float32))
            assert not (terminated or truncated)
        assert np.linalg.norm(sawyer._get_pos_objects()[:2] - puck[:2]) > 0.03  # the puck moved
        assert env.unwrapped.hand_parked()
        assert np.linalg.norm(observation[ENV_ORACLE_WAYPOINTS][0] - first[0]) > 0.02
        assert env.last_track.success  # the expert's labels from where the puck is now
    finally:
        env.close()
