"""`lerobot-a0-convert lerobot`: a user's own `lerobot-record` dataset -> A0 waypoint labels.

For each frame, the joint state in the driver's units (`joint_states`) goes through the forward
kinematics of the planner's robot description to the gripper's TCP in the robot base frame, which
the camera calibration (`lerobot-a0-calibrate`'s JSON) projects into the named camera's frames;
`tcp_labels` finds the contact and turns the projected track into each frame's T waypoints. Every
other feature of the dataset (frames of all cameras, state, action, depth, ...) passes through, so
the result still trains LeRobot's own policies.

Recordings of `lerobot-a0-deploy` carry their calibration in ``observation.camera_intrinsics`` /
``..._extrinsics`` and convert without ``--calibration``; their predicted waypoints are replaced by
what the arm did. A frame whose contact point leaves the image is dropped (the contract supervises
the contact point always); a later waypoint outside the image is masked. Both are reported per
episode, never clipped into the image.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..camera import project_distorted
from ..data.contract import (
    CAMERA_EXTRINSICS,
    CAMERA_EXTRINSICS_SHAPE,
    CAMERA_INTRINSICS,
    CAMERA_INTRINSICS_SHAPE,
    DEFAULT_NUM_WAYPOINTS,
    HISTORY_STRIDE_KEY,
    STATE,
    WAYPOINTS,
    WAYPOINTS_MASK,
    camera_names,
    image_key,
    previous_frames,
    previous_image_key,
)
from ..data.writer import Episode, EpisodeError
from ._common import DEFAULT_STRIDE, add_frame_arguments, failed_episode
from .joint_states import SO101_UNITS, StateLayout, state_layout
from .local_dataset import BOOKKEEPING, LocalDataset
from .registry import Conversion, register_source
from .tcp_labels import CONTACT_RULES, PATH_SAMPLINGS, ContactSettings, FrameLabels, frame_labels

POSITION_TOLERANCE_M = 0.002  # a given calibration and a recorded one agree within this


@dataclass
class CameraModel:
    """The labelled camera: K (3, 3), distortion, camera-to-base (N or 1, 4, 4), image (W, H)."""

    intrinsics: np.ndarray
    distortion: np.ndarray
    camera_to_base: np.ndarray
    image_size: tuple[int, int]
    source: str  # named in messages: the calibration file, or "the recording"


def _calibration_camera(path: Path, image_size: tuple[int, int], camera: str) -> CameraModel:
    from ..calibration.io import load_calibration

    calibration = load_calibration(path)
    if tuple(calibration.image_size) != tuple(image_size):
        width, height = calibration.image_size
        raise ValueError(
            f"{path} calibrates {width}x{height} frames (camera {calibration.camera_serial!r}), but the "
            f"dataset's {camera!r} frames are {image_size[0]}x{image_size[1]}: pass the calibration of this "
            "camera at this resolution (lerobot-a0-calibrate with frames of the recording's size)"
        )
    return CameraModel(
        calibration.intrinsics,
        calibration.distortion,
        calibration.camera_to_base[None],
        image_size,
        str(path),
    )


def _check_agrees(given: CameraModel, intrinsics: np.ndarray, camera_to_base: np.ndarray) -> None:
    """A deployment recording names its camera's calibration; a different one given is refused."""
    off_k = np.abs(intrinsics - given.intrinsics).max() > 1e-3 * given.intrinsics[0, 0]
    off_t = np.linalg.norm(camera_to_base[:3, 3] - given.camera_to_base[0, :3, 3]) > POSITION_TOLERANCE_M
    if off_k or off_t:
        raise ValueError(
            f"{given.source} is not the calibration this dataset was recorded with (its "
            f"{CAMERA_INTRINSICS} / {CAMERA_EXTRINSICS} differ: another camera, or the camera moved); "
            "leave out --calibration to use the recorded one"
        )


# --------------------------------------------------------------------------------------- options
@dataclass
class RecordingOptions:
    root: Path
    robot: str
    camera: str
    calibration: Path | None = None
    source_repo_id: str = "local/recording"
    so101_units: str = "degrees"
    so101_calibration: Path | None = None
    contact: ContactSettings = ContactSettings()
    use_videos: bool = False
    history_stride: int | None = None  # also store each frame's previous frame this many steps back


