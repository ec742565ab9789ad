"""Meta-World through LeRobot's env (`lerobot_a0.metaworld`) and the Sawyer's planner
(`lerobot_a0.planner.mocap`): task names, the env's extra keys, its geometry in LeRobot's image
convention, the mocap controller, and expert labels that land on the named object."""

import numpy as np
import pytest
import torch

from lerobot_a0.data.contract import (
    CAMERA_EXTRINSICS,
    CAMERA_INTRINSICS,
    DEPTH,
    ENV_DEPTH,
    ENV_ORACLE_WAYPOINTS,
    ENV_STATE,
    STATE,
    TASK,
)
from lerobot_a0.metaworld import A0MetaworldEnvConfig, A0MetaworldOracleEnvConfig, resolve_tasks, task_groups
from lerobot_a0.planner import make_planner
from lerobot_a0.planner.mocap import CLOSED, OPEN, MocapMotion, mocap_actions

SIZE = 64  # px: the tests' observation size (the geometry does not depend on it)


# ---------------------------------------------------------------------------------- tasks, config
def test_tasks_groups_and_lists_resolve_as_lerobot_names_them():
    groups = task_groups()
    assert [len(groups[g]) for g in ("easy", "medium", "hard", "very_hard")] == [28, 11, 6, 5]
    assert len(resolve_tasks("mt50")) == 50 and len({t for _, t in resolve_tasks("mt50")}) == 50
    assert resolve_tasks("metaworld-push-v3, hard")[:2] == [("hard", "push-v3"), ("hard", "assembly-v3")]
    with pytest.raises(
        ValueError, match=r"Unknown Meta-World task 'push-v2' \(Meta-World 3 names end in -v3\)"
    ):
        resolve_tasks("push-v2")
    with pytest.raises(ValueError, match="names no Meta-World task"):
        resolve_tasks(" , ")


def test_the_config_declares_the_planners_keys():
    config = A0MetaworldOracleEnvConfig(task="reach-v3", observation_size=SIZE)
    assert config.features["pixels/top"].shape == (SIZE, SIZE, 3)
    assert config.features[ENV_DEPTH].shape == (SIZE, SIZE)
    assert config.features_map[ENV_DEPTH] == DEPTH and config.features_map[ENV_STATE] == STATE
    assert config.features[ENV_ORACLE_WAYPOINTS].shape == (5, 2)
    with pytest.raises(ValueError, match="Unknown Meta-World task 'reach'"):
        A0MetaworldEnvConfig(task="reach")


# ---------------------------------------------------------------------------------- the planner
def test_mocap_actions_integrate_to_every_keyframe_within_the_action_limits():
    motion = MocapMotion(episode_steps=200)
    start = np.array([0.0, 0.6, 0.2])
    # As the planner lays them out: above the contact, at it, the grip there, then the path.
    keyframes = np.array([[0.1, 0.7, 0.15], [0.1, 0.7, 0.05], [0.1, 0.7, 0.05], [-0.05, 0.8, 0.05]])
    actions = mocap_actions(start, keyframes, [OPEN, OPEN, CLOSED, CLOSED], motion)
    assert actions.shape == (200, 4) and np.abs(actions[:, :3]).max() <= motion.max_step / motion.action_scale
    mocap = start + np.cumsum(actions[:, :3] * motion.action_scale, axis=0)
    for keyframe in keyframes:  # every keyframe is passed exactly
        assert np.linalg.norm(mocap - keyframe, axis=1).min() < 1e-9
    np.testing.assert_allclose(mocap[-1], keyframes[-1], atol=1e-9)
    grip_start = int(np.nonzero(actions[:, 3] == CLOSED)[0][0])
    held = actions[grip_start : grip_start + motion.grip_steps]
    assert (held[:, :3] == 0).all()  # the fingers close with the hand still


