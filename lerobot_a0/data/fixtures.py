"""Synthetic scenes where the right waypoints are known, for tests, the quickstart and benchmarks.

Each episode shows a few coloured shapes on a textured table. The instruction names one of them
("push the red square to the left"); that object slides along a straight or curved path while the
distractors stay put. The contact point is the named object's centre in the frame, the
post-contact waypoints are its future centres at a stride, padded with the last position.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .contract import ACTION, STATE, WAYPOINTS, WAYPOINTS_MASK, image_key, waypoint_features
from .waypoints import track_waypoint_labels
from .writer import Episode, WriteSummary, write_waypoint_dataset

COLOURS = {
    "red": (220, 40, 40),
    "green": (40, 180, 60),
    "blue": (40, 80, 220),
    "yellow": (230, 210, 40),
    "purple": (150, 60, 190),
    "orange": (240, 140, 30),
}
SHAPES = ("square", "disc")
DIRECTIONS = {"left": (-1.0, 0.0), "right": (1.0, 0.0), "up": (0.0, -1.0), "down": (0.0, 1.0)}
PHRASINGS = (
    "push the {colour} {shape} {direction}",
    "move the {colour} {shape} to the {direction}",
    "slide the {colour} {shape} {direction}",
)
CAMERA = "front"
# Episode settings under which two frames predict the future path (the quickstart and the learning
# test train on them): with 12 frames labelled at stride 2, even extrapolating the true velocity
# leaves 0.23 of the centre guess's error; with 24 frames at stride 1, 0.03.
LEARNABLE_EPISODES = {"num_frames": 24, "stride": 1}


def _draw_shape(image: np.ndarray, centre: np.ndarray, radius: float, shape: str, colour) -> None:
    height, width = image.shape[:2]
    ys, xs = np.ogrid[:height, :width]
    # Pixel (x, y) has its centre at (x, y): the same integer-centre convention as the labels.
    dx, dy = xs - centre[0], ys - centre[1]
    inside = (np.abs(dx) <= radius) & (np.abs(dy) <= radius) if shape == "square" else dx**2 + dy**2 <= radius**2
    image[inside] = colour


def _clearance(points: np.ndarray, track: np.ndarray, others: list[np.ndarray]) -> np.ndarray:
    """Distance (px) from each of ``points`` (N, 2) to the nearest point of the target's path and
    to the nearest other distractor."""
    nearest = np.linalg.norm(points[:, None] - track[None], axis=2).min(axis=1)
    for other in others:
        nearest = np.minimum(nearest, np.linalg.norm(points - other, axis=1))
    return nearest


def _place_distractor(rng, track: np.ndarray, others: list[np.ndarray], radius: float, size: int):
    """A centre more than 3 radii from the target's path and the other distractors: up to 50 random
    tries, then (rare, with many distractors) the clearest pixel, which draws nothing from ``rng``
    so the dataset's later episodes stay as they were."""
    low, high = radius + 1, size - radius - 2
    for _attempt in range(50):
        candidate = rng.uniform(low, high, size=2)
        if _clearance(candidate[None], track, others)[0] > 3 * radius:
            return candidate
    grid = np.arange(np.ceil(low), np.floor(high) + 1)
    pixels = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    clearance = _clearance(pixels, track, others)
    if clearance.max() <= 3 * radius:
        raise ValueError(
            f"No room for distractor {len(others) + 1} away from the target's path in a {size}px image; "
            "use fewer distractors or a larger image."
        )
    return pixels[np.argmax(clearance)]


