"""The two arms: published kinematics, frame conventions, pose holding and the gripper."""

import mujoco
import numpy as np
import pytest
from robot_checks import worst_tcp_drift

from lerobot_a0.robots import available_robots, get_robot_spec
from lerobot_a0.robots.kinematics import forward_kinematics
from lerobot_a0.robots.kinova_gen3 import kinova_gen3_description
from lerobot_a0.robots.panda import panda_description
from lerobot_a0.sim.scene import robot_model

ROBOTS = ["panda", "kinova_gen3"]


def _at_home(name):
    spec = get_robot_spec(name)
    model = robot_model(name)
    data = mujoco.MjData(model)
    for joint, actuator, q in zip(spec.arm_joints, spec.arm_actuators, spec.home, strict=True):
        data.qpos[model.joint(joint).qposadr[0]] = q
        data.ctrl[model.actuator(actuator).id] = q
    mujoco.mj_forward(model, data)
    return spec, model, data


def test_available_robots_and_unknown_name():
    assert available_robots() == ["kinova_gen3", "panda", "ur5e"]
    with pytest.raises(
        ValueError, match=r"Unknown robot 'ur5'; choose one of \['kinova_gen3', 'panda', 'ur5e'\]"
    ):
        get_robot_spec("ur5")


def test_panda_zero_pose_matches_franka_dh():
    # Franka's DH at q = 0: flange at (0.088, 0, 0.926) m, pointing straight down.
    model = robot_model("panda")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    flange = model.site("panda_flange").id
    np.testing.assert_allclose(data.site_xpos[flange], [0.088, 0.0, 0.926], atol=1e-6)
    np.testing.assert_allclose(data.site_xmat[flange].reshape(3, 3)[:, 2], [0, 0, -1], atol=1e-9)


def test_kinova_zero_pose_matches_kinova_dh():
    # Gen3 at q = 0 stands straight up: 0.2848 + 0.4208 + 0.3143 + 0.1674 = 1.1873 m, with the
    # 0.0118 + 0.0128 m lateral offsets of joints 2 and 4.
    model = robot_model("kinova_gen3")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    flange = model.site("kinova_gen3_flange").id
    np.testing.assert_allclose(data.site_xpos[flange], [0.0, -0.0246, 1.1873], atol=1e-6)
    np.testing.assert_allclose(data.site_xmat[flange].reshape(3, 3)[:, 2], [0, 0, 1], atol=1e-9)


