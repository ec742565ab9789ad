"""MENAGERIE_ROOT: a local mujoco_menagerie checkout supplies the arms (`lerobot_a0.robots.menagerie`).

No checkout is available offline, so most tests write a stand-in in tmp_path with menagerie's file
layout and element names (franka_emika_panda/panda.xml with the Franka Hand's tendon actuator,
kinova_gen3/gen3.xml without a gripper, meshes under assets/), primitive shapes on the
manufacturers' kinematics, and a marker geom only the stand-in has.

``test_real_checkout_oracle_episode`` runs with a real checkout only:
``MENAGERIE_ROOT=/path/to/mujoco_menagerie pytest tests/test_sim_menagerie.py -k real`` (the suite's
conftest keeps the shell's MENAGERIE_ROOT aside as A0_REAL_MENAGERIE_ROOT so that every other test
uses the built-in models).
"""

import os
from pathlib import Path

import mujoco
import numpy as np
import pytest
from robot_checks import assert_reaches_nearby_targets, worst_tcp_drift

from lerobot_a0.planner.robot import load_robot
from lerobot_a0.robots import get_robot_spec
from lerobot_a0.robots.kinematics import chain_from_classic_dh, chain_from_modified_dh, matrix_to_quat
from lerobot_a0.robots.kinova_gen3 import GEN3_BASE, GEN3_DH
from lerobot_a0.robots.panda import PANDA_DH, PANDA_FLANGE, PANDA_JOINT_LIMITS
from lerobot_a0.sim.config import A0TabletopEnvConfig
from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.scene import robot_model

ROBOTS = ["panda", "kinova_gen3"]
MARKER = "fake_menagerie_marker"  # a geom only the stand-in files have
REAL_ROOT = os.environ.get("A0_REAL_MENAGERIE_ROOT") or os.environ.get("MENAGERIE_ROOT")

# A 2 cm tetrahedron, referenced through meshdir="assets" as menagerie's meshes are.
TETRAHEDRON_OBJ = "v 0 0 0\nv 0.02 0 0\nv 0 0.02 0\nv 0 0 0.02\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def _pose(transform: np.ndarray) -> str:
    pos = " ".join(f"{v:.10g}" for v in transform[:3, 3])
    quat = " ".join(f"{v:.10g}" for v in matrix_to_quat(transform[:3, :3]))
    return f'pos="{pos}" quat="{quat}"'


def _link_geom(child: np.ndarray, radius: float) -> str:
    # Visual only: the stand-in's overlapping capsules would touch each other; its hand and pads collide.
    end = child[:3, 3]
    if np.linalg.norm(end) < 1e-3:
        return f'<geom type="sphere" size="{radius}" class="visual"/>'
    fromto = f"0 0 0 {end[0]:.6g} {end[1]:.6g} {end[2]:.6g}"
    return f'<geom type="capsule" fromto="{fromto}" size="{radius}" class="visual"/>'


def _chain(names, joints, bodies, children, ranges, inner: str) -> str:
    xml = inner
    for i in reversed(range(7)):
        rng = "" if ranges[i] is None else f' range="{ranges[i][0]:.10g} {ranges[i][1]:.10g}"'
        xml = (
            f'<body name="{names[i]}" {_pose(bodies[i])}>\n'
            f'<inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>\n'
            f'<joint name="{joints[i]}"{rng}/>\n{_link_geom(children[i], 0.04)}\n{xml}\n</body>'
        )
    return xml


