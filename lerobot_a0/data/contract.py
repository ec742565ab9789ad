"""The Embodiment-Agnostic Affordance Representation as LeRobot (v3) dataset features.

Every converter, the simulator's demonstration recorder and the A0 policy share these keys:

- ``observation.images.<camera>``: RGB frames (``image`` or ``video`` feature, H x W x 3).
- ``observation.waypoints``: float32 (T, 2), normalised (u, v) = (x / W, y / H) of the original
  image; the contact point, then the post-contact trajectory from this frame on, padded by
  repeating the last point.
- ``observation.waypoints_mask``: float32 (T,), 1 where a waypoint is supervised.
- ``task``: the instruction (LeRobot's per-frame task string).

Optional: ``observation.previous_images.<camera>``, the frame ``history_stride`` steps back (the
current frame itself in an episode's first ``history_stride`` frames), stored beside each frame so
that training reads the pair from one row instead of through LeRobot's observation delta
indices, which query every ``observation.*`` key per sample (~12x slower data loading, measured).

Passed through untouched: ``observation.state``, ``action``,
``observation.camera_intrinsics`` (3x3 row-major, flattened to 9) and
``observation.camera_extrinsics`` (4x4 camera-to-world, row-major, flattened to 16).

What the action-execution planner reads besides those: ``observation.depth`` (float32 (H, W),
metres along the optical axis) and, for the ``a0_oracle`` policy, ``observation.oracle_waypoints``
(ground-truth waypoints, as ``observation.waypoints``). The a0_tabletop env gives them under
LeRobot's raw gym keys (``ENV_*`` below); `env_features_map` says which contract key each becomes.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping

import numpy as np

OBSERVATION_PREFIX = "observation."
IMAGES_PREFIX = "observation.images."
PREVIOUS_IMAGES_PREFIX = "observation.previous_images."
HISTORY_STRIDE_KEY = "history_stride"
WAYPOINTS = "observation.waypoints"
WAYPOINTS_MASK = "observation.waypoints_mask"
STATE = "observation.state"
ACTION = "action"
CAMERA_INTRINSICS = "observation.camera_intrinsics"
CAMERA_EXTRINSICS = "observation.camera_extrinsics"
DEPTH = "observation.depth"
ORACLE_WAYPOINTS = "observation.oracle_waypoints"
TASK = "task"

CAMERA_INTRINSICS_SHAPE = (9,)  # 3x3 K, row-major
CAMERA_EXTRINSICS_SHAPE = (16,)  # 4x4 camera-to-world, row-major

# The a0_tabletop env's raw observation keys (LeRobot's gym conventions: ``pixels`` holds one frame
# per camera, ``agent_pos`` the robot state); `env_features_map` maps them onto the keys above.
ENV_PIXELS = "pixels"
ENV_DEPTH = "depth"
ENV_STATE = "agent_pos"
ENV_CAMERA_INTRINSICS = "camera_intrinsics"
ENV_CAMERA_EXTRINSICS = "camera_extrinsics"
ENV_ORACLE_WAYPOINTS = "oracle_waypoints"

DEFAULT_NUM_WAYPOINTS = 5
# Where converters that store resized frames note the size the waypoints are normalised by.
ORIGINAL_SIZE_KEY = "original_image_size"


def image_key(camera: str) -> str:
    return f"{IMAGES_PREFIX}{camera}"


def env_pixels_key(camera: str) -> str:
    """A camera's key in an `EnvConfig`'s ``features``: LeRobot names them ``pixels/<camera>``."""
    return f"{ENV_PIXELS}/{camera}"


def env_features_map(cameras: Iterable[str]) -> dict[str, str]:
    """`EnvConfig.features_map` of the a0_tabletop env: raw observation key -> data-contract key."""
    return {
        ACTION: ACTION,
        ENV_STATE: STATE,
        **{env_pixels_key(camera): image_key(camera) for camera in cameras},
        ENV_DEPTH: DEPTH,
        ENV_CAMERA_INTRINSICS: CAMERA_INTRINSICS,
        ENV_CAMERA_EXTRINSICS: CAMERA_EXTRINSICS,
    }


def previous_image_key(camera_or_key: str) -> str:
    """``observation.previous_images.<camera>`` of a camera name or its ``observation.images.`` key."""
    camera = camera_or_key[len(IMAGES_PREFIX) :] if camera_or_key.startswith(IMAGES_PREFIX) else camera_or_key
    return f"{PREVIOUS_IMAGES_PREFIX}{camera}"


def stored_history_stride(features: Mapping[str, dict], camera_key: str) -> int | None:
    """The stride of a dataset's stored previous frames for that camera (None: none stored)."""
    feature = features.get(previous_image_key(camera_key))
    if feature is None:
        return None
    return int((feature.get("info") or {}).get(HISTORY_STRIDE_KEY, 0)) or None


