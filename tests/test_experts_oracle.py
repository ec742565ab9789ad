"""Scripted experts on the a0_tabletop env: ground-truth waypoints through the planner succeed."""

import numpy as np
import pytest

from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.experts import ScriptedExpert, ground_truth_waypoints

TASKS = ["place_object", "open_drawer", "press_button", "wipe_board"]
ROBOTS = ["panda", "kinova_gen3"]


@pytest.fixture(scope="module")
def experts():
    cache = {}

    def get(task, robot):
        if (task, robot) not in cache:
            cache[(task, robot)] = ScriptedExpert(A0TabletopEnv(task=task, robot=robot))
        return cache[(task, robot)]

    yield get
    for expert in cache.values():
        expert.env.close()


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("task", TASKS)
def test_oracle_succeeds_on_a_few_seeds(experts, task, robot):
    expert = experts(task, robot)
    spec = expert.planner.robot.spec
    for seed in (0, 1):
        rollout = expert.rollout(seed)
        assert rollout.failure is None
        assert rollout.success, (task, robot, seed, rollout.info)
        # The joint targets sent never step faster than the arm's velocity limits.
        joints = np.vstack([spec.home, rollout.plan.actions[:, :7]])
        assert np.all(np.abs(np.diff(joints, axis=0)) <= spec.velocity_limits / expert.env.fps + 1e-4)


def test_ground_truth_waypoints_are_the_projected_oracle(experts):
    expert = experts("place_object", "panda")
    env = expert.env
    env.reset(seed=3)
    uv = ground_truth_waypoints(env)
    assert uv.shape == (5, 2) and uv.dtype == np.float32 and np.all((uv >= 0) & (uv <= 1))
    oracle = env.task_oracle()
    height, width = env.image_size
    np.testing.assert_allclose(
        uv[0], env.project_points(oracle.contact_point[None])[0] / [width, height], atol=1e-6
    )
    np.testing.assert_allclose(
        uv[-1], env.project_points(oracle.object_path[-1:])[0] / [width, height], atol=1e-6
    )
    # Lifting the contact waypoint from the env's own depth lands on the object's top.
    plan = expert.execution_plan(env._observation())
    np.testing.assert_allclose(plan.contact, oracle.contact_point, atol=0.004)


def test_the_same_seed_gives_the_same_plan(experts):
    expert = experts("press_button", "kinova_gen3")
    first = expert.rollout(5)
    second = expert.rollout(5)
    np.testing.assert_allclose(first.waypoints, second.waypoints)
    np.testing.assert_allclose(first.plan.actions, second.plan.actions)
    assert first.instruction == second.instruction


def test_a_planner_for_another_robot_is_refused():
    from lerobot_a0.planner.execution import ActionExecutionPlanner

    env = A0TabletopEnv(task="press_button", robot="panda")
    try:
        with pytest.raises(ValueError, match="the planner drives 'kinova_gen3' but the env has 'panda'"):
            ScriptedExpert(env, planner=ActionExecutionPlanner(robot="kinova_gen3"))
    finally:
        env.close()
