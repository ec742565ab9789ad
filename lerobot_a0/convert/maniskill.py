"""`lerobot-a0-convert maniskill`: ManiSkill3 demonstrations -> waypoints from the object's pose.

Reads ``trajectory.{obs_mode}.{control_mode}.{sim_backend}.h5`` and the JSON next to it (ManiSkill's
format: groups ``traj_<episode_id>`` with ``actions`` [T, A], ``env_states`` {actors, articulations}
[T+1, ...], ``success`` [T], ``obs`` [T+1, ...]; the JSON's ``env_info`` and ``episodes``). The
manipulated object's position (``env_states/actors/<--actor>``: position, wxyz quaternion, velocities)
is projected through a pinhole camera given by the user (``--camera-json`` or ``--intrinsics`` and
``--extrinsics``) or stored with the frames (``--camera-from-obs``: ``obs/sensor_param/<sensor>``).
The projected track gives every frame the paper's 5 waypoints; frames come from the trajectory's
stored RGB observations (``obs/sensor_data/<sensor>/rgb``, i.e. demos replayed with ``-o rgb``) or
from its rendered video (``--videos``: ``<episode_id>.mp4``, one frame per env state).

Frames whose waypoints leave the image or lie behind the camera are skipped and counted.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..camera import is_pinhole, is_rigid, opengl_to_opencv, pinhole_intrinsics, pixels_to_uv, project
from ..data.contract import (
    CAMERA_EXTRINSICS,
    CAMERA_INTRINSICS,
    DEFAULT_NUM_WAYPOINTS,
    WAYPOINTS,
    WAYPOINTS_MASK,
    image_key,
    record_original_image_size,
    waypoint_features,
)
from ..data.writer import Episode, EpisodeError
from ._common import (
    SkipTally,
    add_frame_arguments,
    add_track_arguments,
    failed_episode,
    outside_unit_square,
    waypoint_indices,
)
from ._images import resize_image
from ._video import VideoReader
from .registry import Conversion, register_source

# Instructions for the paper's five ManiSkill-5k tasks (ManiSkill tasks carry no language).
DEFAULT_INSTRUCTIONS = {
    "PegInsertionSide-v1": "insert the peg into the hole on the side",
    "PlugCharger-v1": "plug the charger into the receptacle",
    "PullCubeTool-v1": "pull the cube closer with the tool",
    "PushCube-v1": "push the cube to the goal",
    "StackCube-v1": "stack the red cube on the green cube",
}
RENDER_AGAIN = "render it again"  # what to do about a damaged --videos file
REPLAY_HINT = (
    "replay the demos with their frames first, on a machine where ManiSkill renders: python -m "
    "mani_skill.trajectory.replay_trajectory --traj-path {path} --save-traj --obs-mode rgb (or render "
    "videos with --save-video and pass them with --videos)"
)


# ------------------------------------------------------------------------------------------ camera
def _intrinsics(values) -> np.ndarray:
    matrix = np.asarray(values, dtype=np.float64)
    if matrix.shape == (4,):
        matrix = pinhole_intrinsics(*matrix)
    matrix = matrix.reshape(-1, 3, 3) if matrix.size % 9 == 0 and matrix.size else matrix
    if matrix.ndim != 3 or not is_pinhole(matrix):
        raise ValueError(
            "camera intrinsics must be fx fy cx cy or a 3x3 matrix [[fx,0,cx],[0,fy,cy],[0,0,1]] with fx, "
            f"fy > 0; got {np.asarray(values).tolist()}."
        )
    return matrix


def _camera_to_world(values, convention: str) -> np.ndarray:
    matrix = np.asarray(values, dtype=np.float64)
    matrix = matrix.reshape(-1, 4, 4) if matrix.size % 16 == 0 and matrix.size else matrix
    if matrix.ndim != 3 or not is_rigid(matrix):
        raise ValueError(
            "camera extrinsics must be a rigid 4x4 camera-to-world matrix [[R, t], [0, 0, 0, 1]] (16 "
            f"row-major values); got {np.asarray(values).tolist()}."
        )
    return opengl_to_opencv(matrix) if convention == "opengl" else matrix


@dataclass
class Camera:
    """Pinhole camera, OpenCV axes: intrinsics (N or 1, 3, 3), camera-to-world (N or 1, 4, 4)."""

    intrinsics: np.ndarray
    camera_to_world: np.ndarray

    def at(self, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """Per-step (K, T) for ``steps`` steps (a fixed camera is repeated)."""
        intrinsics, camera_to_world = self.intrinsics, self.camera_to_world
        if len(intrinsics) not in (1, steps) or len(camera_to_world) not in (1, steps):
            raise EpisodeError(
                f"the camera has {len(intrinsics)} intrinsics and {len(camera_to_world)} poses for {steps} "
                "steps"
            )
        return np.broadcast_to(intrinsics, (steps, 3, 3)), np.broadcast_to(camera_to_world, (steps, 4, 4))


def camera_from_json(path: Path) -> Camera:
    try:
        spec = json.loads(path.read_text())
        intrinsics = spec["intrinsics"]
        if isinstance(intrinsics, dict):
            intrinsics = [intrinsics[k] for k in ("fx", "fy", "cx", "cy")]
        return Camera(
            _intrinsics(intrinsics), _camera_to_world(spec["extrinsics"], spec.get("convention", "opencv"))
        )
    except FileNotFoundError as err:
        raise FileNotFoundError(f"camera file {path} not found") from err
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(
            f"camera file {path} must be JSON with 'intrinsics' (3x3, or fx fy cx cy) and 'extrinsics' (4x4 "
            f"camera-to-world), optionally 'convention': 'opencv' | 'opengl'; reading it failed ({err!r})."
        ) from err


def camera_from_obs(group, sensor: str) -> Camera:
    params = group[f"obs/sensor_param/{sensor}"]
    intrinsics = _intrinsics(params["intrinsic_cv"][:])
    if "extrinsic_cv" in params:  # world -> camera, OpenCV axes, (N, 3, 4)
        world_to_camera = np.zeros((len(params["extrinsic_cv"]), 4, 4))
        world_to_camera[:, :3] = params["extrinsic_cv"][:]
        world_to_camera[:, 3, 3] = 1.0
        return Camera(intrinsics, np.linalg.inv(world_to_camera))
    return Camera(intrinsics, _camera_to_world(params["cam2world_gl"][:], "opengl"))


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (w, x, y, z), SAPIEN's order -> (N, 3, 3) rotations (scipy normalises them)."""
    return Rotation.from_quat(q, scalar_first=True).as_matrix()