@pytest.mark.parametrize("description", [panda_description, kinova_gen3_description])
def test_mjcf_chain_equals_dh_forward_kinematics(description):
    arm = description()
    model = robot_model(arm.name)
    data = mujoco.MjData(model)
    q = np.random.default_rng(0).uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1]) * 0.8
    data.qpos[:7] = q
    mujoco.mj_forward(model, data)
    expected = forward_kinematics(arm.bodies, arm.flange, q)
    flange = model.site(f"{arm.name}_flange").id
    np.testing.assert_allclose(data.site_xpos[flange], expected[:3, 3], atol=1e-9)
    np.testing.assert_allclose(data.site_xmat[flange].reshape(3, 3), expected[:3, :3], atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_spec_names_resolve_and_limits_are_the_models(name):
    spec, model, _ = _at_home(name)
    assert len(spec.arm_joints) == len(spec.arm_actuators) == 7
    for joint, actuator, limits in zip(spec.arm_joints, spec.arm_actuators, spec.joint_limits, strict=True):
        np.testing.assert_allclose(model.joint(joint).range, limits)
        np.testing.assert_allclose(model.actuator(actuator).ctrlrange, limits)
    np.testing.assert_allclose(
        model.actuator(spec.gripper_actuator).ctrlrange, [spec.gripper_open, spec.gripper_closed]
    )
    assert model.site(spec.tcp_site).group[0] >= 3
    assert np.all((spec.home >= spec.joint_limits[:, 0]) & (spec.home <= spec.joint_limits[:, 1]))
    assert model.body(spec.base_body).pos.tolist() == [0.0, 0.0, 0.0]
    assert model.body_gravcomp[model.body(spec.hand_body).id] == 1.0


@pytest.mark.parametrize("name", ROBOTS)
def test_home_is_top_down_above_the_table(name):
    spec, model, data = _at_home(name)
    tcp = model.site(spec.tcp_site).id
    np.testing.assert_allclose(data.site_xpos[tcp], [0.45, 0.0, 0.40], atol=2e-3)
    rotation = data.site_xmat[tcp].reshape(3, 3)
    np.testing.assert_allclose(rotation[:, 2], [0, 0, -1], atol=2e-3)  # approach points down
    np.testing.assert_allclose(np.abs(rotation[:, 0]), [0, 1, 0], atol=2e-3)  # fingers close along y


@pytest.mark.parametrize("name", ROBOTS)
def test_tcp_x_axis_is_the_finger_closing_direction(name):
    spec, model, data = _at_home(name)
    left = data.xpos[model.body(f"{name}_left_finger").id]
    right = data.xpos[model.body(f"{name}_right_finger").id]
    between = (left + right) / 2
    closing = (left - right) / np.linalg.norm(left - right)
    tcp = model.site(spec.tcp_site).id
    np.testing.assert_allclose(np.abs(closing @ data.site_xmat[tcp].reshape(3, 3)[:, 0]), 1.0, atol=1e-9)
    # The TCP sits between the fingers (up to the pad length along the approach axis).
    offset = data.site_xpos[tcp] - between
    assert np.linalg.norm(offset - (offset @ closing) * closing) < spec.finger_length
    assert abs(offset @ closing) < 1e-9


@pytest.mark.parametrize("name", ROBOTS)
def test_arm_holds_home_pose_within_1mm_for_2s(name):
    spec, model, data = _at_home(name)
    tcp = model.site(spec.tcp_site).id
    worst = worst_tcp_drift(model, data, tcp)
    assert worst < 1e-3, f"TCP drifted {worst * 1000:.2f} mm"
    assert data.ncon == 0  # nothing touches at home


@pytest.mark.parametrize("name", ROBOTS)
def test_servos_track_a_new_target_and_gravity_needs_compensation(name):
    spec, model, data = _at_home(name)
    target = spec.home + np.array([0.2, -0.15, 0.2, 0.2, -0.2, 0.2, 0.3])
    data.ctrl[[model.actuator(a).id for a in spec.arm_actuators]] = target
    for _ in range(int(1.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    q = data.qpos[[model.joint(j).qposadr[0] for j in spec.arm_joints]]
    np.testing.assert_allclose(q, target, atol=5e-3)

    # Without gravity compensation the same servos sag measurably: the gravcomp bodies matter.
    spec, model, data = _at_home(name)
    model.body_gravcomp[:] = 0.0
    tcp = model.site(spec.tcp_site).id
    start = data.site_xpos[tcp].copy()
    for _ in range(int(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert np.linalg.norm(data.site_xpos[tcp] - start) > 1e-3


@pytest.mark.parametrize("name", ROBOTS)
def test_gripper_command_opens_and_closes(name):
    spec, model, data = _at_home(name)
    fingers = [model.joint(j).qposadr[0] for j in spec.gripper_joints]
    gripper = model.actuator(spec.gripper_actuator).id

    def opening():
        return spec.gripper_opening(data.qpos[fingers])

    assert opening() == pytest.approx(spec.max_opening)
    data.ctrl[gripper] = spec.gripper_closed
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert opening() < 2e-3
    assert abs(data.qpos[fingers[0]] - data.qpos[fingers[1]]) < 1e-3  # fingers move together
    data.ctrl[gripper] = spec.gripper_open
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert opening() == pytest.approx(spec.max_opening, abs=2e-3)


# The built-in models' numbers as they were when first written as MJCF text, before they were built
# with MjSpec: per robot, body masses (kg, world first), servo kp / kv and force limits (gripper
# last), the gripper's gear, joint damping / armature (fingers last).
BUILTIN_MODELS = {
    "panda": {
        "body_mass": [0.0, 3.848451, 2.74, 2.74, 2.38, 2.43, 3.5, 1.47, 0.45, 0.73, 0.015, 0.015],
        "kp": [4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0, 64.0],
        "kv": [180.0, 180.0, 140.0, 140.0, 80.0, 80.0, 80.0, 0.0],
        "force_limit": [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0, 5.6],
        "gripper_gear": 25.0,
        "damping": [1.0] * 7 + [20.0, 20.0],
        "armature": [0.1] * 7 + [0.2, 0.2],
        "geoms": 17,
    },
    "kinova_gen3": {
        "body_mass": [0.0, 1.69646, 1.3773, 1.1636, 1.1636, 0.9302, 0.6781, 0.6781, 0.5006, 0.925]
        + [0.02, 0.02],  # fingers
        "kp": [2000.0, 2000.0, 2000.0, 2000.0, 500.0, 500.0, 500.0, 72.25],
        "kv": [80.0, 80.0, 80.0, 80.0, 20.0, 20.0, 20.0, 0.0],
        "force_limit": [39.0, 39.0, 39.0, 39.0, 9.0, 9.0, 9.0, 8.5],
        "gripper_gear": 23.52941176,
        "damping": [0.5] * 7 + [20.0, 20.0],
        "armature": [0.1] * 7 + [0.2, 0.2],
        "geoms": 18,
    },
    "so101": {
        "body_mass": [0.0, 0.381704, 0.1, 0.103, 0.104, 0.079, 0.087, 0.087, 0.006, 0.006],
        "kp": [998.22] * 5 + [36.0],
        "kv": [2.731] * 5 + [0.0],
        "force_limit": [2.94] * 5 + [0.6],
        "gripper_gear": 33.33333333,
        "damping": [0.6] * 5 + [20.0, 20.0],
        "armature": [0.028] * 5 + [0.2, 0.2],
        "geoms": 15,
    },
}


@pytest.mark.parametrize("name", sorted(BUILTIN_MODELS))
def test_builtin_models_keep_their_names_masses_gains_and_limits(name):
    expected, spec = BUILTIN_MODELS[name], get_robot_spec(name, "builtin")
    model = spec.model()
    n = len(spec.arm_joints)
    bodies = ["world", f"{name}_base", *[f"{name}_link{i}" for i in range(1, n + 1)]]
    bodies += [f"{name}_hand", f"{name}_left_finger", f"{name}_right_finger"]
    assert [model.body(i).name for i in range(model.nbody)] == bodies
    assert [model.joint(i).name for i in range(model.njnt)] == [*spec.arm_joints, *spec.gripper_joints]
    assert [model.actuator(i).name for i in range(model.nu)] == [*spec.arm_actuators, spec.gripper_actuator]
    assert model.ngeom == expected["geoms"] and model.geom(f"{name}_left_pad").condim[0] == 4
    np.testing.assert_allclose(model.body_mass, expected["body_mass"], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], expected["kp"], rtol=1e-12)
    np.testing.assert_allclose(model.actuator_biasprm[:, 1], -np.array(expected["kp"]), rtol=1e-12)
    np.testing.assert_allclose(model.actuator_biasprm[:, 2], -np.array(expected["kv"]), rtol=1e-12)
    np.testing.assert_allclose(model.actuator_forcerange[:, 1], expected["force_limit"], rtol=1e-12)
    assert model.actuator_gear[-1, 0] == pytest.approx(expected["gripper_gear"], rel=1e-12)
    np.testing.assert_allclose(model.dof_damping, expected["damping"], rtol=1e-12)
    np.testing.assert_allclose(model.dof_armature, expected["armature"], rtol=1e-12)
    np.testing.assert_allclose(model.jnt_range[:n], spec.joint_limits, atol=1e-9)
    np.testing.assert_allclose(model.jnt_range[n:], [[0.0, spec.max_opening / 2]] * 2, atol=1e-12)