def fake_panda_xml() -> str:
    bodies, flange = chain_from_modified_dh(PANDA_DH, PANDA_FLANGE)
    children = [*bodies[1:], flange]
    finger = (
        '<inertial mass="0.015" pos="0 0 0" diaginertia="2.375e-6 2.375e-6 7.5e-7"/>\n'
        '<joint name="{joint}" class="finger"/>\n'
        '<geom type="box" size="0.0085 0.004 0.0085" pos="0 0.0055 0.0445" class="collision"/>'
    )
    hand = f"""<body name="hand" pos="0 0 0.107" quat="0.9238795 0 0 -0.3826834">
<inertial mass="0.73" pos="-0.01 0 0.03" diaginertia="0.001 0.0025 0.0017"/>
<geom type="box" size="0.025 0.09 0.028" pos="0 0 0.03" class="collision"/>
<body name="left_finger" pos="0 0 0.0584">{finger.format(joint="finger_joint1")}</body>
<body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1">{finger.format(joint="finger_joint2")}</body>
</body>"""
    names = [f"link{i}" for i in range(1, 8)]
    joints = [f"joint{i}" for i in range(1, 8)]
    kp = [4500, 4500, 3500, 3500, 2000, 2000, 2000]
    small = ' forcerange="-12 12"'
    actuators = "\n".join(
        f'<general class="panda" name="actuator{i}" joint="joint{i}" gainprm="{kp[i - 1]}" biasprm="0 '
        f'-{kp[i - 1]} -{kp[i - 1] // 10}" ctrlrange="{lo:.10g} {hi:.10g}"{small if i >= 5 else ""}/>'
        for i, (lo, hi) in enumerate(PANDA_JOINT_LIMITS, start=1)
    )
    return f"""<mujoco model="panda">
<compiler angle="radian" meshdir="assets" autolimits="true"/>
<option integrator="implicitfast"/>
<default>
  <default class="panda">
    <joint armature="0.1" damping="1" axis="0 0 1" range="-2.8973 2.8973"/>
    <general dyntype="none" biastype="affine" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <default class="finger"><joint axis="0 1 0" type="slide" range="0 0.04"/></default>
    <default class="visual"><geom contype="0" conaffinity="0" group="2"/></default>
    <default class="collision"><geom group="3"/></default>
  </default>
</default>
<asset><mesh name="marker" file="marker.obj"/></asset>
<worldbody>
<light name="top" pos="0 0 2" mode="trackcom"/>
<body name="link0" childclass="panda">
<inertial mass="0.63" pos="0 0 0.05" diaginertia="0.003 0.004 0.004"/>
<geom name="{MARKER}" type="mesh" mesh="marker" class="visual"/>
{_chain(names, joints, bodies, children, [tuple(r) for r in PANDA_JOINT_LIMITS], hand)}
</body>
</worldbody>
<tendon>
<fixed name="split"><joint joint="finger_joint1" coef="0.5"/><joint joint="finger_joint2" coef="0.5"/></fixed>
</tendon>
<equality>
<joint joint1="finger_joint1" joint2="finger_joint2" solimp="0.95 0.99 0.001" solref="0.005 1"/>
</equality>
<actuator>
{actuators}
<general class="panda" name="actuator8" tendon="split" forcerange="-100 100" ctrlrange="0 255"
         gainprm="0.01568627451 0 0" biasprm="0 -100 -10"/>
</actuator>
<keyframe>
<key name="home" qpos="0 0 0 -1.57079 0 1.57079 -0.7853 0.04 0.04"
     ctrl="0 0 0 -1.57079 0 1.57079 -0.7853 255"/>
</keyframe>
</mujoco>
"""


def fake_gen3_xml() -> str:
    bodies, flange = chain_from_classic_dh(GEN3_BASE, GEN3_DH)
    children = [*bodies[1:], flange]
    names = [
        "shoulder_link",
        "half_arm_1_link",
        "half_arm_2_link",
        "forearm_link",
        "spherical_wrist_1_link",
        "spherical_wrist_2_link",
        "bracelet_link",
    ]
    joints = [f"joint_{i}" for i in range(1, 8)]
    ranges = [
        None,
        (-2.24, 2.24),
        None,
        (-2.57, 2.57),
        None,
        (-2.09, 2.09),
        None,
    ]  # menagerie's; 1, 3, 5, 7 continuous
    actuators = "\n".join(
        f'<position class="{"large" if i <= 4 else "small"}_actuator" name="joint_{i}" joint="joint_{i}"/>'
        for i in range(1, 8)
    )
    return f"""<mujoco model="gen3">
<compiler angle="radian" meshdir="assets"/>
<option integrator="implicitfast"/>
<default>
  <default class="visual"><geom contype="0" conaffinity="0" group="2"/></default>
  <default class="collision"><geom group="3"/></default>
  <default class="large_actuator"><position kp="2000" kv="100" forcerange="-105 105"/></default>
  <default class="small_actuator"><position kp="500" kv="50" forcerange="-52 52"/></default>
  <site size="0.001" rgba="0.5 0.5 0.5 0.3" group="4"/>
</default>
<asset><mesh name="marker" file="marker.obj"/></asset>
<worldbody>
<body name="base_link">
<inertial pos="0 0 0.08" mass="1.697" diaginertia="0.0046 0.0045 0.0021"/>
<geom name="{MARKER}" type="mesh" mesh="marker" class="visual"/>
{_chain(names, joints, bodies, children, ranges, f'<site name="pinch_site" {_pose(flange)}/>')}
</body>
</worldbody>
<actuator>
{actuators}
</actuator>
<keyframe><key name="home" qpos="0 0.26179939 3.14159265 -2.26892803 0 0.95993109 1.57079633"/></keyframe>
</mujoco>
"""