# ------------------------------------------------------------------------------------------- labels
def object_track(actor_states: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """World position of the point ``offset`` (in the actor's frame) at every step, (N, 3)."""
    positions, quaternions = actor_states[:, :3], actor_states[:, 3:7]
    return positions + np.einsum("nij,j->ni", quaternion_to_matrix(quaternions), offset)


def frame_labels(pixels, depth, width, height, args) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Waypoints (N, T, 2) of every step, and per step whether a waypoint is behind the camera or off
    the image."""
    indices = waypoint_indices(
        len(pixels),
        np.arange(len(pixels)),
        stride=args.stride,
        sampling=args.sampling,
        last_at_track_end=args.last_at_track_end,
    )
    behind_point = ~(depth > 1e-6)
    with np.errstate(invalid="ignore"):
        waypoints = pixels_to_uv(
            np.where(behind_point[:, None], 0.0, pixels), width, height, dtype=np.float32
        )[indices]
    behind = behind_point[indices].any(axis=1)
    outside = outside_unit_square(waypoints) & ~behind
    return waypoints, behind, outside


# ------------------------------------------------------------------------------------------- frames
class StoredFrames:
    """RGB observations stored in the trajectory: ``obs/sensor_data/<sensor>/rgb`` (T+1, H, W, 3)."""

    def __init__(self, dataset, traj: str):
        self.dataset, self.traj = dataset, traj

    def __len__(self) -> int:
        return len(self.dataset)

    def read(self, steps: np.ndarray) -> Iterator[np.ndarray]:
        for step in steps:
            try:
                yield np.ascontiguousarray(np.asarray(self.dataset[step])[..., :3])
            except OSError as err:
                raise EpisodeError(
                    f"{self.traj} frame {step} cannot be read ({err}): the h5 file is damaged"
                ) from err


# ----------------------------------------------------------------------------------------- episodes
@dataclass
class Source:
    h5_path: Path
    env_id: str
    episodes: list[dict]
    sensor: str | None  # camera under obs/sensor_data, or None when frames come from videos
    frame_size: tuple[int, int]  # (height, width) of the frames
    camera: Camera | None  # None: read from obs/sensor_param per trajectory
    videos: Path | None = None


def _episode(h5, meta: dict, source: Source, args, skips: SkipTally) -> Episode:
    traj = f"traj_{meta['episode_id']}"
    source_id = f"maniskill/{source.env_id}/{source.h5_path.stem}/{traj}"
    instruction = args.instruction or DEFAULT_INSTRUCTIONS[source.env_id]
    camera_key = image_key(args.camera)

    def frames() -> Iterator[dict]:
        if traj not in h5:
            raise EpisodeError(
                f"{traj} is listed in {source.h5_path.with_suffix('.json').name} but missing from "
                f"{source.h5_path.name} (the file may be truncated)"
            )
        group = h5[traj]
        needed = [f"env_states/actors/{args.actor}"]
        needed += [] if source.videos else [f"obs/sensor_data/{source.sensor}/rgb"]
        needed += [] if source.camera else [f"obs/sensor_param/{source.sensor}"]
        for key in needed:
            if key not in group:
                raise EpisodeError(f"{traj} has no {key}")
        try:
            states = group[needed[0]][:]
            camera = source.camera or camera_from_obs(group, source.sensor)
            if source.videos:
                # Frames rendered to <episode_id>.mp4 by ManiSkill's --save-video.
                frames_of = VideoReader(source.videos / f"{meta['episode_id']}.mp4", remedy=RENDER_AGAIN)
            else:
                frames_of = StoredFrames(group[needed[1]], traj)
        except (KeyError, OSError) as err:
            raise EpisodeError(f"{traj} cannot be read ({err}): the h5 file is damaged") from err
        if len(frames_of) != len(states):
            raise EpisodeError(
                f"{traj} has {len(frames_of)} frames but {len(states)} env states; they must align"
            )
        bad = np.flatnonzero(~np.isfinite(states[:, :7]).all(axis=1))
        if len(bad):
            raise EpisodeError(
                f"{traj}: the pose of actor '{args.actor}' is NaN at step(s) {bad[:10].tolist()}"
            )
        intrinsics, camera_to_world = camera.at(len(states))
        pixels, depth = project(
            object_track(states, np.asarray(args.point_offset, dtype=np.float64)), intrinsics, camera_to_world
        )
        height, width = source.frame_size
        waypoints, behind, outside = frame_labels(pixels, depth, width, height, args)
        keep = ~(behind | outside)
        if not keep.any():
            raise EpisodeError(
                f"{traj}: the projected object leaves the {width}x{height} image or lies behind the camera "
                f"in every frame (first pixel {pixels[0].round(1).tolist()}); check the camera"
            )
        scale = np.diag([1.0, 1.0, 1.0])
        if args.resize:  # intrinsics of the stretched frames
            scale = np.diag([args.resize[1] / width, args.resize[0] / height, 1.0])
        mask = np.ones(DEFAULT_NUM_WAYPOINTS, dtype=np.float32)
        try:
            for step, image in zip(np.flatnonzero(keep), frames_of.read(np.flatnonzero(keep)), strict=True):
                if image.shape[:2] != (height, width):
                    raise EpisodeError(
                        f"{traj} frame {step} is {image.shape[1]}x{image.shape[0]}, not {width}x{height} "
                        "like the first trajectory's frames"
                    )
                if args.resize:
                    image = resize_image(image, *args.resize)
                yield {
                    camera_key: image,
                    WAYPOINTS: waypoints[step],
                    WAYPOINTS_MASK: mask,
                    CAMERA_INTRINSICS: (scale @ intrinsics[step]).reshape(9).astype(np.float32),
                    CAMERA_EXTRINSICS: camera_to_world[step].reshape(16).astype(np.float32),
                }
        finally:
            if isinstance(frames_of, VideoReader):
                frames_of.close()
        skips.add("frames", "a waypoint lies behind the camera", int(behind.sum()))
        skips.add("frames", "a waypoint leaves the image", int(outside.sum()))

    return Episode(source_id=source_id, task=instruction, frames=frames())


def _successful(meta: dict, h5) -> bool | None:
    if "success" in meta:
        return bool(meta["success"])
    if isinstance(meta.get("info"), dict) and "success" in meta["info"]:
        return bool(meta["info"]["success"])
    traj = f"traj_{meta['episode_id']}"
    if traj in h5 and "success" in h5[traj] and len(h5[traj]["success"]):
        return bool(h5[traj]["success"][-1])
    return None


def _episodes(source: Source, args, skips: SkipTally) -> Iterator[Episode]:
    import h5py

    with h5py.File(source.h5_path, "r") as h5:
        for number, meta in enumerate(source.episodes):
            try:
                if not args.include_failed and _successful(meta, h5) is False:
                    skips.add("trajectories", "not successful (pass --include-failed to keep them)")
                    continue
                episode = _episode(h5, meta, source, args, skips)
            except (KeyError, TypeError, AttributeError) as err:
                episode = failed_episode(
                    f"maniskill/{source.env_id}/{source.h5_path.stem}/episodes[{number}]",
                    EpisodeError(f"episodes[{number}] of the JSON is malformed ({err!r})"),
                )
            yield episode


# ------------------------------------------------------------------------------------- inspection
def _open_source(args) -> Source:
    import h5py

    path: Path = args.trajectory
    if not path.is_file():
        raise FileNotFoundError(f"ManiSkill trajectory {path} not found.")
    json_path = args.metadata or path.with_suffix(".json")
    if not json_path.is_file():
        raise FileNotFoundError(
            f"{json_path} not found: ManiSkill writes a JSON (env_info, episodes) next to every trajectory "
            ".h5; pass it with --metadata if it lives elsewhere."
        )
    try:
        metadata = json.loads(json_path.read_text())
        env_id, episodes = metadata["env_info"]["env_id"], list(metadata["episodes"])
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(
            f"{json_path} is not ManiSkill trajectory metadata with env_info.env_id and episodes ({err!r}); "
            "it may be truncated: download or record it again."
        ) from err
    if not args.instruction and env_id not in DEFAULT_INSTRUCTIONS:
        raise ValueError(
            f"No default instruction for ManiSkill task {env_id!r} (known: {sorted(DEFAULT_INSTRUCTIONS)}); "
            "pass --instruction."
        )
    try:
        h5 = h5py.File(path, "r")
    except OSError as err:
        raise ValueError(
            f"{path} cannot be read as HDF5 ({err}). The file is corrupt or truncated: download or record it "
            "again."
        ) from err
    with h5:
        first = next(
            (h5[f"traj_{e['episode_id']}"] for e in episodes if f"traj_{e.get('episode_id')}" in h5), None
        )
        if first is None:
            raise ValueError(f"{path} holds none of the {len(episodes)} trajectories its JSON lists.")
        actors = list(first["env_states/actors"]) if "env_states/actors" in first else []
        if args.actor not in actors:
            raise ValueError(
                f"Actor {args.actor!r} is not in {first.name}/env_states/actors of {path.name}; its actors "
                f"are {actors}. Pass the manipulated object with --actor."
            )
        if args.videos:
            return Source(
                path,
                env_id,
                episodes,
                None,
                _video_frame_size(args, episodes),
                _user_camera(args),
                args.videos,
            )
        sensors = [s for s in first.get("obs/sensor_data", []) if "rgb" in first[f"obs/sensor_data/{s}"]]
        if not sensors:
            raise ValueError(
                f"{path.name} stores no RGB frames (no obs/sensor_data/<camera>/rgb in {first.name}); "
                + REPLAY_HINT.format(path=path)
            )
        sensor = args.sensor or (sensors[0] if len(sensors) == 1 else None)
        if sensor not in sensors:
            raise ValueError(
                f"Pick the frames' camera with --sensor: {path.name} has RGB frames from {sensors}."
            )
        frame_size = tuple(first[f"obs/sensor_data/{sensor}/rgb"].shape[1:3])
        if args.camera_from_obs and f"obs/sensor_param/{sensor}" not in first:
            raise ValueError(
                f"{path.name} has no obs/sensor_param/{sensor}: give the camera with --camera-json or "
                "--intrinsics and --extrinsics."
            )
    return Source(path, env_id, episodes, sensor, frame_size, _user_camera(args))


def _video_frame_size(args, episodes: list[dict]) -> tuple[int, int]:
    """(height, width) of the first trajectory video in --videos."""
    if not args.videos.is_dir():
        raise FileNotFoundError(f"Video folder {args.videos} not found.")
    if args.camera_from_obs:
        raise ValueError(
            "--camera-from-obs describes the stored sensor frames, not rendered videos: give the render "
            "camera with --camera-json or --intrinsics and --extrinsics."
        )
    for entry in episodes:
        try:
            with VideoReader(args.videos / f"{entry['episode_id']}.mp4", remedy=RENDER_AGAIN) as reader:
                width, height = reader.original_size
            return height, width
        except (EpisodeError, KeyError):
            continue
    raise ValueError(f"No readable <episode_id>.mp4 in {args.videos} for the trajectories the JSON lists.")


def _user_camera(args) -> Camera | None:
    if args.camera_from_obs:
        return None
    if args.camera_json:
        return camera_from_json(args.camera_json)
    if args.intrinsics is None or args.extrinsics is None:
        raise ValueError(
            "Give the camera that took the frames: --camera-json FILE, or --intrinsics FX FY CX CY with "
            "--extrinsics (16 row-major values of the 4x4 camera-to-world), or --camera-from-obs."
        )
    return Camera(_intrinsics(args.intrinsics), _camera_to_world(args.extrinsics, args.extrinsics_convention))


# -------------------------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--trajectory",
        type=Path,
        required=True,
        help="trajectory.<obs>.<control>.<backend>.h5 with RGB frames",
    )
    parser.add_argument(
        "--metadata", type=Path, default=None, help="its JSON (default: the .h5 path with .json)"
    )
    parser.add_argument(
        "--actor", required=True, help="the manipulated object's name in env_states/actors (e.g. cube)"
    )
    parser.add_argument(
        "--point-offset",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="project this point of the object (metres, in the object's frame) instead of its origin",
    )
    parser.add_argument(
        "--sensor",
        default=None,
        help="camera under obs/sensor_data whose frames to use (default: the only one)",
    )
    parser.add_argument(
        "--videos",
        type=Path,
        default=None,
        help="take frames from rendered videos <videos>/<episode_id>.mp4 (replay with --save-video) "
        "instead of stored RGB observations; the camera must then be given",
    )
    parser.add_argument(
        "--instruction",
        default=None,
        help=f"instruction of every episode (default: one per known task: {sorted(DEFAULT_INSTRUCTIONS)})",
    )
    parser.add_argument(
        "--include-failed", action="store_true", help="keep trajectories that did not succeed"
    )
    camera = parser.add_argument_group("camera (one of)")
    camera.add_argument(
        "--camera-json",
        type=Path,
        default=None,
        help="JSON with 'intrinsics' (3x3 or fx fy cx cy), 'extrinsics' (4x4 camera-to-world), "
        "optional 'convention' ('opencv' default, or 'opengl')",
    )
    camera.add_argument("--intrinsics", type=float, nargs=4, default=None, metavar=("FX", "FY", "CX", "CY"))
    camera.add_argument(
        "--extrinsics",
        type=float,
        nargs=16,
        default=None,
        metavar="T",
        help="16 row-major values of the 4x4 camera-to-world matrix",
    )
    camera.add_argument(
        "--extrinsics-convention",
        choices=("opencv", "opengl"),
        default="opencv",
        help="camera axes of --extrinsics: OpenCV (x right, y down, z forward; default) or OpenGL",
    )
    camera.add_argument(
        "--camera-from-obs",
        action="store_true",
        help="use the per-step obs/sensor_param/<sensor> the trajectory stores with its frames",
    )
    add_frame_arguments(parser, default_fps=20)
    add_track_arguments(parser)


def prepare(args: argparse.Namespace) -> Conversion:
    """The episodes to write (one per ManiSkill trajectory) and their features."""
    source = _open_source(args)
    height, width = tuple(args.resize) if args.resize else source.frame_size
    features = waypoint_features(
        {args.camera: (height, width)}, use_videos=args.video, camera_calibration=True
    )
    if args.resize:  # errors in pixels of the original frames (lerobot-a0-eval reads it)
        record_original_image_size(features, width=source.frame_size[1], height=source.frame_size[0])
    skips = SkipTally()
    return Conversion(
        features=features,
        episodes=_episodes(source, args, skips),
        fps=args.fps,
        total=len(source.episodes),
        notes=skips,
    )


register_source(
    "maniskill",
    "ManiSkill3 demos (h5 + json): waypoints from the object's pose through a camera",
    add_arguments,
    prepare,
)