class Recording:
    """The dataset to convert, checked against the robot and the camera before anything is read."""

    def __init__(self, options: RecordingOptions):
        from ..planner.ik import ArmKinematics

        self.options = options
        self.source = LocalDataset(options.root, options.source_repo_id)
        features = self.source.features
        key = image_key(options.camera)
        if key not in features:
            raise ValueError(
                f"{options.root} has no camera {options.camera!r} ({key}); its cameras are "
                f"{camera_names(features)}: pass one of them as --camera"
            )
        if STATE not in features:
            raise ValueError(f"{options.root} has no {STATE}: the joint state is what the labels come from")
        self.layout: StateLayout = state_layout(
            features[STATE].get("names"),
            options.robot,
            so101_units=options.so101_units,
            so101_calibration=options.so101_calibration,
        )
        height, width = self.source.frame_size(options.camera)
        self.image_size = (width, height)
        self.recorded_calibration = CAMERA_INTRINSICS in features and CAMERA_EXTRINSICS in features
        if options.calibration is None and not self.recorded_calibration:
            raise ValueError(
                f"{options.root} carries no camera calibration: pass --calibration with "
                f"lerobot-a0-calibrate's JSON for the {options.camera!r} camera"
            )
        self.given = (
            None
            if options.calibration is None
            else _calibration_camera(options.calibration, self.image_size, options.camera)
        )
        if self.given is not None and self.recorded_calibration and self.source.num_episodes:
            first = self.source.rows(0, [CAMERA_INTRINSICS, CAMERA_EXTRINSICS])
            self.camera_model(first)  # refuses a calibration other than the recorded one before writing
        spec = self.layout.spec
        self.kinematics = ArmKinematics(
            spec.model(), spec.arm_joints, spec.tcp_site, spec.home, spec.velocity_limits
        )
        self.cameras = [k for k, f in features.items() if f["dtype"] in ("image", "video")]
        self.columns = [
            k
            for k in features
            if k not in self.cameras and k not in BOOKKEEPING and k not in (WAYPOINTS, WAYPOINTS_MASK)
        ]

    # ------------------------------------------------------------------------------- features
    def features(self) -> dict[str, dict]:
        """The source's features, frames stored as asked, plus the labels and the calibration."""
        source = self.source.features
        features: dict[str, dict] = {}
        for key in self.cameras:
            kind = "video" if self.options.use_videos else "image"
            features[key] = {
                "dtype": kind,
                "shape": tuple(source[key]["shape"]),
                "names": source[key]["names"],
            }
        for key in self.columns:
            features[key] = {k: v for k, v in source[key].items() if k != "fps"}
            features[key]["shape"] = tuple(features[key]["shape"])
        count = self.options.contact.num_waypoints
        features[WAYPOINTS] = {"dtype": "float32", "shape": (count, 2), "names": ["waypoint", "uv"]}
        features[WAYPOINTS_MASK] = {"dtype": "float32", "shape": (count,), "names": ["waypoint"]}
        features[CAMERA_INTRINSICS] = {"dtype": "float32", "shape": CAMERA_INTRINSICS_SHAPE, "names": None}
        features[CAMERA_EXTRINSICS] = {"dtype": "float32", "shape": CAMERA_EXTRINSICS_SHAPE, "names": None}
        if self.options.history_stride is not None:
            camera = image_key(self.options.camera)
            info = {HISTORY_STRIDE_KEY: int(self.options.history_stride)}
            features[previous_image_key(self.options.camera)] = {**features[camera], "info": info}
        return features

    # ------------------------------------------------------------------------------- one episode
    def camera_model(self, rows: dict[str, np.ndarray]) -> CameraModel:
        if not self.recorded_calibration:
            return self.given
        intrinsics = rows[CAMERA_INTRINSICS].reshape(-1, 3, 3)
        camera_to_base = rows[CAMERA_EXTRINSICS].reshape(-1, 4, 4).astype(np.float64)
        if self.given is not None:
            _check_agrees(self.given, intrinsics[0], camera_to_base[0])
            return self.given
        return CameraModel(intrinsics[0].astype(np.float64), np.zeros(5), camera_to_base, self.image_size, "")

    def labels(self, rows: dict[str, np.ndarray]) -> tuple[FrameLabels, CameraModel]:
        """One episode's labels from its rows (state, and the recorded calibration if any)."""
        track = self.layout.track(rows[STATE])
        tcp = np.array([self.kinematics.forward(q) for q in track.angles])
        camera = self.camera_model(rows)
        labels = frame_labels(
            tcp,
            track.closure,
            camera.intrinsics,
            camera.camera_to_base if len(camera.camera_to_base) > 1 else camera.camera_to_base[0],
            camera.image_size,
            self.options.contact,
            project=lambda points, k, pose: project_distorted(points, k, camera.distortion, pose),
        )
        return labels, camera

    def episode_frames(self, index: int, rows: dict[str, np.ndarray], report: list[str]) -> Iterator[dict]:
        labels, camera = self.labels(rows)
        count = len(labels.mask)
        dropped = np.flatnonzero(labels.outside[:, 0])
        if labels.outside[labels.contact.start, 0]:
            raise EpisodeError(
                f"the contact point (frame {labels.contact.start}) lies outside the {self.options.camera!r} "
                "image: the camera does not see the contact; check --camera and --calibration"
            )
        masked = int((labels.outside[:, 1:].any(axis=1) & ~labels.outside[:, 0]).sum())
        if dropped.size or masked:
            report.append(
                f"episode {index}: {dropped.size} of {count} frames dropped (contact point outside the "
                f"image: frames {_ranges(dropped)}), {masked} with waypoints outside the image masked"
            )
        poses = np.broadcast_to(camera.camera_to_base, (count, 4, 4))
        keep = np.flatnonzero(~labels.outside[:, 0])
        images = {key: self.source.key_frames(index, key, keep.tolist()) for key in self.cameras}
        for t in keep:
            frame = {key: _cell(rows[key][t], self.source.features[key]) for key in self.columns}
            frame.update({key: next(frames) for key, frames in images.items()})
            frame[WAYPOINTS] = labels.waypoints[t]
            frame[WAYPOINTS_MASK] = labels.mask[t]
            frame[CAMERA_INTRINSICS] = camera.intrinsics.astype(np.float32).reshape(9)
            frame[CAMERA_EXTRINSICS] = poses[t].astype(np.float32).reshape(16)
            yield frame

    def episodes(self, report: list[str]) -> Iterator[Episode]:
        for index in range(self.source.num_episodes):
            source_id = f"episode_{index:06d}"
            try:
                rows = self.source.rows(index, self.columns)
            except EpisodeError as err:
                yield failed_episode(source_id, err)
                continue
            tasks = self.source.episode(index).get("tasks") or [""]
            frames = self.episode_frames(index, rows, report)
            if self.options.history_stride is not None:  # of the kept frames: a dropped one is skipped
                frames = previous_frames(frames, self.options.history_stride, [self.options.camera])
            yield Episode(source_id, str(tasks[0]), frames)