def write_fake_menagerie(root: Path) -> Path:
    for folder, xml in (("franka_emika_panda", fake_panda_xml()), ("kinova_gen3", fake_gen3_xml())):
        (root / folder / "assets").mkdir(parents=True, exist_ok=True)
        (root / folder / "assets" / "marker.obj").write_text(TETRAHEDRON_OBJ)
        (root / folder / ("panda.xml" if folder == "franka_emika_panda" else "gen3.xml")).write_text(xml)
    return root


@pytest.fixture
def menagerie(tmp_path, monkeypatch):
    root = write_fake_menagerie(tmp_path / "mujoco_menagerie")
    monkeypatch.setenv("MENAGERIE_ROOT", str(root))
    return root


def _at_home(name, source="menagerie"):
    spec = get_robot_spec(name, source)
    model = robot_model(name, source)
    data = mujoco.MjData(model)
    for joint, actuator, q in zip(spec.arm_joints, spec.arm_actuators, spec.home, strict=True):
        data.qpos[model.joint(joint).qposadr[0]] = q
        data.ctrl[model.actuator(actuator).id] = q
    for joint in spec.gripper_joints:
        data.qpos[model.joint(joint).qposadr[0]] = spec.finger_open_position
    data.ctrl[model.actuator(spec.gripper_actuator).id] = spec.gripper_open
    mujoco.mj_forward(model, data)
    return spec, model, data


# ------------------------------------------------------------------------------ choosing a source
def test_unset_means_builtin(monkeypatch):
    monkeypatch.delenv("MENAGERIE_ROOT", raising=False)
    for name in ROBOTS:
        spec = get_robot_spec(name)
        assert spec.source == "builtin" and spec.model_file is None
        assert spec.arm_joints[0] == f"{name}_joint1" and spec.base_body == f"{name}_base"
    env = A0TabletopEnv(task="press_button", robot="panda", obs_mode="state", render_mode=None)
    env.reset(seed=0)
    assert env.robot_source == "builtin" and env.model.body("panda_base") is not None


def test_auto_and_explicit_menagerie_load_the_checkout(menagerie):
    for name in ROBOTS:
        for source in ("auto", "menagerie"):
            spec = get_robot_spec(name, source)
            assert spec.source == "menagerie" and Path(spec.model_file).parent.parent == menagerie
        assert get_robot_spec(name, "builtin").source == "builtin"  # an explicit builtin ignores the variable


def test_explicit_menagerie_without_the_file_is_a_clear_error(tmp_path, monkeypatch):
    empty = tmp_path / "not_a_checkout"
    empty.mkdir()
    monkeypatch.setenv("MENAGERIE_ROOT", str(empty))
    with pytest.raises(
        FileNotFoundError,
        match=r"MENAGERIE_ROOT=.*not_a_checkout.* has no franka_emika_panda/panda\.xml "
        r"\(looked for .*\); point MENAGERIE_ROOT at a mujoco_menagerie checkout, "
        r"or unset it",
    ):
        get_robot_spec("panda", "menagerie")
    with pytest.raises(FileNotFoundError, match="kinova_gen3/gen3.xml"):
        A0TabletopEnv(robot="kinova_gen3", robot_source="menagerie")
    # "auto" keeps the built-in model for a robot the checkout lacks, and says so.
    with pytest.warns(
        UserWarning, match="has no franka_emika_panda/panda.xml; using the built-in panda model"
    ):
        assert get_robot_spec("panda", "auto").source == "builtin"
    # A root that does not exist at all is a typo: an error even in "auto".
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path / "missing"))
    with pytest.raises(FileNotFoundError, match="unset it to use the built-in models"):
        get_robot_spec("panda")
    monkeypatch.delenv("MENAGERIE_ROOT")
    with pytest.raises(
        ValueError, match="robot_source='menagerie' needs MENAGERIE_ROOT pointing at a mujoco_menagerie"
    ):
        get_robot_spec("panda", "menagerie")
    with pytest.raises(
        ValueError, match=r"Unknown robot_source 'mujoco'; choose one of \['auto', 'builtin', 'menagerie'\]"
    ):
        get_robot_spec("panda", "mujoco")