def waypoint_features(
    cameras: Mapping[str, tuple[int, int]],
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
    *,
    use_videos: bool = False,
    state_dim: int | None = None,
    action_dim: int | None = None,
    camera_calibration: bool = False,
    state_names: list[str] | None = None,
    action_names: list[str] | None = None,
    history_stride: int | None = None,
) -> dict[str, dict]:
    """LeRobot ``features`` dict for a dataset in the A0 data contract.

    Args:
        cameras: camera name -> (height, width) of its frames.
        num_waypoints: T, the number of waypoints per frame.
        use_videos: store frames as video (smaller) instead of PNG images.
        state_dim / action_dim: add ``observation.state`` / ``action`` of that size.
        camera_calibration: add ``observation.camera_intrinsics`` and ``..._extrinsics``.
        history_stride: also store each camera's frame this many steps back
            (``observation.previous_images.<camera>``, see `previous_frames`).
    """
    if not cameras:
        raise ValueError("A waypoint dataset needs at least one camera, e.g. cameras={'front': (224, 224)}.")
    if num_waypoints < 1:
        raise ValueError(f"num_waypoints must be >= 1, got {num_waypoints}.")
    features: dict[str, dict] = {}
    for camera, (height, width) in cameras.items():
        features[image_key(camera)] = {
            "dtype": "video" if use_videos else "image",
            "shape": (int(height), int(width), 3),
            "names": ["height", "width", "channels"],
        }
    if history_stride is not None:
        if history_stride < 1:
            raise ValueError(f"history_stride must be >= 1 (frames back), got {history_stride}.")
        for camera in cameras:
            features[previous_image_key(camera)] = {
                **features[image_key(camera)],
                "info": {HISTORY_STRIDE_KEY: int(history_stride)},
            }
    features[WAYPOINTS] = {"dtype": "float32", "shape": (num_waypoints, 2), "names": ["waypoint", "uv"]}
    features[WAYPOINTS_MASK] = {"dtype": "float32", "shape": (num_waypoints,), "names": ["waypoint"]}
    if state_dim is not None:
        features[STATE] = {"dtype": "float32", "shape": (state_dim,), "names": state_names}
    if action_dim is not None:
        features[ACTION] = {"dtype": "float32", "shape": (action_dim,), "names": action_names}
    if camera_calibration:
        features[CAMERA_INTRINSICS] = {"dtype": "float32", "shape": CAMERA_INTRINSICS_SHAPE, "names": None}
        features[CAMERA_EXTRINSICS] = {"dtype": "float32", "shape": CAMERA_EXTRINSICS_SHAPE, "names": None}
    return features


def camera_names(features: Mapping[str, dict]) -> list[str]:
    """Camera names of a features dict (dataset or policy), in their stored order."""
    return [key[len(IMAGES_PREFIX) :] for key in features if key.startswith(IMAGES_PREFIX)]


def validate_waypoints(waypoints: np.ndarray, mask: np.ndarray, *, where: str = "frame") -> None:
    """Raise a ValueError naming the problem if a waypoint label breaks the contract."""
    waypoints = np.asarray(waypoints)
    mask = np.asarray(mask)
    if waypoints.ndim != 2 or waypoints.shape[1] != 2:
        raise ValueError(f"{where}: {WAYPOINTS} must have shape (T, 2), got {waypoints.shape}.")
    if mask.shape != (waypoints.shape[0],):
        raise ValueError(
            f"{where}: {WAYPOINTS_MASK} must have shape ({waypoints.shape[0]},), got {mask.shape}."
        )
    if not np.isfinite(waypoints).all():
        raise ValueError(
            f"{where}: {WAYPOINTS} contains NaN or inf: {waypoints.tolist()}. Drop or repair this label."
        )
    if not np.isin(mask, (0.0, 1.0)).all():
        raise ValueError(f"{where}: {WAYPOINTS_MASK} must hold only 0 and 1, got {mask.tolist()}.")
    if mask[0] != 1.0:
        raise ValueError(
            f"{where}: the contact point (waypoint 0) must be supervised; mask is {mask.tolist()}."
        )
    supervised = waypoints[mask > 0]
    if (supervised < 0.0).any() or (supervised > 1.0).any():
        raise ValueError(
            f"{where}: supervised waypoints must be normalised (u, v) in [0, 1] (x / width, y / height) "
            f"of the original image; got {supervised.tolist()}. Points outside the image cannot be labels."
        )


def record_original_image_size(features: dict[str, dict], width: int, height: int) -> dict[str, dict]:
    """Note in a dataset's features the size of the images its waypoints are normalised by.

    Converters that store resized frames call this, so that errors can be reported in pixels of the
    original image; LeRobot keeps the extra ``info`` entry of a feature in ``meta/info.json``.
    """
    if width < 1 or height < 1:
        raise ValueError(f"The original image size must be positive, got {width}x{height}.")
    features[WAYPOINTS].setdefault("info", {})[ORIGINAL_SIZE_KEY] = {
        "width": int(width),
        "height": int(height),
    }
    return features


def original_image_size(features: Mapping[str, dict], camera_key: str) -> tuple[tuple[int, int], str]:
    """((width, height), where it comes from) of the images a dataset's waypoints refer to: the size
    recorded by its converter, else the stored frames' own size."""
    recorded = ((features.get(WAYPOINTS) or {}).get("info") or {}).get(ORIGINAL_SIZE_KEY)
    if recorded:
        return (int(recorded["width"]), int(recorded["height"])), "recorded by the converter"
    height, width = features[camera_key]["shape"][:2]
    return (int(width), int(height)), "stored frame size"


def previous_frames(frames, history_stride: int, cameras: list[str]):
    """Add ``observation.previous_images.<camera>`` to each frame dict of an episode (an iterable,
    consumed lazily): frame t gets camera frame t - k, or its own in the first k frames, as a
    policy sees it at an episode start."""
    past: deque = deque(maxlen=history_stride + 1)
    for frame in frames:
        past.append({camera: frame[image_key(camera)] for camera in cameras})
        source = past[0] if len(past) == history_stride + 1 else past[-1]
        yield {**frame, **{previous_image_key(camera): source[camera] for camera in cameras}}
