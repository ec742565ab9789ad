"""Where a deployment's waypoints come from: an A0 checkpoint, or given explicitly."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..checkpoints import NotACheckpointError, load_checkpoint
from .errors import DeployError


class GivenWaypoints:
    """The same (T, 2) normalised (u, v) waypoints every episode (tests, hand-picked targets)."""

    def __init__(self, waypoints_uv):
        self.waypoints = np.asarray(waypoints_uv, dtype=np.float64)
        if self.waypoints.ndim != 2 or self.waypoints.shape[1] != 2 or len(self.waypoints) < 1:
            raise DeployError(f"waypoints must be a list of [u, v] pairs, got shape {self.waypoints.shape}.")
        if ((self.waypoints < 0) | (self.waypoints > 1)).any():
            raise DeployError(
                f"waypoints are normalised (u, v) = (x / width, y / height) in [0, 1], got "
                f"{self.waypoints.tolist()}."
            )

    @property
    def num_waypoints(self) -> int:
        return len(self.waypoints)

    def predict(self, rgb: np.ndarray, task: str) -> np.ndarray:
        return self.waypoints.copy()


class CheckpointWaypoints:
    """A0's prediction on the current frame (its own previous frame at an episode start)."""

    def __init__(self, checkpoint: str | Path, device: str = "cpu", seed: int = 0):
        try:
            self.policy, self.preprocessor = load_checkpoint(checkpoint, device)
        except NotACheckpointError as err:
            raise DeployError(
                f"{Path(checkpoint)} is not an A0 checkpoint (no config.json): pass a pretrained_model "
                "folder, e.g. outputs/train/<run>/checkpoints/last/pretrained_model."
            ) from err
        self.device = device
        self.seed = seed

    @property
    def num_waypoints(self) -> int:
        return int(self.policy.config.num_waypoints)

    def predict(self, rgb: np.ndarray, task: str) -> np.ndarray:
        import torch

        config = self.policy.config
        frame = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float()[None] / 255.0
        height, width = config.image_shape[1:]
        if tuple(frame.shape[-2:]) != (height, width):
            # Normalised waypoints are unchanged by a stretch, so predict at the model's input size.
            frame = torch.nn.functional.interpolate(
                frame, size=(height, width), mode="bilinear", antialias=True, align_corners=False
            )
        batch = self.preprocessor({config.image_key: frame, "task": [task]})
        noise = torch.randn(
            (1, config.num_waypoints, 2), generator=torch.Generator().manual_seed(self.seed)
        ).to(self.device)
        with torch.no_grad():
            waypoints = self.policy.predict_waypoints(batch, noise=noise)
        return waypoints[0].detach().cpu().double().numpy()
