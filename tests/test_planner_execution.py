"""The action_execution planner end to end on rendered RGB-D: the Planner seam, plans, failures."""

import re

import numpy as np
import pytest
import torch

from lerobot_a0.fixtures.planner_scenes import Box, render_box_scene
from lerobot_a0.planner import available_planners, geometry as g, make_planner
from lerobot_a0.planner.execution import ActionExecutionPlanner, PlanningError

ROBOTS = ["panda", "kinova_gen3"]
FPS = 10


@pytest.fixture(scope="module")
def scene():
    cube = Box((0.5, 0.1, 0.025), (0.02, 0.02, 0.025), rgba=(0.8, 0.1, 0.1, 1))
    plate = Box((0.45, -0.15, 0.005), (0.07, 0.07, 0.005), rgba=(0.95, 0.95, 0.95, 1))
    return render_box_scene([cube, plate])


@pytest.fixture(scope="module", params=ROBOTS)
def planner(request):
    return ActionExecutionPlanner(robot=request.param, fps=FPS)


def _uv(scene, world_points):
    return g.project(np.asarray(world_points, float), scene.intrinsics, scene.extrinsics) / 224.0


PLACE_PATH = [
    [0.5, 0.1, 0.05],
    [0.49, 0.05, 0.13],
    [0.47, -0.03, 0.13],
    [0.45, -0.1, 0.1],
    [0.45, -0.15, 0.06],
]


def _state(planner):
    spec = planner.robot.spec
    return np.concatenate([spec.home, [spec.max_opening]])


def test_a_pick_and_place_plan_is_smooth_within_limits_and_reaches_its_keyframes(scene, planner):
    spec, kin = planner.robot.spec, planner.robot.kinematics
    plan = planner.plan_episode(
        _uv(scene, PLACE_PATH),
        scene.depth,
        scene.intrinsics,
        scene.extrinsics,
        _state(planner),
        "put the red cube on the plate",
    )
    actions = plan.actions
    assert actions.dtype == np.float32 and actions.shape[1] == 8 and np.isfinite(actions).all()
    joints = actions[:, :7].astype(np.float64)
    assert np.all(joints >= spec.joint_limits[:, 0] - 1e-5) and np.all(
        joints <= spec.joint_limits[:, 1] + 1e-5
    )
    steps = np.abs(np.diff(np.vstack([spec.home, joints]), axis=0))
    assert np.all(steps <= spec.velocity_limits / FPS + 1e-4)
    # The contact is the cube's top; the grasp closes across it and sits inside it.
    np.testing.assert_allclose(plan.contact, [0.5, 0.1, 0.05], atol=0.003)
    assert plan.grasp.width == pytest.approx(0.04, abs=0.008)
    grasp_pose = kin.forward(joints[plan.keyframe_step("grasp")])
    np.testing.assert_allclose(grasp_pose[:3, 3], plan.grasp.position, atol=0.002)
    np.testing.assert_allclose(grasp_pose[:3, 2], [0, 0, -1], atol=0.02)
    # Set down on the plate: the cube's top ends 1 cm (the plate) higher than it started.
    assert plan.waypoints_3d[-1][2] == pytest.approx(0.06, abs=0.004)
    np.testing.assert_allclose(plan.waypoints_3d[-1][:2], [0.45, -0.15], atol=0.01)
    release_pose = kin.forward(joints[plan.keyframe_step("release")])
    np.testing.assert_allclose(
        release_pose[:3, 3], plan.waypoints_3d[-1] + plan.grasp.position - plan.contact, atol=0.002
    )
    # Gripper: open on the way in, closed while carrying, open at the end.
    gripper = actions[:, 7]
    assert gripper[plan.keyframe_step("grasp")] == spec.gripper_open
    assert gripper[plan.keyframe_step("close")] == spec.gripper_closed
    assert gripper[plan.keyframe_step("waypoint 2 (above_target)")] == spec.gripper_closed
    assert gripper[-1] == spec.gripper_open
    assert [k.name for k in plan.keyframes][:4] == ["pre-grasp", "grasp", "close", "lift"]


def test_a_press_plan_pushes_the_closed_fingertips_past_the_contact(scene, planner):
    kin, spec = planner.robot.kinematics, planner.robot.spec
    top = [0.5, 0.1, 0.05]
    plan = planner.plan_episode(
        _uv(scene, [top] * 5),
        scene.depth,
        scene.intrinsics,
        scene.extrinsics,
        _state(planner),
        "press the red button",
    )
    assert plan.interaction == "press" and plan.grasp is None
    assert [k.name for k in plan.keyframes] == ["pre-press", "touch", "press", "retreat"]
    press = kin.forward(plan.actions[plan.keyframe_step("press"), :7].astype(np.float64))
    expected = plan.contact[2] + planner.robot.tip_extension - planner.motion.press_depth
    assert press[2, 3] == pytest.approx(expected, abs=0.002)
    assert np.all(plan.actions[:, 7] == spec.gripper_closed)