def test_unparseable_or_renamed_file_is_a_clear_error(tmp_path, monkeypatch):
    root = write_fake_menagerie(tmp_path / "menagerie")
    monkeypatch.setenv("MENAGERIE_ROOT", str(root))
    path = root / "franka_emika_panda" / "panda.xml"
    path.write_text("<mujoco><worldbody><body name='link0'>")
    with pytest.raises(
        ValueError, match=r"(?s)Cannot load the mujoco_menagerie model .*panda\.xml.*unset MENAGERIE_ROOT"
    ):
        get_robot_spec("panda")
    path.write_text(fake_panda_xml().replace('"actuator8"', '"gripper"'))
    with pytest.raises(
        ValueError, match=r"does not name \['actuator8'\] as mujoco_menagerie's franka_emika_panda/panda\.xml"
    ):
        get_robot_spec("panda")


def test_env_config_robot_source():
    assert "robot_source" not in A0TabletopEnvConfig().gym_kwargs  # the default leaves the env's default
    assert A0TabletopEnvConfig(robot_source="builtin").gym_kwargs["robot_source"] == "builtin"
    with pytest.raises(ValueError, match=r"Unknown robot_source 'both'.*\(--env\.robot_source\)"):
        A0TabletopEnvConfig(robot_source="both")


# ------------------------------------------------------------------------------ the loaded model
@pytest.mark.parametrize("name", ROBOTS)
def test_env_runs_on_the_menagerie_model(menagerie, name):
    env = A0TabletopEnv(task="place_object", robot=name, obs_mode="state", render_mode=None)
    obs, _ = env.reset(seed=0)
    model, spec = env.model, env.robot_spec
    assert env.robot_source == "menagerie"
    assert model.geom(f"{name}_{MARKER}") is not None  # the checkout's file was loaded, with its mesh
    assert model.nlight == 2  # the scene's lights only: the file's own light is not attached
    for joint in (*spec.arm_joints, *spec.gripper_joints):
        assert model.joint(joint) is not None
    for actuator in (*spec.arm_actuators, spec.gripper_actuator):
        assert model.actuator(actuator) is not None
    for site in (spec.tcp_site, spec.flange_site):
        assert model.site(site).group[0] >= 3
    for body in (spec.hand_body, spec.base_body, f"{name}_left_finger", f"{name}_right_finger"):
        assert model.body(body) is not None
    assert model.geom(f"{name}_palm") is not None
    np.testing.assert_allclose([model.joint(j).range for j in spec.arm_joints], spec.joint_limits)
    np.testing.assert_allclose(obs["agent_pos"][:7], spec.home, atol=2e-3)
    assert obs["agent_pos"][7] == pytest.approx(spec.max_opening, abs=1e-3)  # starts open
    for command in (1.0, 0.0):
        for _ in range(5):
            obs, *_ = env.step(np.append(spec.home, command).astype(np.float32))
        assert obs["agent_pos"][7] == pytest.approx(spec.max_opening * (1 - command), abs=3e-3)
    assert np.all(np.isfinite(obs["agent_pos"]))


def test_menagerie_names_and_gripper_ranges(menagerie):
    panda = get_robot_spec("panda")
    assert panda.arm_joints == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert panda.arm_actuators == tuple(f"panda_actuator{i}" for i in range(1, 8))
    assert panda.gripper_actuator == "panda_actuator8" and (panda.gripper_open, panda.gripper_closed) == (
        255.0,
        0.0,
    )
    assert panda.gripper_joints == ("panda_finger_joint1", "panda_finger_joint2")
    assert panda.gripper_opening(np.array([0.04, 0.04])) == pytest.approx(0.08)
    assert panda.gripper_opening(np.array([0.0, 0.0])) == 0.0
    assert panda.gripper_ctrl(0.0) == 255.0 and panda.gripper_ctrl(1.0) == 0.0
    gen3 = get_robot_spec("kinova_gen3")
    assert gen3.arm_joints == tuple(f"kinova_gen3_joint_{i}" for i in range(1, 8))
    assert gen3.arm_actuators == gen3.arm_joints  # menagerie names the actuators after the joints
    assert gen3.gripper_actuator == "kinova_gen3_gripper" and gen3.base_body == "kinova_gen3_base_link"
    np.testing.assert_allclose(
        gen3.joint_limits[::2], [[-2 * np.pi, 2 * np.pi]] * 4
    )  # continuous joints, bounded
    np.testing.assert_allclose(gen3.joint_limits[1::2, 1], [2.24, 2.57, 2.09])
    with pytest.raises(ValueError, match=r"mjcf\(\) exists for the built-in panda model only.*use model\(\)"):
        panda.mjcf()