def _cell(value, feature: dict) -> np.ndarray:
    """One stored value in its feature's dtype and shape (nested lists come back as object arrays)."""
    if feature["dtype"] == "string":
        return value
    if isinstance(value, np.ndarray) and value.dtype == object:
        value = np.stack([np.asarray(v) for v in value])
    return np.asarray(value, dtype=feature["dtype"]).reshape(feature["shape"])


def _ranges(frames: np.ndarray) -> str:
    """[3, 4, 5, 9] -> "3-5, 9"."""
    if not len(frames):
        return "none"
    breaks = np.flatnonzero(np.diff(frames) > 1)
    starts, ends = np.concatenate([[0], breaks + 1]), np.concatenate([breaks, [len(frames) - 1]])
    return ", ".join(
        str(frames[a]) if a == b else f"{frames[a]}-{frames[b]}" for a, b in zip(starts, ends, strict=True)
    )


# ------------------------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..robots import planner_robots

    parser.add_argument("--root", type=Path, required=True, help="the recorded LeRobot v3 dataset folder")
    parser.add_argument("--source-repo-id", default="local/recording", help="the recorded dataset's id")
    parser.add_argument("--robot", required=True, choices=planner_robots(), help="the arm that recorded it")
    parser.add_argument(
        "--calibration",
        type=Path,
        default=None,
        help="lerobot-a0-calibrate's JSON for --camera (not needed for lerobot-a0-deploy recordings)",
    )
    add_frame_arguments(parser, default_fps=None, resize=False)
    robot = parser.add_argument_group("joint state")
    robot.add_argument(
        "--so101-units",
        choices=SO101_UNITS,
        default="degrees",
        help="so101_follower positions: LeRobot degrees (use_degrees=True) or -100..100 of each "
        "joint's range",
    )
    robot.add_argument(
        "--so101-calibration",
        type=Path,
        default=None,
        help="the follower's motor calibration JSON, needed with --so101-units range",
    )
    contact = parser.add_argument_group("contact and waypoints")
    defaults = ContactSettings()
    contact.add_argument(
        "--contact",
        choices=CONTACT_RULES,
        default=defaults.rule,
        help="'grasp': where the gripper closes; 'lowest': where the TCP reaches its lowest height "
        "(pressing, pushing); 'auto': grasp when one happens, else lowest (default)",
    )
    for flag, default, help in (
        (
            "--close-threshold",
            defaults.close_threshold,
            "closure rise (0 open .. 1 closed) that counts as closing",
        ),
        ("--min-travel", defaults.min_travel, "metres the TCP moves before a closing counts as a grasp"),
        ("--grasp-depth", defaults.grasp_depth, "metres from a grasped part's visible top down to the TCP"),
        ("--band", defaults.band, "metres above the TCP's lowest height that count as touching (lowest)"),
    ):
        contact.add_argument(flag, type=float, default=default, help=f"{help} (default: {default})")
    contact.add_argument(
        "--sampling",
        choices=PATH_SAMPLINGS,
        default=defaults.sampling,
        help="post-contact waypoints at the path's corners (default), every --stride frames (the "
        "paper's sampling) or evenly spaced along the path's length",
    )
    contact.add_argument(
        "--stride", type=int, default=DEFAULT_STRIDE, help="frames between waypoints with --sampling stride"
    )
    contact.add_argument(
        "--num-waypoints", type=int, default=DEFAULT_NUM_WAYPOINTS, help="waypoints per frame (T)"
    )
    contact.add_argument(
        "--mask-padding",
        action="store_true",
        help="mask the repeats of the last point where fewer than T points remain (default: supervise "
        "them, as the data contract pads)",
    )
    parser.add_argument(
        "--history-stride",
        type=int,
        default=None,
        help="also store each frame's previous frame this many steps back, for training with "
        "--policy.previous_frame_source=stored (faster loading)",
    )


