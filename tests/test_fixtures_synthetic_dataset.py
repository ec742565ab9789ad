"""Synthetic fixture episodes: distractors stay clear of the target's path even when crowded, and the
episodes that were already clear are unchanged."""

import hashlib

import numpy as np
import pytest

import lerobot_a0.fixtures.synthetic_dataset as synthetic_dataset
from lerobot_a0.fixtures.synthetic_dataset import synthetic_episode

# sha1 of (instruction, frames, waypoints, masks) of the first episodes of seed 0, default settings,
# recorded before the crowded-distractor fallback was added.
DEFAULT_EPISODES_SHA1 = [
    "a9d87022e4e144593e34a33e6109aab572e709a3",
    "9f3cb618abb5cd0c4733a9cb4852c8f46e64a4b6",
    "5e28dab8d267a67cf934ffa1fd3629dce864f840",
]
CROWDED_SEED = 541  # with 5 distractors, 50 random tries find no clear spot for one of them


def episode_sha1(instruction, frames, waypoints, masks) -> str:
    digest = hashlib.sha1(instruction.encode())
    for frame in frames:
        digest.update(frame.tobytes())
    digest.update(waypoints.tobytes())
    digest.update(masks.tobytes())
    return digest.hexdigest()


def test_default_episodes_are_unchanged():
    rng = np.random.default_rng(0)
    for expected in DEFAULT_EPISODES_SHA1:
        instruction, frames, _, waypoints, masks = synthetic_episode(rng)
        assert episode_sha1(instruction, frames, waypoints, masks) == expected


def test_crowded_distractors_stay_clear_of_the_path(monkeypatch):
    placed = []

    def recording(rng, track, others, radius, size, place=synthetic_dataset._place_distractor):
        center = place(rng, track, others, radius, size)
        placed.append((center, track, list(others), radius))
        return center

    monkeypatch.setattr(synthetic_dataset, "_place_distractor", recording)
    synthetic_episode(np.random.default_rng(CROWDED_SEED), num_distractors=5)
    assert len(placed) == 5
    for center, track, others, radius in placed:
        assert synthetic_dataset._clearance(center[None], track, others)[0] > 3 * radius


class _OnThePath:
    """A generator stand-in whose every draw lands on the target's path."""

    def __init__(self, point):
        self.point, self.calls = np.asarray(point, dtype=float), 0

    def uniform(self, low, high, size):
        self.calls += 1
        return self.point.copy()


def test_fallback_takes_the_clearest_pixel_and_draws_nothing_more():
    track = np.array([[20.0, 20.0], [30.0, 30.0]])
    rng = _OnThePath(track[0])
    center = synthetic_dataset._place_distractor(rng, track, [], radius=3.0, size=64)
    assert rng.calls == 50
    assert synthetic_dataset._clearance(center[None], track, [])[0] > 9.0


def test_no_room_for_a_distractor_is_a_clear_error():
    track = np.array([[32.0, 32.0]])
    with pytest.raises(ValueError, match="No room for distractor 1 .* 64px image"):
        synthetic_dataset._place_distractor(_OnThePath(track[0]), track, [], radius=20.0, size=64)
