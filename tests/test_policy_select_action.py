"""select_action goes through the planner seam and keeps the episode's frame history."""

import torch

from lerobot_a0.fixtures.policies import random_batch, tiny_policy
from lerobot_a0.planner import Planner, register_planner


@register_planner("test_recording_planner")
class RecordingPlanner(Planner):
    """Returns a chunk of ``steps`` actions (step index, then the flattened waypoints) and records calls."""

    def __init__(self, steps: int = 3):
        self.steps = steps
        self.calls = []
        self.resets = 0

    def plan(self, waypoints, observation):
        self.calls.append((waypoints.clone(), observation))
        index = torch.arange(self.steps, dtype=waypoints.dtype).view(1, -1, 1).expand(len(waypoints), -1, 1)
        return torch.cat([index, waypoints.flatten(1)[:, None].expand(-1, self.steps, -1)], dim=-1)

    def reset(self):
        self.resets += 1


def observation(batch_size=2, seed=0):
    batch = random_batch(batch_size, seed=seed)
    return {
        "observation.images.front": batch["observation.images.front"],
        "task": batch["task"],
        "observation.state": torch.zeros(batch_size, 3),
    }


def test_default_planner_returns_the_flattened_waypoints():
    policy = tiny_policy()
    policy.eval()
    obs = observation()
    torch.manual_seed(0)
    action = policy.select_action(obs)
    assert action.shape == (2, 10)
    assert torch.equal(action, policy.last_waypoints.flatten(1))
    assert action.min() >= 0 and action.max() <= 1


def test_chunk_is_played_out_before_predicting_again():
    policy = tiny_policy(planner="test_recording_planner", planner_kwargs={"steps": 3})
    planner = policy.planner
    actions = [policy.select_action(observation(seed=i)) for i in range(7)]
    assert len(planner.calls) == 3  # predictions at calls 0, 3 and 6
    assert [float(a[0, 0]) for a in actions] == [0, 1, 2, 0, 1, 2, 0]
    waypoints, seen = planner.calls[1]
    assert torch.equal(actions[3][:, 1:], waypoints.flatten(1))
    assert "observation.state" in seen  # the planner sees the whole observation
    policy.reset()
    assert planner.resets == 2  # once at construction, once now
    policy.select_action(observation())
    assert len(planner.calls) == 4  # reset empties the queue


def test_previous_frame_is_history_stride_calls_back(monkeypatch):
    policy = tiny_policy(history_stride=2, planner="test_recording_planner", planner_kwargs={"steps": 1})
    frames_seen = []
    original = policy.predict_waypoints

    def spy(batch, noise=None):
        frames_seen.append(batch["observation.images.front"].clone())
        return original(batch, noise)

    monkeypatch.setattr(policy, "predict_waypoints", spy)
    frames = [observation(seed=i) for i in range(4)]
    for obs in frames:
        policy.select_action(obs)
    current = [obs["observation.images.front"] for obs in frames]
    assert all(seen.shape == (2, 2, 3, 64, 64) for seen in frames_seen)
    # Calls 0 and 1: the episode is too short, the current frame stands in for the previous one.
    assert torch.equal(frames_seen[0][:, 0], current[0]) and torch.equal(frames_seen[1][:, 0], current[1])
    # From call 2 on: the frame two calls back.
    assert torch.equal(frames_seen[2][:, 0], current[0]) and torch.equal(frames_seen[3][:, 0], current[1])
    assert torch.equal(frames_seen[3][:, 1], current[3])
    policy.reset()
    policy.select_action(frames[3])
    assert torch.equal(frames_seen[-1][:, 0], current[3])  # a new episode starts without history


def test_predict_action_chunk_shape():
    policy = tiny_policy(planner="test_recording_planner", planner_kwargs={"steps": 4})
    chunk = policy.predict_action_chunk(observation(3))
    assert chunk.shape == (3, 4, 11)