def test_the_planner_seam_batches_and_pads(scene):
    assert "action_execution" in available_planners()
    planner = make_planner("action_execution", robot="panda", fps=FPS)
    assert planner.action_dim(5) == 8
    place = _uv(scene, PLACE_PATH)
    press = _uv(scene, [[0.5, 0.1, 0.05]] * 5)
    n = 2
    observation = {
        "observation.depth": torch.from_numpy(np.stack([scene.depth] * n)),
        "observation.camera_intrinsics": torch.from_numpy(np.stack([scene.intrinsics] * n)),
        "observation.camera_extrinsics": torch.from_numpy(np.stack([scene.extrinsics] * n)),
        "observation.state": torch.from_numpy(np.stack([_state(planner)] * n)).float(),
        "task": ["put the red cube on the plate", "press the red button"],
    }
    actions = planner.plan(torch.tensor(np.stack([place, press]), dtype=torch.float32), observation)
    plans = planner.last_plans
    assert actions.shape == (2, max(len(p.actions) for p in plans), 8) and actions.dtype == torch.float32
    for b, plan in enumerate(plans):
        np.testing.assert_allclose(actions[b, : len(plan.actions)].numpy(), plan.actions)
        np.testing.assert_allclose(
            actions[b, len(plan.actions) :].numpy(),
            np.broadcast_to(plan.actions[-1], (len(actions[b]) - len(plan.actions), 8)),
        )
    assert [p.interaction for p in plans] == ["grasp", "press"]


def test_missing_observation_keys_are_named(scene):
    planner = ActionExecutionPlanner(robot="panda")
    with pytest.raises(KeyError, match=r"needs \['observation.depth'\].*camera_extrinsics and agent_pos"):
        planner.plan(
            torch.zeros(1, 5, 2),
            {"observation.camera_intrinsics": 0, "observation.camera_extrinsics": 0, "observation.state": 0},
        )


def test_a_contact_on_a_depth_hole_fails_clearly_or_holds(scene):
    depth = scene.depth.copy()
    depth[:, :] = 0.0
    uv = _uv(scene, PLACE_PATH)
    planner = ActionExecutionPlanner(robot="panda", fps=FPS)
    with pytest.raises(PlanningError, match=r"waypoint 0 \(the contact point, uv .*\): no valid depth"):
        planner.plan_episode(
            uv, depth, scene.intrinsics, scene.extrinsics, _state(planner), "put it on the plate"
        )
    holding = ActionExecutionPlanner(robot="panda", fps=FPS, on_failure="hold")
    observation = {
        "observation.depth": torch.from_numpy(depth[None]),
        "observation.camera_intrinsics": torch.from_numpy(scene.intrinsics[None]),
        "observation.camera_extrinsics": torch.from_numpy(scene.extrinsics[None]),
        "observation.state": torch.from_numpy(_state(planner)[None]).float(),
        "task": ["put it on the plate"],
    }
    actions = holding.plan(torch.tensor(uv[None], dtype=torch.float32), observation)
    assert actions.shape == (1, FPS, 8)
    np.testing.assert_allclose(
        actions[0, :, :7].numpy(), np.broadcast_to(planner.robot.spec.home, (FPS, 7)), atol=1e-6
    )
    assert "no valid depth" in holding.last_failures[0]


def test_a_contact_on_the_bare_table_has_no_grasp(scene):
    planner = ActionExecutionPlanner(robot="panda", fps=FPS)
    uv = _uv(scene, [[0.3, 0.3, 0.0]] * 5)
    with pytest.raises(PlanningError, match="no feasible grasp around the contact point"):
        planner.plan_episode(
            uv, scene.depth, scene.intrinsics, scene.extrinsics, _state(planner), "pick up the cup"
        )


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="interaction must be 'auto', 'grasp' or 'press'"):
        ActionExecutionPlanner(interaction="poke")
    with pytest.raises(ValueError, match="Unknown robot 'ur5'"):
        ActionExecutionPlanner(robot="ur5")


def test_waypoints_on_the_image_border_are_lifted_not_refused(scene):
    planner = ActionExecutionPlanner(robot="panda", fps=FPS)
    uv = _uv(scene, PLACE_PATH)
    uv[-1] = [1.0, 1.0]  # allowed by the contract; pixel (224, 224) itself is half a pixel off the image
    with pytest.raises(PlanningError) as failure:  # the table corner there is out of the Panda's reach
        planner.plan_episode(
            uv,
            scene.depth,
            scene.intrinsics,
            scene.extrinsics,
            _state(planner),
            "put the red cube on the plate",
        )
    assert "waypoint 4" in str(failure.value) and "cannot reach" in str(failure.value)
    assert "outside the 224x224 depth image" not in str(failure.value)


