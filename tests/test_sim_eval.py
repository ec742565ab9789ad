"""LeRobot evaluation of the benchmark: the a0_oracle policy in process, and lerobot-eval end to end."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BIN = Path(sys.executable).parent
ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}


def test_the_oracle_policy_plays_ground_truth_waypoints_through_lerobots_pipeline():
    import gymnasium as gym
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.utils import preprocess_observation
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    from lerobot_a0.configuration_oracle import A0OracleConfig

    env_cfg = EnvConfig.get_choice_class("a0_tabletop_oracle")(task="press_button", robot="kinova_gen3")
    policy_cfg = A0OracleConfig(planner_kwargs={"robot": "kinova_gen3", "fps": env_cfg.fps}, device="cpu")
    policy = make_policy(policy_cfg, env_cfg=env_cfg)
    preprocessor, postprocessor = make_pre_post_processors(policy_cfg)
    assert "observation.oracle_waypoints" in policy.config.input_features
    env = gym.make(env_cfg.gym_id, disable_env_checker=True, **env_cfg.gym_kwargs)
    try:
        raw, _ = env.reset(seed=0)
        policy.reset()
        success = False
        for step in range(env_cfg.episode_length):
            batch = preprocess_observation(
                {
                    k: (v[None] if isinstance(v, np.ndarray) else {c: i[None] for c, i in v.items()})
                    for k, v in raw.items()
                }
            )
            batch["task"] = [env.unwrapped.task_description]
            action = postprocessor(policy.select_action(preprocessor(batch)))
            assert action.shape == (1, 8)
            if step == 0:  # the first action is the first step of the planner's plan
                np.testing.assert_allclose(
                    action[0].numpy(), policy.planner.last_plans[0].actions[0], atol=1e-6
                )
            raw, _, terminated, truncated, info = env.step(action[0].numpy())
            if terminated or truncated:
                success = bool(info["is_success"])
                break
        assert success
    finally:
        env.close()


def test_the_oracle_policy_needs_the_oracle_env():
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_a0.configuration_oracle import A0OracleConfig

    config = A0OracleConfig(
        input_features={"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(8,))}
    )
    with pytest.raises(ValueError, match="Evaluate it on --env.type=a0_tabletop_oracle"):
        config.validate_features()


def _run(command, cwd, timeout=900):
    result = subprocess.run(command, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result


def _check_eval_output(output: Path, episodes: int) -> dict:
    info = json.loads((output / "eval_info.json").read_text())
    overall = info["overall"]
    assert overall["n_episodes"] == episodes
    assert len(overall["video_paths"]) == episodes
    for video in overall["video_paths"]:
        assert Path(video).stat().st_size > 1000
    return overall


@pytest.mark.slow
def test_lerobot_eval_with_ground_truth_waypoints(tmp_path):
    output = tmp_path / "eval"
    _run(
        [
            str(BIN / "lerobot-eval"),
            "--env.type=a0_tabletop_oracle",
            "--env.task=open_drawer",
            "--env.robot=kinova_gen3",
            "--policy.type=a0_oracle",
            '--policy.planner_kwargs={"robot": "kinova_gen3"}',
            "--eval.n_episodes=2",
            "--eval.batch_size=2",
            "--eval.use_async_envs=false",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            f"--output_dir={output}",
        ],
        cwd=tmp_path,
    )
    overall = _check_eval_output(output, 2)
    assert overall["pc_success"] == 100.0


@pytest.mark.slow
def test_record_train_and_lerobot_eval_an_a0_checkpoint_with_the_planner(tmp_path):
    """The product loop: expert demos -> lerobot-train a (tiny) A0 -> lerobot-eval on a0_tabletop,
    the checkpoint's waypoints executed by the action_execution planner."""
    data = tmp_path / "demos"
    _run(
        [
            str(BIN / "lerobot-a0-record"),
            "--output",
            str(data),
            "--tasks",
            "press_button",
            "--episodes",
            "2",
            "--no-progress",
        ],
        cwd=tmp_path,
    )
    train = tmp_path / "train"
    _run(
        [
            str(BIN / "lerobot-train"),
            "--dataset.repo_id=lerobot_a0/a0_tabletop_panda",
            f"--dataset.root={data}",
            "--policy.type=a0",
            "--policy.hidden_size=32",
            "--policy.depth=2",
            "--policy.num_heads=4",
            "--policy.push_to_hub=false",
            "--policy.device=cpu",
            "--steps=4",
            "--batch_size=2",
            "--save_freq=4",
            "--log_freq=2",
            "--num_workers=0",
            f"--output_dir={train}",
            "--wandb.enable=false",
        ],
        cwd=tmp_path,
    )
    checkpoint = train / "checkpoints" / "last" / "pretrained_model"
    output = tmp_path / "eval"
    _run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--policy.planner=action_execution",
            '--policy.planner_kwargs={"robot": "panda", "on_failure": "hold"}',
            "--env.type=a0_tabletop",
            "--env.task=press_button",
            "--env.episode_length=30",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--eval.use_async_envs=false",
            "--policy.device=cpu",
            f"--output_dir={output}",
        ],
        cwd=tmp_path,
    )
    _check_eval_output(output, 1)