def synthetic_episode(
    rng: np.random.Generator,
    *,
    image_size: int = 64,
    num_frames: int = 12,
    num_distractors: int = 2,
    num_waypoints: int = 5,
    stride: int = 2,
) -> tuple[str, list[np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
    """One scene: (instruction, frames HxWx3 uint8, track (N, 2) px, waypoints (N, T, 2), masks (N, T))."""
    size = image_size
    radius = size * 0.07
    colour_names = rng.choice(list(COLOURS), size=1 + num_distractors, replace=False)
    shapes = rng.choice(SHAPES, size=1 + num_distractors)
    direction = rng.choice(list(DIRECTIONS))
    margin = size * 0.2
    start = rng.uniform(margin, size - margin, size=2)
    travel = rng.uniform(0.25, 0.4) * size
    end = np.clip(start + travel * np.asarray(DIRECTIONS[direction]), radius + 1, size - radius - 2)
    bend = rng.uniform(-0.15, 0.15) * size  # curved paths: a sideways bulge
    phase = np.linspace(0.0, 1.0, num_frames)[:, None]
    normal = np.array([-(end - start)[1], (end - start)[0]]) / (np.linalg.norm(end - start) + 1e-9)
    track = start + phase * (end - start) + np.sin(np.pi * phase) * bend * normal
    track = np.clip(track, radius + 1, size - radius - 2)

    others: list[np.ndarray] = []
    for _ in range(num_distractors):  # distractors away from the target's path
        others.append(_place_distractor(rng, track, others, radius, size))

    table = np.array([200, 190, 170]) + rng.integers(-12, 12, size=(size, size, 1))
    frames = []
    for centre in track:
        image = np.clip(table, 0, 255).astype(np.uint8)
        for k, other in enumerate(others, start=1):
            _draw_shape(image, other, radius, shapes[k], COLOURS[colour_names[k]])
        _draw_shape(image, centre, radius, shapes[0], COLOURS[colour_names[0]])
        frames.append(image)
    instruction = rng.choice(PHRASINGS).format(colour=colour_names[0], shape=shapes[0], direction=direction)
    waypoints, masks = track_waypoint_labels(track, size, size, num_waypoints=num_waypoints, stride=stride)
    return instruction, frames, track.astype(np.float32), waypoints, masks


def synthetic_episodes(
    num_episodes: int,
    *,
    seed: int = 0,
    image_size: int = 64,
    num_frames: int = 12,
    num_waypoints: int = 5,
    stride: int = 2,
    with_actions: bool = False,
) -> Iterator[Episode]:
    """Episodes in the data contract. With ``with_actions``, ``observation.state`` is the object's
    normalised position and ``action`` its next one (a stand-in for robot data)."""
    rng = np.random.default_rng(seed)
    for index in range(num_episodes):
        instruction, frames, track, waypoints, masks = synthetic_episode(
            rng, image_size=image_size, num_frames=num_frames, num_waypoints=num_waypoints, stride=stride
        )
        position = track / image_size
        next_position = np.concatenate([position[1:], position[-1:]])

        def frame_dicts(frames=frames, waypoints=waypoints, masks=masks, position=position, nxt=next_position):
            for t, image in enumerate(frames):
                frame = {image_key(CAMERA): image, WAYPOINTS: waypoints[t], WAYPOINTS_MASK: masks[t]}
                if with_actions:
                    frame[STATE] = position[t].astype(np.float32)
                    frame[ACTION] = nxt[t].astype(np.float32)
                yield frame

        yield Episode(source_id=f"synthetic-{seed}-{index:05d}", task=instruction, frames=frame_dicts())


def make_synthetic_dataset(
    root: str | Path,
    num_episodes: int = 20,
    *,
    repo_id: str = "lerobot_a0/synthetic",
    seed: int = 0,
    image_size: int = 64,
    num_frames: int = 12,
    num_waypoints: int = 5,
    stride: int = 2,
    with_actions: bool = False,
    use_videos: bool = False,
    fps: int = 10,
    progress: bool = False,
) -> WriteSummary:
    """Write a synthetic waypoint dataset to ``root`` (which must not exist)."""
    features = waypoint_features(
        {CAMERA: (image_size, image_size)},
        num_waypoints,
        use_videos=use_videos,
        state_dim=2 if with_actions else None,
        action_dim=2 if with_actions else None,
    )
    episodes = synthetic_episodes(
        num_episodes, seed=seed, image_size=image_size, num_frames=num_frames,
        num_waypoints=num_waypoints, stride=stride, with_actions=with_actions,
    )
    return write_waypoint_dataset(
        root, repo_id, fps, features, episodes, progress=progress, total=num_episodes, strict=True
    )