def test_an_unreachable_retreat_ends_the_plan_at_the_release(scene):
    planner = ActionExecutionPlanner(robot="panda", fps=FPS, motion={"retreat_distance": 1.5})
    plan = planner.plan_episode(
        _uv(scene, PLACE_PATH),
        scene.depth,
        scene.intrinsics,
        scene.extrinsics,
        _state(planner),
        "put the red cube on the plate",
    )
    assert plan.keyframes[-1].name == "release"
    assert plan.actions[-1, 7] == planner.robot.spec.gripper_open


def test_a_contact_just_past_the_silhouette_snaps_onto_the_object(scene):
    """A contact 3 px beyond the cube's far top edge: its depth ray hits the table centimetres
    behind the cube, where nothing is graspable; the planner snaps to the nearest pixel that stands
    above that and grasps the cube."""
    edge = g.project(np.array([[0.48, 0.1, 0.05]]), scene.intrinsics, scene.extrinsics)[0]
    pixel = edge - [0.0, 3.0]  # up in the image: farther from the camera
    behind = g.lift_pixels(pixel[None], scene.depth, scene.intrinsics, scene.extrinsics)[0]
    assert behind[2] < 0.005 and np.linalg.norm(behind[:2] - [0.5, 0.1]) > 0.04  # on the table, behind
    uv = _uv(scene, PLACE_PATH)
    uv[0] = pixel / 224.0
    args = (uv, scene.depth, scene.intrinsics, scene.extrinsics)
    exact = ActionExecutionPlanner(robot="panda", fps=FPS, contact_snap_radius=0.0)
    with pytest.raises(PlanningError, match="no feasible grasp around the contact point"):
        exact.plan_episode(*args, _state(exact), "put the red cube on the plate")
    planner = ActionExecutionPlanner(robot="panda", fps=FPS)
    plan = planner.plan_episode(*args, _state(planner), "put the red cube on the plate")
    assert plan.contact[2] > 0.04 and np.linalg.norm(plan.contact[:2] - [0.5, 0.1]) < 0.025
    assert np.linalg.norm(plan.grasp.position[:2] - [0.5, 0.1]) < 0.02  # between the jaws: the cube


def test_the_snap_radius_must_be_a_fraction_of_the_image():
    with pytest.raises(ValueError, match="contact_snap_radius is a fraction of the image width"):
        ActionExecutionPlanner(contact_snap_radius=8)


def _kind_by_message(message: str) -> str:
    """How the closed-loop benchmark used to classify a failure from its message alone."""
    if "grasp" in message.lower():
        return "no_grasp"
    if re.search(r"\bik\b|reach|joint", message, re.IGNORECASE):
        return "ik_infeasible"
    return "no_plan"


def test_every_planning_failure_has_the_kind_its_message_names(scene):
    """One triggered failure per raise site: its ``kind`` is what its message says."""
    place, corner = _uv(scene, PLACE_PATH), np.full((5, 2), 1.0)
    bare_table = _uv(scene, [[0.3, 0.3, 0.0]] * 5)
    cases = {  # name: (planner settings, waypoints, depth, the kind expected)
        "NaN waypoints": ({}, np.full((5, 2), np.nan), scene.depth, "no_plan"),
        "a depth hole": ({}, place, np.zeros_like(scene.depth), "no_plan"),
        "nothing to grasp": ({}, bare_table, scene.depth, "no_grasp"),
        "no grasp the arm executes": ({}, np.vstack([place[:4], corner[:1]]), scene.depth, "no_grasp"),
        "a press out of reach": ({"interaction": "press"}, corner, scene.depth, "ik_infeasible"),
    }
    for name, (settings, uv, depth, expected) in cases.items():
        planner = ActionExecutionPlanner(robot="panda", fps=FPS, **settings)
        with pytest.raises(PlanningError) as failure:
            planner.plan_episode(uv, depth, scene.intrinsics, scene.extrinsics, _state(planner), "do it")
        assert failure.value.kind == expected == _kind_by_message(str(failure.value)), name
    holding = ActionExecutionPlanner(robot="panda", fps=FPS, on_failure="hold")
    observation = {
        "observation.depth": torch.from_numpy(scene.depth[None]),
        "observation.camera_intrinsics": torch.from_numpy(scene.intrinsics[None]),
        "observation.camera_extrinsics": torch.from_numpy(scene.extrinsics[None]),
        "observation.state": torch.from_numpy(_state(holding)[None]).float(),
        "task": ["pick up the cup"],
    }
    holding.plan(torch.tensor(bare_table[None], dtype=torch.float32), observation)
    assert holding.last_errors[0].kind == "no_grasp"
    assert str(holding.last_errors[0]) == holding.last_failures[0]