def options_from_args(args: argparse.Namespace) -> RecordingOptions:
    return RecordingOptions(
        root=args.root,
        robot=args.robot,
        camera=args.camera,
        calibration=args.calibration,
        source_repo_id=args.source_repo_id,
        so101_units=args.so101_units,
        so101_calibration=args.so101_calibration,
        contact=ContactSettings(
            rule=args.contact,
            close_threshold=args.close_threshold,
            min_travel=args.min_travel,
            grasp_depth=args.grasp_depth,
            band=args.band,
            sampling=args.sampling,
            stride=args.stride,
            num_waypoints=args.num_waypoints,
            mask_padding=args.mask_padding,
        ),
        use_videos=args.video,
        history_stride=args.history_stride,
    )


def prepare(args: argparse.Namespace) -> Conversion:
    recording = Recording(options_from_args(args))
    report: list[str] = []
    return Conversion(
        features=recording.features(),
        episodes=recording.episodes(report),
        fps=int(recording.source.meta.fps),
        total=recording.source.num_episodes,
        robot_type=recording.source.meta.robot_type,
        notes=report,
    )


register_source(
    "lerobot",
    "a LeRobot dataset you recorded (lerobot-record, lerobot-a0-deploy): labels from the joint state, "
    "the arm's kinematics and the camera calibration",
    add_arguments,
    prepare,
)
