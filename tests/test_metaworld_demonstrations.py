"""Meta-World expert demonstrations with actions (the diffusion column's data): what a frame holds,
that the actions replay to the expert's success, that a failed expert is left out with its reason,
and the diffusion column's evaluation arguments."""

import numpy as np
import pytest

from lerobot_a0.benchmarks.metaworld.run import Settings, column_arguments

pytest.importorskip("metaworld", reason="Meta-World is not installed (pip install -e '.[metaworld]')")

from lerobot_a0.benchmarks.metaworld import demonstrations  # noqa: E402
from lerobot_a0.benchmarks.metaworld.demonstrations import write_demonstrations  # noqa: E402
from lerobot_a0.data.contract import ACTION, STATE  # noqa: E402

TASK = "button-press-topdown-v3"
SEED = 100_000
SIZE = 32
FRAME = "observation.images.top"


def _dataset(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("lerobot_a0/metaworld_demonstrations", root=root)


def test_a_demonstration_keeps_frames_states_and_actions_that_replay_to_success(tmp_path):
    from lerobot_a0.metaworld.env import A0MetaworldEnv

    summary = write_demonstrations(
        tmp_path / "demos", [TASK], 1, seed_start=SEED, observation_size=SIZE, progress=False
    )
    assert summary.written == 1 and not summary.failed
    dataset = _dataset(tmp_path / "demos")
    frames = [dataset[i] for i in range(dataset.meta.total_frames)]
    assert frames[0][FRAME].shape == (3, SIZE, SIZE) and frames[0][STATE].shape == (4,)
    actions = np.stack([frame[ACTION].numpy() for frame in frames])
    assert actions.shape == (len(frames), 4) and np.abs(actions).max() <= 1.0
    assert frames[0]["task"] == "Press a button from the top"

    env = A0MetaworldEnv(TASK, observation_size=SIZE, park_hand=False)
    try:
        observation, _ = env.reset(seed=SEED)
        np.testing.assert_allclose(frames[0][STATE].numpy(), observation["agent_pos"], atol=1e-6)
        outcomes = [env.step(action)[2] for action in actions]  # terminated: LeRobot's success
    finally:
        env.close()
    assert outcomes[-1] and not any(outcomes[:-1])  # the episode ends where the expert succeeds


def test_a_failed_expert_is_left_out_with_its_reason_and_a_rerun_skips_what_is_written(tmp_path, monkeypatch):
    written = write_demonstrations(
        tmp_path / "demos", [TASK], 1, seed_start=SEED, observation_size=SIZE, progress=False
    )
    assert written.written == 1
    recorded = demonstrations.expert_episode

    def fails_on_the_second_seed(env, seed):
        frames, success = recorded(env, seed)
        return frames, success and seed != SEED + 1

    monkeypatch.setattr(demonstrations, "expert_episode", fails_on_the_second_seed)
    again = write_demonstrations(
        tmp_path / "demos", [TASK], 2, seed_start=SEED, observation_size=SIZE, resume=True, progress=False
    )
    assert again.skipped_existing == 1 and again.written == 0
    assert list(again.failed) == [f"{TASK}-seed{SEED + 1:07d}"]
    assert again.failed[f"{TASK}-seed{SEED + 1:07d}"].startswith("the expert did not succeed in")
    assert _dataset(tmp_path / "demos").meta.total_episodes == 1


def test_the_diffusion_column_is_evaluated_from_lerobots_start_at_its_frame_size(tmp_path):
    settings = Settings(work_dir=tmp_path, demonstration_size=80)
    arguments = column_arguments(settings, "diffusion", "ckpt/pretrained_model")
    assert "--env.park_hand=false" in arguments and "--env.observation_size=80" in arguments
    assert "--policy.path=ckpt/pretrained_model" in arguments
    assert not any(argument.startswith("--policy.planner") for argument in arguments)
    assert "--env.observation_size=224" in column_arguments(settings, "a0", "ckpt")