def _flat_table_view(size=96, height=1.0):
    """A camera looking straight down from ``height`` m at a table at z = 0 (depth = height)."""
    focal = size / 2
    intrinsics = np.array([[focal, 0, (size - 1) / 2], [0, focal, (size - 1) / 2], [0, 0, 1.0]])
    camera_to_world = np.eye(4)
    camera_to_world[:3, :3] = np.diag([1.0, -1.0, -1.0])  # x right, y down the image, z down
    camera_to_world[:3, 3] = [0.0, 0.7, height]
    return np.full((size, size), height), intrinsics, camera_to_world


def test_the_planner_lifts_the_contact_and_pushes_along_the_path_at_its_height():
    depth, intrinsics, camera_to_world = _flat_table_view()
    planner = make_planner("mocap_gripper", motion={"episode_steps": 300, "replan": False})
    waypoints = torch.tensor([[[0.5, 0.5], [0.6, 0.5], [0.7, 0.5], [0.7, 0.6], [0.7, 0.6]]])
    observation = {
        DEPTH: torch.tensor(depth)[None],
        CAMERA_INTRINSICS: torch.tensor(intrinsics.ravel())[None],
        CAMERA_EXTRINSICS: torch.tensor(camera_to_world.ravel())[None],
        STATE: torch.tensor([[0.0, 0.6, 0.2, 1.0]]),
        TASK: ["Slide a plate into a cabinet"],
    }
    actions = planner.plan(waypoints, observation)
    assert actions.shape == (1, 300, 4)
    plan = planner.last_plans[0]
    assert plan.interaction == "push" and (actions[0, :, 3] == CLOSED).all()
    np.testing.assert_allclose(
        plan.contact, [0.0, 0.7, 0.0], atol=0.011
    )  # (u, v) = centre -> below the camera
    np.testing.assert_allclose(plan.path[:, 2], 0.0, atol=1e-9)  # pushed along the table
    # (u, v) = (0.7, 0.5): pixel x = 67.2, (67.2 - 47.5) / 48 m to the side at 1 m.
    np.testing.assert_allclose(plan.path[1, :2], [0.4104, 0.6896], atol=1e-3)
    hand = np.array([0.0, 0.6, 0.2]) + np.cumsum(actions[0, :, :3].numpy() * 0.01, axis=0)
    # The fingers meet the contact from behind: standoff back along the first move (+x in the world),
    # and end push_through past the last waypoint along the last move (-y), held inside the Sawyer's
    # mocap box (z >= 0.05 m).
    motion = MocapMotion()
    behind = np.array([-motion.standoff, 0.0, 0.0])
    np.testing.assert_allclose(
        plan.keyframes[1], np.maximum(plan.contact + behind + [0, 0, 0.045], motion.workspace_low), atol=1e-6
    )
    pushed = plan.path[-1] + behind + [0.0, -motion.push_through, motion.tcp_below_hand]
    expected = np.maximum(pushed, motion.workspace_low)
    np.testing.assert_allclose(hand[-1], expected, atol=1e-6)


def test_a_replanning_chunk_lets_go_and_ends_at_the_park_pose():
    depth, intrinsics, camera_to_world = _flat_table_view()
    planner = make_planner("mocap_gripper")  # replan is the default
    plan = planner.plan_episode(
        np.full((5, 2), 0.5), depth, intrinsics, camera_to_world, [0.0, 0.6, 0.2], "Pick and place a puck"
    )
    motion = planner.motion
    hand = np.array([0.0, 0.6, 0.2]) + np.cumsum(plan.actions[:, :3] * motion.action_scale, axis=0)
    np.testing.assert_allclose(hand[-1], motion.park, atol=1e-9)
    assert len(plan.actions) < motion.episode_steps and plan.actions[-1, 3] == OPEN
    released = int(np.nonzero(plan.actions[:, 3] == CLOSED)[0][-1]) + 1
    assert (plan.actions[released : released + motion.grip_steps, :3] == 0).all()  # let go, then rise
    assert plan.actions[released + motion.grip_steps, 2] > 0