@pytest.mark.parametrize("name", ROBOTS)
def test_home_is_top_down_and_the_arm_holds_it(menagerie, name):
    spec, model, data = _at_home(name)
    tcp = model.site(spec.tcp_site).id
    np.testing.assert_allclose(data.site_xpos[tcp], [0.45, 0.0, 0.40], atol=1e-4)
    rotation = data.site_xmat[tcp].reshape(3, 3)
    np.testing.assert_allclose(rotation[:, 2], [0, 0, -1], atol=1e-4)
    np.testing.assert_allclose(np.abs(rotation[:, 0]), [0, 1, 0], atol=1e-4)
    left = data.xpos[model.body(f"{name}_left_finger").id]
    right = data.xpos[model.body(f"{name}_right_finger").id]
    closing = (left - right) / np.linalg.norm(left - right)
    assert closing @ rotation[:, 0] == pytest.approx(1.0, abs=1e-6)  # TCP x points to the left finger
    assert model.body_gravcomp[model.body(spec.hand_body).id] == 1.0
    worst = worst_tcp_drift(model, data, tcp)
    assert worst < 1e-3, f"TCP drifted {worst * 1000:.2f} mm"
    assert data.ncon == 0


@pytest.mark.parametrize("name", ROBOTS)
def test_planner_ik_reaches_targets_on_the_menagerie_model(menagerie, name):
    robot = load_robot(name, source="menagerie")
    assert robot.spec.source == "menagerie" and robot.kinematics.model.geom(f"{name}_{MARKER}") is not None
    assert robot.gripper.max_opening == pytest.approx(robot.spec.max_opening)
    assert_reaches_nearby_targets(robot, count=10)


@pytest.mark.parametrize("name", ROBOTS)
def test_oracle_episode_on_the_stand_in(menagerie, name):
    from lerobot_a0.sim.experts import ScriptedExpert

    expert = ScriptedExpert(A0TabletopEnv(task="press_button", robot=name))
    try:
        assert expert.planner.robot.spec.source == "menagerie"
        rollout = expert.rollout(0)
        assert rollout.failure is None and rollout.success, rollout.info
    finally:
        expert.env.close()


# ------------------------------------------------------------------------------ a real checkout
def _real_file(name: str) -> Path | None:
    if not REAL_ROOT:
        return None
    path = (
        Path(REAL_ROOT).expanduser()
        / {"panda": "franka_emika_panda/panda.xml", "kinova_gen3": "kinova_gen3/gen3.xml"}[name]
    )
    return path if path.is_file() else None


@pytest.mark.parametrize("name", ROBOTS)
def test_real_checkout_oracle_episode(monkeypatch, name):
    if _real_file(name) is None:
        pytest.skip("needs MENAGERIE_ROOT pointing at a real mujoco_menagerie checkout")
    from lerobot_a0.sim.experts import ScriptedExpert

    monkeypatch.setenv("MENAGERIE_ROOT", REAL_ROOT)
    spec, model, data = _at_home(name)
    assert spec.model_file == str(_real_file(name))
    tcp = model.site(spec.tcp_site).id
    start = data.site_xpos[tcp].copy()
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert np.linalg.norm(data.site_xpos[tcp] - start) < 1e-3
    for task in ("place_object", "press_button"):
        expert = ScriptedExpert(A0TabletopEnv(task=task, robot=name, robot_source="menagerie"))
        try:
            rollout = expert.rollout(0)
            assert rollout.failure is None and rollout.success, (task, rollout.info)
        finally:
            expert.env.close()
