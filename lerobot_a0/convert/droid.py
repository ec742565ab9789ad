"""`lerobot-a0-convert droid`: DROID in LeRobot format (``lerobot/droid_1.0.1``) -> A0 waypoint datasets.

Labels come from the robot itself: the gripper's Cartesian position is projected into an exterior
camera. The contact point is where the gripper closes (``observation.state.gripper_position``
first reaches ``--close-threshold``); the post-contact waypoints follow the projected gripper path
from there until it opens again, at a stride, padded with the last point. Every frame from the
episode start to the release gets a label: before contact it points at the coming contact, after
it the path starts at the gripper's current position. A frame whose waypoints leave the image or
lie behind the camera is skipped, and the summary says how many were.

Geometry (the conventions of DROID's calibration files, as used in its calibration example):

- ``camera_extrinsics.<camera>`` = (x, y, z, roll, pitch, yaw): the camera's pose in the robot
  base frame (camera-to-base), rotation = extrinsic x-y-z Euler angles, R = Rz(yaw) Ry(pitch)
  Rx(roll) (scipy ``Rotation.from_euler("xyz", ...)``); the camera frame is OpenCV's (x right,
  y down, z forward).
- ``observation.state.cartesian_position`` = the end effector's (x, y, z, roll, pitch, yaw) in the
  base frame, same Euler convention; ``--tcp-offset`` moves the projected point along its z axis.
- Intrinsics: the LeRobot port carries none, so they are given by the user (``--intrinsics FX FY
  CX CY``, optionally for another resolution with ``--intrinsics-size``). The default for DROID's
  320x180 frames is fx = fy = 130, cx = 159.5, cy = 89.5: a ZED 2 at HD720 (f ~ 520 px, the
  datasheet's ~70 deg vertical field of view) scaled by 1/4, centred. It is an assumption, not a
  calibration: pass a lab's values from DROID's ``intrinsics.json`` for exact labels.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..camera import pinhole_intrinsics, pixels_to_uv, project, scale_intrinsics
from ..data.contract import (
    ACTION,
    CAMERA_EXTRINSICS,
    CAMERA_INTRINSICS,
    DEFAULT_NUM_WAYPOINTS,
    STATE,
    WAYPOINTS,
    WAYPOINTS_MASK,
    image_key,
    record_original_image_size,
    waypoint_features,
)
from ..data.writer import Episode, EpisodeError
from ._common import DEFAULT_CAMERA, DEFAULT_STRIDE, SkipTally, failed_episode
from .local_dataset import LocalDataset
from .registry import Conversion, register_source
from .tcp_labels import MIN_DEPTH_M, contact_and_release

DROID_FPS = 15
DROID_CAMERAS = ("exterior_1_left", "exterior_2_left")
# The LeRobot port of DROID splits its state into named fields under observation.state.
GRIPPER = f"{STATE}.gripper_position"
CARTESIAN = f"{STATE}.cartesian_position"
SUCCESS = "is_episode_successful"
INSTRUCTIONS = ("language_instruction", "language_instruction_2", "language_instruction_3")
DEFAULT_INTRINSICS = (130.0, 130.0, 159.5, 89.5)  # fx, fy, cx, cy for 320x180 frames (see the module doc)
DEFAULT_INTRINSICS_SIZE = (180, 320)  # (height, width)


# --------------------------------------------------------------------------- geometry
def euler_xyz_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of extrinsic x-y-z Euler angles (..., 3): Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_euler("xyz", np.asarray(rpy, dtype=np.float64)).as_matrix()


def pose_to_matrix(xyz_rpy: np.ndarray) -> np.ndarray:
    """Homogeneous transforms (..., 4, 4) from (..., 6) poses (x, y, z, roll, pitch, yaw)."""
    xyz_rpy = np.asarray(xyz_rpy, dtype=np.float64)
    matrix = np.zeros((*xyz_rpy.shape[:-1], 4, 4))
    matrix[..., :3, :3] = euler_xyz_to_matrix(xyz_rpy[..., 3:6])
    matrix[..., :3, 3] = xyz_rpy[..., :3]
    matrix[..., 3, 3] = 1.0
    return matrix


def gripper_track(cartesian: np.ndarray, tcp_offset: float) -> np.ndarray:
    """Base-frame points (N, 3) of the gripper: the Cartesian positions moved ``tcp_offset`` metres
    along each end-effector z axis."""
    cartesian = np.asarray(cartesian, dtype=np.float64)
    points = cartesian[:, :3]
    if tcp_offset:
        points = points + tcp_offset * euler_xyz_to_matrix(cartesian[:, 3:6])[:, :, 2]
    return points


@dataclass
class GripperLabels:
    """Per-frame labels of one episode: frames [0, release), each valid or skipped with a reason."""

    waypoints: np.ndarray  # (release, T, 2) normalised
    valid: np.ndarray  # (release,) bool
    behind: np.ndarray  # (release,) bool: a waypoint lies behind the camera
    outside: np.ndarray  # (release,) bool: a waypoint leaves the image (and none is behind)
    contact: int
    release: int


def gripper_labels(
    pixels: np.ndarray,
    depth: np.ndarray,
    contact: int,
    release: int,
    width: int,
    height: int,
    *,
    num_waypoints: int,
    stride: int,
) -> GripperLabels:
    """The paper's waypoints along the projected gripper track, for every frame before the release.

    Frame t's waypoints are the track's points max(t, contact) + k * stride, clipped to the last
    frame before the release (padding with the last point)."""
    frames = np.arange(release)
    starts = np.maximum(frames, contact)
    indices = np.minimum(starts[:, None] + stride * np.arange(num_waypoints)[None], release - 1)
    behind_point = ~(depth > MIN_DEPTH_M)  # NaN depth counts as behind
    inside_point = (
        (pixels[:, 0] >= 0) & (pixels[:, 0] < width) & (pixels[:, 1] >= 0) & (pixels[:, 1] < height)
    )
    behind = behind_point[indices].any(axis=1)
    outside = ~behind & ~inside_point[indices].all(axis=1)
    safe = np.where(np.isfinite(pixels), pixels, 0.0)
    waypoints = pixels_to_uv(safe[indices], width, height, dtype=np.float32)
    return GripperLabels(waypoints, ~(behind | outside), behind, outside, contact, release)


# --------------------------------------------------------------------------- reading the LeRobot dataset
class DroidSource(LocalDataset):
    """A local LeRobot v3 dataset in the ``lerobot/droid_1.0.1`` layout, read one data file at a time."""

    def __init__(self, root: Path, repo_id: str = "lerobot/droid_1.0.1"):
        super().__init__(
            root,
            repo_id,
            download_hint="Download lerobot/droid_1.0.1 (e.g. `hf download lerobot/droid_1.0.1 --repo-type "
            "dataset --local-dir DIR`) and pass DIR.",
        )
        missing = [key for key in (GRIPPER, CARTESIAN) if key not in self.features]
        if missing:
            raise ValueError(
                f"{root} lacks {missing}: not a DROID dataset in LeRobot format (lerobot/droid_1.0.1 stores "
                f"{GRIPPER} and {CARTESIAN})."
            )

    def check_camera(self, camera: str) -> None:
        for key in (image_key(camera), f"camera_extrinsics.{camera}"):
            if key not in self.features:
                raise ValueError(
                    f"{self.root} has no {key!r}; DROID's exterior cameras are {list(DROID_CAMERAS)}."
                )


# --------------------------------------------------------------------------- episodes
@dataclass
class DroidOptions:
    root: Path
    cameras: tuple[str, ...] = (DROID_CAMERAS[0],)
    camera_name: str = DEFAULT_CAMERA  # every camera's frames are stored as observation.images.<camera_name>
    intrinsics: tuple[float, float, float, float] = DEFAULT_INTRINSICS
    intrinsics_size: tuple[int, int] | None = None  # (height, width) the intrinsics refer to; None = frames'
    tcp_offset: float = 0.0
    close_threshold: float = 0.25
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS
    stride: int = DEFAULT_STRIDE
    frame_stride: int = 1
    include_failures: bool = False
    with_state: bool = False


def _instruction(source: DroidSource, index: int, rows: dict[str, np.ndarray]) -> str:
    tasks = source.episode(index).get("tasks") or []
    for text in [*tasks, *(rows[c][0] for c in INSTRUCTIONS if c in rows)]:
        if isinstance(text, str) and text.strip():
            return text.strip()
    return ""


def _episode_frames(
    options: DroidOptions,
    source: DroidSource,
    index: int,
    camera: str,
    rows: dict[str, np.ndarray],
    tally: SkipTally,
) -> Iterator[dict]:
    height, width = source.frame_size(camera)
    intrinsics = pinhole_intrinsics(*options.intrinsics)
    if options.intrinsics_size is not None:
        intrinsics = scale_intrinsics(intrinsics, options.intrinsics_size, (height, width))
    gripper = rows[GRIPPER].reshape(-1)
    cartesian = rows[CARTESIAN].reshape(len(gripper), -1)
    extrinsics = rows[f"camera_extrinsics.{camera}"].reshape(len(gripper), -1)
    finite = np.isfinite(gripper).all() and np.isfinite(cartesian).all() and np.isfinite(extrinsics).all()
    if not finite:
        raise EpisodeError("the gripper, Cartesian or camera-extrinsics track contains NaN or inf")
    moments = contact_and_release(gripper, options.close_threshold)
    if moments is None:
        raise EpisodeError(
            f"the gripper never closes (max {GRIPPER} {gripper.max():.3f} < --close-threshold "
            f"{options.close_threshold}): no contact point"
        )
    camera_to_base = pose_to_matrix(extrinsics)  # the robot base is the "world" of these cameras
    pixels, depth = project(gripper_track(cartesian, options.tcp_offset), intrinsics, camera_to_base)
    labels = gripper_labels(
        pixels, depth, *moments, width, height, num_waypoints=options.num_waypoints, stride=options.stride
    )
    considered = np.arange(labels.release) % options.frame_stride == 0
    tally.add("DROID frames", "a waypoint lies behind the camera", int((labels.behind & considered).sum()))
    tally.add("DROID frames", "a waypoint leaves the image", int((labels.outside & considered).sum()))
    tally.add(
        "DROID frames", "no post-contact label after the gripper reopens", len(gripper) - labels.release
    )
    kept = np.flatnonzero(labels.valid & considered)
    if kept.size == 0:
        raise EpisodeError(
            f"no frame has all its waypoints in the image ({int(labels.outside.sum())} leave it, "
            f"{int(labels.behind.sum())} lie behind the camera); check --intrinsics, --cameras and "
            "--tcp-offset"
        )
    mask = np.ones(options.num_waypoints, dtype=np.float32)
    calibration = {CAMERA_INTRINSICS: intrinsics.astype(np.float32).reshape(9)}
    for t, image in zip(kept, source.frames(index, camera, kept.tolist()), strict=True):
        frame = {
            image_key(options.camera_name): image,
            WAYPOINTS: labels.waypoints[t],
            WAYPOINTS_MASK: mask,
            **calibration,
            CAMERA_EXTRINSICS: camera_to_base[t].astype(np.float32).reshape(16),
        }
        if options.with_state:
            frame[STATE] = rows[STATE][t].astype(np.float32)
            frame[ACTION] = rows[ACTION][t].astype(np.float32)
        yield frame


def droid_episodes(options: DroidOptions, source: DroidSource, tally: SkipTally) -> Iterator[Episode]:
    """One episode per (source episode, camera), lazily; unsuccessful episodes are left out unless asked."""
    columns = [
        GRIPPER,
        CARTESIAN,
        SUCCESS,
        *INSTRUCTIONS,
        *(f"camera_extrinsics.{c}" for c in options.cameras),
    ]
    if options.with_state:
        columns += [STATE, ACTION]
    for index in range(source.num_episodes):
        try:
            rows = source.rows(index, columns)
        except EpisodeError as err:
            for camera in options.cameras:
                yield failed_episode(f"episode_{index:06d}/{camera}", err)
            continue
        if (
            not options.include_failures
            and SUCCESS in rows
            and not bool(np.asarray(rows[SUCCESS]).reshape(-1)[0])
        ):
            tally.add("DROID episodes", "not successful (pass --include-failures to keep them)")
            continue
        task = _instruction(source, index, rows)
        for camera in options.cameras:
            yield Episode(
                f"episode_{index:06d}/{camera}",
                task,
                _episode_frames(options, source, index, camera, rows, tally),
            )


# --------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--root", type=Path, required=True, help="local copy of lerobot/droid_1.0.1 (LeRobot v3)"
    )
    parser.add_argument("--source-repo-id", default="lerobot/droid_1.0.1", help="the source dataset's id")
    parser.add_argument(
        "--cameras",
        nargs="+",
        default=[DROID_CAMERAS[0]],
        choices=DROID_CAMERAS,
        help="exterior camera(s) to label; each gives its own episodes (default: exterior_1_left)",
    )
    parser.add_argument(
        "--camera",
        default=DEFAULT_CAMERA,
        help=f"camera name of the stored frames, observation.images.<camera> (default: {DEFAULT_CAMERA})",
    )
    parser.add_argument(
        "--intrinsics",
        type=float,
        nargs=4,
        metavar=("FX", "FY", "CX", "CY"),
        default=list(DEFAULT_INTRINSICS),
        help="pinhole intrinsics in pixels (default: 130 130 159.5 89.5 for 320x180, an "
        "approximate ZED 2; DROID's intrinsics.json cameraMatrix is [fx, cx, fy, cy])",
    )
    parser.add_argument(
        "--intrinsics-size",
        type=int,
        nargs=2,
        metavar=("HEIGHT", "WIDTH"),
        default=None,
        help="resolution the --intrinsics refer to, e.g. 720 1280; they are scaled to the frames",
    )
    parser.add_argument(
        "--tcp-offset",
        type=float,
        default=0.0,
        help="metres along the end-effector z axis from the Cartesian position to the projected point",
    )
    parser.add_argument(
        "--close-threshold",
        type=float,
        default=0.25,
        help="gripper_position (0 open, 1 closed) at which the gripper counts as closed: the contact",
    )
    parser.add_argument(
        "--num-waypoints", type=int, default=DEFAULT_NUM_WAYPOINTS, help="waypoints per frame (T)"
    )
    parser.add_argument(
        "--stride",
        type=int,
        default=DEFAULT_STRIDE,
        help=f"frames between waypoints along the gripper track (default {DEFAULT_STRIDE})",
    )
    parser.add_argument("--frame-stride", type=int, default=1, help="store every k-th frame")
    parser.add_argument("--include-failures", action="store_true", help="also convert unsuccessful episodes")
    parser.add_argument(
        "--with-state",
        action="store_true",
        help="also copy observation.state and action (joint positions + gripper)",
    )
    parser.add_argument(
        "--video", action="store_true", help="store frames as AV1 video instead of PNG images"
    )


def options_from_args(args: argparse.Namespace) -> DroidOptions:
    for name in ("num_waypoints", "stride", "frame_stride"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}.")
    if not 0.0 < args.close_threshold <= 1.0:
        raise ValueError(f"--close-threshold must be in (0, 1], got {args.close_threshold}.")
    fx, fy, cx, cy = args.intrinsics
    if fx <= 0 or fy <= 0 or not all(map(math.isfinite, args.intrinsics)):
        raise ValueError(f"--intrinsics needs positive finite focal lengths, got {args.intrinsics}.")
    cameras = tuple(dict.fromkeys(args.cameras))
    if args.intrinsics_size is not None and min(args.intrinsics_size) < 1:
        raise ValueError(f"--intrinsics-size needs a positive HEIGHT and WIDTH, got {args.intrinsics_size}.")
    return DroidOptions(
        root=args.root,
        cameras=cameras,
        camera_name=args.camera,
        intrinsics=tuple(args.intrinsics),
        intrinsics_size=tuple(args.intrinsics_size) if args.intrinsics_size else None,
        tcp_offset=args.tcp_offset,
        close_threshold=args.close_threshold,
        num_waypoints=args.num_waypoints,
        stride=args.stride,
        frame_stride=args.frame_stride,
        include_failures=args.include_failures,
        with_state=args.with_state,
    )


def prepare(args: argparse.Namespace) -> Conversion:
    """The episodes to write (one per DROID episode, labeled from its gripper path) and their features."""
    options = options_from_args(args)
    source = DroidSource(options.root, args.source_repo_id)
    for camera in options.cameras:
        source.check_camera(camera)
    sizes = {camera: source.frame_size(camera) for camera in options.cameras}
    if len(set(sizes.values())) > 1:
        raise ValueError(
            f"The chosen cameras store frames of different sizes {sizes}; convert them separately."
        )
    height, width = next(iter(sizes.values()))
    state_dim = action_dim = None
    if options.with_state:
        if STATE not in source.features or ACTION not in source.features:
            raise ValueError(f"--with-state needs {STATE} and {ACTION} in {options.root}.")
        state_dim, action_dim = source.features[STATE]["shape"][0], source.features[ACTION]["shape"][0]
    features = waypoint_features(
        {options.camera_name: (height, width)},
        options.num_waypoints,
        use_videos=args.video,
        state_dim=state_dim,
        action_dim=action_dim,
        camera_calibration=True,
    )
    record_original_image_size(features, width, height)
    tally = SkipTally()
    return Conversion(
        features,
        droid_episodes(options, source, tally),
        source.meta.fps,
        total=source.num_episodes * len(options.cameras),
        robot_type="franka",
        notes=tally,
    )


register_source(
    "droid",
    "DROID (lerobot/droid_1.0.1 layout): gripper positions projected into an exterior camera",
    add_arguments,
    prepare,
)
