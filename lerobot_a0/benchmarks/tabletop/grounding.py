"""Grounding metric of the a0_tabletop benchmark: does a predicted contact point land on the object
the instruction names?

The named object's pixels come from MuJoCo's segmentation render of the env camera (every geom of
the oracle's ``target_body``); a contact point hits when it lies within ``tolerance_px`` pixels of
one of them (pixel centres at integer coordinates, the data contract's convention).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from lerobot_a0.camera import uv_to_pixels
from lerobot_a0.data.contract import DEFAULT_NUM_WAYPOINTS, ENV_PIXELS
from lerobot_a0.sim.config import CAMERA

DEFAULT_TOLERANCE_PX = 2.0


def target_pixels(env) -> np.ndarray:
    """Boolean (H, W) mask of the named object's pixels in the env camera's current view."""
    env = env.unwrapped
    height, width = env.image_size
    target = env.model.body(env.task_oracle().target_body).id
    renderer = mujoco.Renderer(env.model, height, width)
    try:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(env.data, camera=CAMERA)
        segmentation = renderer.render()  # (H, W, 2): object id, object type
    finally:
        renderer.close()
    ids, types = segmentation[..., 0], segmentation[..., 1]
    is_geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
    body_of = np.full(ids.shape, -1)
    body_of[is_geom] = env.model.geom_bodyid[ids[is_geom]]
    return body_of == target


def distance_to_mask(pixel_xy: np.ndarray, mask: np.ndarray) -> float:
    """Distance (px) from a pixel (x, y) to the nearest pixel of ``mask`` (0 inside it; inf if the
    mask is empty). Points outside the image are measured to the nearest mask pixel too."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask must be a (H, W) boolean image, got shape {mask.shape}.")
    if not mask.any():
        return float("inf")
    x, y = (float(c) for c in np.asarray(pixel_xy, dtype=np.float64).reshape(2))
    rows, cols = np.nonzero(mask)
    return float(np.sqrt(np.min((cols - x) ** 2 + (rows - y) ** 2)))


def contact_distance_px(contact_uv: np.ndarray, mask: np.ndarray) -> float:
    """Distance (px) from a normalised contact point (u, v) of the frame to ``mask``."""
    height, width = np.asarray(mask).shape
    return distance_to_mask(uv_to_pixels(np.asarray(contact_uv).reshape(2), width, height), mask)


def contact_hits(
    contact_uv: np.ndarray, mask: np.ndarray, tolerance_px: float = DEFAULT_TOLERANCE_PX
) -> bool:
    """Whether a normalised contact point (u, v) of the frame lies on ``mask`` within the tolerance."""
    return contact_distance_px(contact_uv, mask) <= tolerance_px


@dataclass
class GroundingScene:
    """The first frame of one held-out episode, with what grounding is judged against."""

    task: str
    seed: int
    instruction: str
    frame: np.ndarray  # uint8 (H, W, 3), as the env renders it
    target: np.ndarray  # bool (H, W), the named object's pixels
    waypoints: np.ndarray  # (T, 2) ground-truth waypoints of the scene


def grounding_scenes(
    task: str,
    seeds,
    robot: str = "panda",
    image_size: tuple[int, int] = (224, 224),
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
    wordings: str = "train",
) -> list[GroundingScene]:
    """Render the first frame of each seed of ``task`` with its target mask and ground truth, the
    instruction worded from ``wordings`` (`lerobot_a0.sim.wordings`)."""
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ground_truth_waypoints

    env = A0TabletopEnv(
        task=task,
        robot=robot,
        observation_height=image_size[0],
        observation_width=image_size[1],
        obs_mode="rgb",
        wordings=wordings,
    )
    scenes = []
    try:
        for seed in seeds:
            observation, _ = env.reset(seed=int(seed))
            scenes.append(
                GroundingScene(
                    task,
                    int(seed),
                    env.task_description,
                    observation[ENV_PIXELS][CAMERA],
                    target_pixels(env),
                    ground_truth_waypoints(env, num_waypoints),
                )
            )
    finally:
        env.close()
    return scenes


@torch.no_grad()
def predict_first_waypoints(policy, scenes: list[GroundingScene], batch_size: int = 64) -> np.ndarray:
    """(N, T, 2) waypoints ``policy`` predicts from each scene's still first frame (fixed noise)."""
    key = policy.config.image_key
    generator = torch.Generator().manual_seed(0)
    predictions = []
    for start in range(0, len(scenes), batch_size):
        chunk = scenes[start : start + batch_size]
        frames = torch.from_numpy(np.stack([s.frame for s in chunk])).permute(0, 3, 1, 2).float() / 255.0
        noise = torch.randn(len(chunk), policy.config.num_waypoints, 2, generator=generator)
        batch = {key: frames.to(policy.config.device), "task": [s.instruction for s in chunk]}
        predictions.append(
            policy.predict_waypoints(batch, noise=noise.to(policy.config.device)).cpu().numpy()
        )
    return np.concatenate(predictions)


def grounding_report(
    scenes: list[GroundingScene], predictions: np.ndarray, tolerance_px: float = DEFAULT_TOLERANCE_PX
) -> dict:
    """Per task: share of first frames whose predicted contact point lies on the named object,
    the median contact / waypoint error in pixels, and the missed scenes (seed, instruction, how
    far the contact landed from the named object) so that a miss can be traced to its wording."""
    report: dict[str, dict] = {}
    for task in dict.fromkeys(s.task for s in scenes):
        rows = [(s, p) for s, p in zip(scenes, predictions, strict=True) if s.task == task]
        hits, contact_errors, path_errors, misses = [], [], [], []
        for scene, predicted in rows:
            height, width = scene.target.shape
            scale = np.array([width, height])
            off = contact_distance_px(predicted[0], scene.target)
            hits.append(off <= tolerance_px)
            contact_errors.append(float(np.linalg.norm((predicted[0] - scene.waypoints[0]) * scale)))
            path_errors.append(float(np.abs((predicted - scene.waypoints) * scale).mean()))
            if not hits[-1]:
                misses.append({"seed": scene.seed, "instruction": scene.instruction, "off_px": round(off, 1)})
        report[task] = {
            "hit_rate": float(np.mean(hits)),
            "hits": int(np.sum(hits)),
            "scenes": len(rows),
            "median_contact_error_px": float(np.median(contact_errors)),
            "median_waypoint_mae_px": float(np.median(path_errors)),
            "misses": misses,
        }
    return report
