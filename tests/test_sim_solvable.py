"""The tasks are solvable top-down: a minimal controller that reads the oracle's 3-D ground truth
(no images, no planner) and moves the TCP with mink IK succeeds with both robots.

This guards the environment (reach, grasp physics, detectors), not the planner; the planner's own
oracle-success table lives with the experts.
"""

import mink
import mujoco
import numpy as np
import pytest

from lerobot_a0.sim.env import A0TabletopEnv

SPEED = 0.15  # m/s of the TCP


class TopDownController:
    def __init__(self, env: A0TabletopEnv):
        self.env = env
        spec = env.robot_spec
        self.model = mujoco.MjModel.from_xml_string(spec.mjcf())
        self.configuration = mink.Configuration(self.model)
        self.frame = mink.FrameTask(spec.tcp_site, "site", position_cost=1.0, orientation_cost=1.0)
        self.posture = mink.PostureTask(self.model, cost=1e-3)
        self.posture.set_target(np.append(spec.home, np.zeros(self.model.nq - 7)))
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.q = env.joint_positions()
        self.success = False

    def _solve(self, position, rotation):
        self.configuration.update(np.append(self.q, np.zeros(self.model.nq - 7)))
        self.frame.set_target(
            mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation), position)
        )
        for _ in range(60):
            velocity = mink.solve_ik(
                self.configuration, [self.frame, self.posture], 0.05, "daqp", limits=self.limits, damping=1e-6
            )
            self.configuration.integrate_inplace(velocity, 0.05)
            error = self.frame.compute_error(self.configuration)
            if np.linalg.norm(error[:3]) < 5e-4 and np.linalg.norm(error[3:]) < 5e-3:
                break
        assert np.linalg.norm(error[:3]) < 2e-3, f"IK missed {position} by {np.linalg.norm(error[:3]):.4f} m"
        return self.configuration.q[:7].copy()

    def hold(self, gripper, steps):
        for _ in range(steps):
            self.success |= self.env.step(np.append(self.q, gripper))[4]["is_success"]

    def move(self, position, rotation, gripper):
        env = self.env
        start = env.data.site_xpos[env.model.site(env.robot_spec.tcp_site).id].copy()
        n = max(2, int(np.ceil(np.linalg.norm(position - start) / (SPEED / env.fps))))
        for k in range(1, n + 1):
            self.q = self._solve(start + (position - start) * k / n, rotation)
            self.success |= env.step(np.append(self.q, gripper))[4]["is_success"]

    def run(self) -> bool:
        oracle = self.env.task_oracle()
        c, s = np.cos(oracle.grasp_yaw), np.sin(oracle.grasp_yaw)
        rotation = np.column_stack([[c, s, 0], [s, -c, 0], [0, 0, -1]])
        above = np.array([0.0, 0.0, 0.1])
        if oracle.interaction == "press":
            # Closed fingertips reach slightly past the TCP; press with them.
            tips = np.array([0.0, 0.0, 0.006 if self.env.robot == "panda" else 0.01])
            self.move(oracle.contact_point + above + tips, rotation, 1.0)
            for point in oracle.object_path:
                self.move(point + tips, rotation, 1.0)
            self.hold(1.0, 5)
            self.move(oracle.contact_point + above, rotation, 1.0)
            return self.success
        offset = oracle.grasp_point - oracle.contact_point
        self.move(oracle.grasp_point + above, rotation, 0.0)
        self.move(oracle.grasp_point, rotation, 0.0)
        self.hold(0.0, 5)  # let the servos settle before closing
        self.hold(1.0, 8)
        for point in oracle.object_path[1:]:
            self.move(point + offset, rotation, 1.0)
        self.hold(0.0, 8)
        self.move(oracle.object_path[-1] + offset + above, rotation, 0.0)
        self.hold(0.0, 5)
        return self.success


def solve(task, robot, seed):
    env = A0TabletopEnv(task=task, robot=robot, obs_mode="state")
    env.reset(seed=seed)
    return TopDownController(env).run()


def test_place_object_is_solvable_top_down():
    assert solve("place_object", "panda", 0)


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["panda", "kinova_gen3"])
@pytest.mark.parametrize("task", ["place_object", "open_drawer", "press_button", "wipe_board"])
def test_every_task_is_solvable_top_down(task, robot):
    results = [solve(task, robot, seed) for seed in range(5)]
    assert all(results), f"{task} / {robot}: solved {sum(results)} of 5 seeds"