def test_a_contact_on_a_depth_hole_holds_with_its_reason_or_raises():
    from lerobot_a0.planner.geometry import DepthLookupError

    depth, intrinsics, camera_to_world = _flat_table_view()
    depth[:, :48] = np.inf  # the left half of the view is sky
    observation = {
        DEPTH: torch.tensor(depth)[None].repeat(2, 1, 1),
        CAMERA_INTRINSICS: torch.tensor(intrinsics.ravel())[None].repeat(2, 1),
        CAMERA_EXTRINSICS: torch.tensor(camera_to_world.ravel())[None].repeat(2, 1),
        STATE: torch.tensor([[0.0, 0.6, 0.2, 1.0]]).repeat(2, 1),
        TASK: ["Push the puck", "Push the puck"],
    }
    waypoints = torch.tensor([[[0.1, 0.5]] * 5, [[0.8, 0.5], [0.9, 0.5], [0.9, 0.6], [0.9, 0.7], [0.9, 0.7]]])
    with pytest.raises(DepthLookupError, match="no valid depth"):
        make_planner("mocap_gripper").plan(waypoints, observation)
    planner = make_planner("mocap_gripper", on_failure="hold")
    actions = planner.plan(waypoints, observation)
    assert planner.last_plans[0] is None and "no valid depth" in planner.last_failures[0]
    assert planner.last_failures[1] is None and planner.last_plans[1] is not None
    assert actions.shape == (2, len(planner.last_plans[1].actions), 4)
    assert (actions[0, :, :3] == 0).all()  # the first holds still the whole chunk
    with pytest.raises(ValueError, match="on_failure must be one of"):
        make_planner("mocap_gripper", on_failure="skip")


def test_grasp_words_close_the_fingers_on_the_contact_and_the_errors_name_the_problem():
    depth, intrinsics, camera_to_world = _flat_table_view()
    planner = make_planner("mocap_gripper")
    plan = planner.plan_episode(
        np.full((5, 2), 0.5), depth, intrinsics, camera_to_world, [0.0, 0.6, 0.2], "Pick and place a puck"
    )
    assert plan.interaction == "grasp" and plan.actions[0, 3] == OPEN and plan.grips[2:-4] == [CLOSED] * 5
    motion = MocapMotion()  # straight down, "deeper on the ray" is lower
    assert plan.contact[2] == pytest.approx(-(motion.grasp_behind + motion.grasp_depth), abs=1e-6)
    with pytest.raises(KeyError, match=r"needs \['observation.depth'\]"):
        planner.plan(
            torch.zeros(1, 5, 2),
            {STATE: torch.zeros(1, 4)} | dict.fromkeys((CAMERA_INTRINSICS, CAMERA_EXTRINSICS)),
        )
    with pytest.raises(ValueError, match="waypoints must be finite"):
        planner.plan_episode(np.full((5, 2), np.nan), depth, intrinsics, camera_to_world, [0, 0.6, 0.2])
    with pytest.raises(ValueError, match="max_step must be in"):
        make_planner("mocap_gripper", motion={"max_step": 0.02})


def test_a_grasp_aims_behind_the_face_its_pixel_sees_on_the_same_ray():
    """A puck's pixel sees its front face; the fingers close around its centre, ``grasp_behind``
    deeper on that pixel's ray. A push stays on the face it touches."""
    from lerobot_a0.camera import deproject, uv_to_pixels

    depth, intrinsics, camera_to_world = _flat_table_view()
    waypoints = np.array([[0.6, 0.4], [0.7, 0.4], [0.7, 0.4], [0.7, 0.4], [0.7, 0.4]])
    planner = make_planner("mocap_gripper", motion={"grasp_behind": 0.03, "grasp_depth": 0.0})
    pixel = uv_to_pixels(waypoints[:1], 96, 96)
    _, held, _, _ = planner.lift(waypoints, depth, intrinsics, camera_to_world, "Push the puck to a goal")
    _, pushed, _, _ = planner.lift(waypoints, depth, intrinsics, camera_to_world, "Press a button")
    np.testing.assert_allclose(held, deproject(pixel, np.array([1.03]), intrinsics, camera_to_world)[0])
    np.testing.assert_allclose(pushed, deproject(pixel, np.array([1.0]), intrinsics, camera_to_world)[0])


def test_small_loose_objects_are_held_even_where_the_instruction_pushes_them():
    planner = make_planner("mocap_gripper")
    held = ["Push the puck to a goal", "Sweep a puck into a hole", "Push a mug under a coffee machine"]
    pushed = ["Push and close a drawer", "Can you press a button?", "Slide a plate into a cabinet"]
    assert [planner.interaction_for(text) for text in held] == ["grasp"] * 3
    assert [planner.interaction_for(text) for text in pushed] == ["push"] * 3
    assert make_planner("mocap_gripper", interaction="push").interaction_for(held[0]) == "push"


def test_a_push_goes_through_along_its_last_two_centimetres_not_its_last_wobble():
    """A press 6 cm down whose last waypoint ticks 2 mm back up (a model's noise): the push still
    goes ``push_through`` further down, along the path's last ``push_baseline``."""
    from lerobot_a0.planner.mocap import _pushed_through

    contact = np.array([0.0, 0.7, 0.30])
    path = np.array([[0.0, 0.7, 0.27], [0.0, 0.7, 0.24], [0.0, 0.7, 0.238], [0.0, 0.7, 0.240]])
    through = _pushed_through(contact, path, distance=0.06, baseline=0.02)
    np.testing.assert_allclose(through[-1], [0.0, 0.7, 0.18], atol=1e-9)
    np.testing.assert_array_equal(through[:-1], path[:-1])
    unmoved = np.repeat(contact[None], 4, axis=0)
    np.testing.assert_array_equal(_pushed_through(contact, unmoved, 0.06, 0.02), unmoved)


def test_a_contact_beside_a_near_surface_takes_that_surface_depth():
    """The TCP between two fingertips: its own pixel sees the table 1 m down, a button 3 px away
    stands 0.3 m high. With a contact window the contact lifts to the button's depth (plus the TCP's
    offset behind it), on the contact pixel's own ray; without one, to the table."""
    from lerobot_a0.planner.geometry import nearer_surface_depth

    depth, intrinsics, camera_to_world = _flat_table_view()
    depth[46:50, 51:55] = 0.7  # the button's top, 3 px right of the centre pixel (48, 48)
    centre = np.array([47.5, 47.5])
    assert nearer_surface_depth(depth, centre, 1.0, radius_px=2, jump=0.03) is None
    assert nearer_surface_depth(depth, centre, 1.0, radius_px=4, jump=0.03) == pytest.approx(0.7)
    assert nearer_surface_depth(depth, centre, 1.0, radius_px=4, jump=0.5) is None
    waypoints = np.full((5, 2), 0.5)
    plain = make_planner("mocap_gripper", motion={"contact_window": 0.0}).plan_episode(
        waypoints, depth, intrinsics, camera_to_world, [0.0, 0.6, 0.2], "Press a button"
    )
    window = make_planner("mocap_gripper", motion={"contact_window": 0.05, "contact_behind": 0.02})
    near = window.plan_episode(
        waypoints, depth, intrinsics, camera_to_world, [0.0, 0.6, 0.2], "Press a button"
    )
    assert plain.contact[2] == pytest.approx(0.0, abs=1e-6)
    assert near.contact[2] == pytest.approx(1.0 - 0.72, abs=1e-6)  # 0.7 m seen, 2 cm behind it
    below_camera = np.array([0.0, 0.7])  # on the same ray: the offset from the camera scales with depth
    np.testing.assert_allclose(near.contact[:2] - below_camera, (plain.contact[:2] - below_camera) * 0.72)


def test_axis_paths_lift_vertically_and_carry_horizontally_along_each_ray():
    """A grasped puck lifted 10 cm straight up, then carried 20 cm sideways at that height: with
    ``carry_path="axis"`` the waypoints' rays give back those points exactly; the rule carries it
    ``clearance`` above what the depth shows instead."""
    from lerobot_a0.camera import pixels_to_uv, project

    depth, intrinsics, camera_to_world = _flat_table_view()
    camera_to_world = camera_to_world.copy()
    camera_to_world[:3, :3] = camera_to_world[:3, :3] @ np.array(  # tilted 30 degrees, as corner2 is
        [[1, 0, 0], [0, np.cos(0.5), -np.sin(0.5)], [0, np.sin(0.5), np.cos(0.5)]]
    )
    contact = np.array([0.0, 0.6, 0.02])
    path = np.array([[0.0, 0.6, 0.07], [0.0, 0.6, 0.12], [0.1, 0.6, 0.12], [0.2, 0.6, 0.12]])
    pixels, camera_depth = project(np.vstack([contact, path]), intrinsics, camera_to_world)
    depth = np.full_like(depth, 2.0)
    u, v = np.round(pixels[0]).astype(int)
    depth[v - 1 : v + 2, u - 1 : u + 2] = camera_depth[0]  # the puck under the contact
    waypoints = pixels_to_uv(pixels, 96, 96)
    # The test's contact is the puck's seen top (carry_path="axis" by default).
    planner = make_planner("mocap_gripper", motion={"grasp_behind": 0.0, "grasp_depth": 0.0})
    lifted_waypoints = planner.lift(waypoints, depth, intrinsics, camera_to_world, "Pick up the puck")
    interaction, lifted, carried, _ = lifted_waypoints
    assert interaction == "grasp"
    np.testing.assert_allclose(lifted, contact, atol=0.01)
    np.testing.assert_allclose(carried, path, atol=0.01)
    _, _, ruled, _ = make_planner("mocap_gripper", motion={"carry_path": "rule"}).lift(
        waypoints, depth, intrinsics, camera_to_world, "Pick up the puck"
    )
    assert np.abs(ruled - path).max() > 0.05
    with pytest.raises(ValueError, match="carry_path must be one of"):
        make_planner("mocap_gripper", motion={"carry_path": "spline"})


def test_plan_points_is_plan_episode_from_the_lifted_targets():
    depth, intrinsics, camera_to_world = _flat_table_view()
    planner = make_planner("mocap_gripper")
    waypoints = np.array([[0.5, 0.5], [0.6, 0.5], [0.7, 0.5], [0.7, 0.6], [0.7, 0.6]])
    plan = planner.plan_episode(
        waypoints, depth, intrinsics, camera_to_world, [0.0, 0.6, 0.2], "Push the puck"
    )
    again = planner.plan_points(plan.contact, plan.path, [0.0, 0.6, 0.2], plan.interaction)
    np.testing.assert_array_equal(again.actions, plan.actions)
    with pytest.raises(ValueError, match="interaction must be 'grasp' or 'push'"):
        planner.plan_points(plan.contact, plan.path, [0.0, 0.6, 0.2], "auto")


def test_a_carried_object_is_set_down_as_high_above_the_target_as_it_stood_above_its_support():
    """A 6 cm block on the table, grasped 3 cm above the table and set down on a 10 cm shelf, its
    first waypoint over the shelf: the rule sets the grasp point 3 cm above the shelf. (The support
    is what is seen around the contact, the table, not what the first post-contact waypoint sees.)"""
    depth, intrinsics, camera_to_world = _flat_table_view()
    depth[40:56, 40:56] = 1.0 - 0.06  # the block under the contact (the centre)
    depth[30:66, 66:96] = 1.0 - 0.10  # the shelf, right of it
    planner = make_planner(
        "mocap_gripper", motion={"carry_path": "rule", "grasp_behind": 0.0, "grasp_depth": 0.03}
    )
    waypoints = np.array([[0.5, 0.5], [0.82, 0.5], [0.82, 0.5], [0.82, 0.5], [0.82, 0.5]])
    _, contact, path, levels = planner.lift(waypoints, depth, intrinsics, camera_to_world, "Pick the block")
    assert contact[2] == pytest.approx(0.03, abs=1e-6)
    assert levels[-1] == "at_target_level"
    assert path[-1, 2] == pytest.approx(0.10 + 0.03, abs=1e-3)  # the shelf's top plus the grasp's height
