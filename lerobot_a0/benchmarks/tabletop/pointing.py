"""`lerobot-a0-pointing`: still a0_tabletop scenes labelled from the simulator, for pretraining.

A0's first stage teaches the model to point (PixMo one-point samples, mask [1, 0, 0, 0, 0])
before it learns trajectories. This is that stage for the benchmark: random scenes of every task
(seeds the demonstrations do not use), each the first frame of an episode, labelled with the
simulator's ground truth and written in the A0 data contract as one-frame episodes:

* ``--labels contact``: "point to the red block" / "the blue button" / "the handle of the green
  drawer" ..., the contact point only (mask [1, 0, 0, 0, 0]), as the paper's pointing stage;
* ``--labels waypoints``: the task's own instruction with all T ground-truth waypoints (the
  scripted expert's: the contact point and the object's path), an affordance label per scene.

A still scene is exactly what A0 plans from at the start of an episode, where nothing has moved
and only the words say which object is meant.

``--randomize-arm`` draws each fresh scene's arm colours, link thickness and a pose near home from
the scene's seed (`lerobot_a0.sim.arm_appearance`; ``--arm-pose-std`` rad per joint, 0: home), so
that a model trained on one arm learns to look past it; each scene's draw is kept in the dataset
(`lerobot_a0.data.writer.load_metadata`: ``[source_id]["arm"]``). Instructions come from the
training wordings (`lerobot_a0.sim.wordings`); the held-out ones never appear here.

``--replan-scenes N`` adds N wipe_board scenes per robot of the state a first sweep that fell
short leaves (the eraser released on the board, some marks wiped and no longer drawn, the arm
backed off), labelled with the strokes over the marks that remain: what A0 sees when its action
queue runs dry and it plans again. The short sweep is the scripted expert's with its strokes
shrunk towards their centre and jittered, the error a small model makes.

    lerobot-a0-pointing --output data/pointing --tasks all --robot panda --scenes 500 --seed-start 100000
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from lerobot_a0.camera import inside_image, pixels_to_uv
from lerobot_a0.data.contract import (
    CAMERA_EXTRINSICS,
    CAMERA_INTRINSICS,
    DEFAULT_NUM_WAYPOINTS,
    ENV_CAMERA_EXTRINSICS,
    ENV_CAMERA_INTRINSICS,
    ENV_PIXELS,
    WAYPOINTS,
    WAYPOINTS_MASK,
    image_key,
    previous_frames,
    record_original_image_size,
    waypoint_features,
)
from lerobot_a0.data.frames import shrink_frame, stored_frame_size
from lerobot_a0.data.repair import DatasetRepairError
from lerobot_a0.data.writer import Episode, WaypointDatasetWriter
from lerobot_a0.robots import available_robots
from lerobot_a0.sim.arm_appearance import DEFAULT_POSE_STD, apply_arm_appearance
from lerobot_a0.sim.config import CAMERA
from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.experts import ScriptedExpert, ground_truth_world_waypoints
from lerobot_a0.sim.tasks import available_tasks, resolve_tasks

logger = logging.getLogger(__name__)

LABEL_KINDS = ("contact", "waypoints")
# Seeds of pointing scenes start far from the demonstrations' (0...) and evaluation's (1000...).
DEFAULT_SEED_START = 100_000
ARM_STREAM = 7  # the arm's draws: a stream of their own beside the scene's seed and task
REPLAN_TASK = "wipe_board"  # the task whose partial progress a replan continues
REPLAN_SEED_OFFSET = 100_000  # replan scenes' seeds: seed_start + this + k
SHORT_SWEEP_SHRINK = (0.3, 0.9)  # the first sweep's strokes, scaled about their centre by this much
SHORT_SWEEP_JITTER_PX = 4.0  # and jittered (std, pixels of the rendered frame)

POINTING_PHRASINGS = {
    "place_object": ("point to the {name}", "where is the {name}?", "the {name}"),
    "open_drawer": (
        "point to the handle of the {name}",
        "where is the {name}'s handle?",
        "the {name} handle",
    ),
    "press_button": ("point to the {name}", "where is the {name}?", "the {name}"),
    "wipe_board": ("point to the {name}", "where is the {name}?", "the {name}"),
}


def pointing_instruction(task: str, target_name: str, rng: np.random.Generator) -> str:
    """A pointing query for the named object, e.g. "point to the red block"."""
    return str(rng.choice(POINTING_PHRASINGS[task])).format(name=target_name)


def scene_label(
    env, labels: str, num_waypoints: int, rng: np.random.Generator
) -> tuple[str, np.ndarray, np.ndarray]:
    """(instruction, waypoints (T, 2), mask (T,)) of the env's current (freshly reset) scene."""
    env = env.unwrapped
    height, width = env.image_size
    pixels = env.project_points(ground_truth_world_waypoints(env, num_waypoints))
    inside = inside_image(pixels, width, height)
    if not inside[0]:
        raise ValueError(
            f"the contact point {pixels[0].round(1).tolist()} is outside the {width}x{height} image"
        )
    waypoints = pixels_to_uv(pixels, width, height, clip=True, dtype=np.float32)
    if labels == "contact":
        mask = np.zeros(num_waypoints, dtype=np.float32)
        mask[0] = 1.0
        waypoints[1:] = waypoints[0]  # the contract pads with the last supervised point
        return pointing_instruction(env.task, env.task_oracle().target_name, rng), waypoints, mask
    return env.task_description, waypoints, inside.astype(np.float32)


def replan_scene(env, expert: ScriptedExpert, seed: int) -> dict | None:
    """Play a short first sweep on ``seed`` and return the observation it leaves, or None when that
    sweep could not be planned or already wiped the board (an episode would have ended there)."""
    env = env.unwrapped
    rng = np.random.default_rng(seed)
    height, width = env.image_size
    ground_truth = expert.waypoints

    def short_sweep() -> np.ndarray:
        waypoints = ground_truth().copy()
        center = waypoints[1:].mean(axis=0)
        strokes = center + rng.uniform(*SHORT_SWEEP_SHRINK) * (waypoints[1:] - center)
        strokes += rng.normal(0.0, SHORT_SWEEP_JITTER_PX, size=strokes.shape) / [width, height]
        waypoints[1:] = np.clip(strokes, 0.0, 1.0)
        return waypoints

    expert.waypoints = short_sweep
    try:
        rollout = expert.rollout(seed)
    finally:
        expert.waypoints = ground_truth
    if rollout.failure is not None or rollout.success:
        return None
    return env.observe()


def _scene_frame(observation: dict, waypoints: np.ndarray, mask: np.ndarray, frame_size: int | None) -> dict:
    return {
        image_key(CAMERA): shrink_frame(observation[ENV_PIXELS][CAMERA], frame_size),
        WAYPOINTS: waypoints,
        WAYPOINTS_MASK: mask,
        CAMERA_INTRINSICS: observation[ENV_CAMERA_INTRINSICS].astype(np.float32),
        CAMERA_EXTRINSICS: observation[ENV_CAMERA_EXTRINSICS].astype(np.float32),
    }


def scene_features(
    image_size: tuple[int, int], frame_size: int | None, num_waypoints: int, history_stride: int | None = None
) -> dict:
    height, width = image_size
    features = waypoint_features(
        {CAMERA: stored_frame_size(height, width, frame_size)},
        num_waypoints,
        camera_calibration=True,
        history_stride=history_stride,
    )
    return record_original_image_size(features, width, height)


def write_pointing_dataset(
    output: str | Path,
    tasks: list[str],
    robot: str = "panda",
    scenes: int = 500,
    *,
    labels: str = "contact",
    seed_start: int = DEFAULT_SEED_START,
    repo_id: str | None = None,
    image_size: tuple[int, int] = (224, 224),
    frame_size: int | None = None,
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS,
    history_stride: int | None = None,
    replan_scenes: int = 0,
    arm_pose_std: float | None = None,
    resume: bool = False,
    progress: bool = True,
):
    """Write ``scenes`` labelled still scenes per task (and ``replan_scenes`` wipe_board scenes
    after a short first sweep, see the module's docstring); returns the writer's `WriteSummary`.

    ``frame_size`` stores frames shrunk to fit that model input size (see `lerobot_a0.data.frames`);
    waypoints stay normalised to the ``image_size`` frame the env renders. ``history_stride`` stores
    the previous frame beside each scene (the scene itself: nothing has moved yet). ``arm_pose_std``
    (rad; None: off) randomises each fresh scene's arm, see the module's docstring.
    """
    if labels not in LABEL_KINDS:
        raise ValueError(f"labels must be one of {LABEL_KINDS}, got {labels!r}.")
    replans = replan_scenes if REPLAN_TASK in tasks else 0
    if replans and labels != "waypoints":
        raise ValueError(
            "replan scenes are labelled with the strokes over the remaining marks: use labels='waypoints' "
            "(--labels waypoints) or replan_scenes=0."
        )
    features = scene_features(image_size, frame_size, num_waypoints, history_stride)
    repo_id = repo_id or f"lerobot_a0/a0_tabletop_pointing_{labels}"
    bar = tqdm(
        total=scenes * len(tasks) + replans,
        desc=f"pointing scenes {Path(output).name}",
        unit="scene",
        disable=not progress,
    )
    with WaypointDatasetWriter(output, repo_id, 10, features, resume=resume, robot_type=robot) as writer:
        for task in tasks:
            env = A0TabletopEnv(
                task=task, robot=robot, observation_height=image_size[0], observation_width=image_size[1]
            )
            try:
                seeds = range(seed_start, seed_start + scenes)
                for seed, source_id in writer.pending(
                    seeds, f"{task}-{robot}-{labels}-seed{{seed:07d}}", bar
                ):
                    observation, metadata = fresh_scene(env, seed, arm_pose_std)
                    _write_scene(
                        writer,
                        env,
                        observation,
                        source_id,
                        labels,
                        num_waypoints,
                        seed,
                        frame_size,
                        history_stride,
                        metadata,
                    )
                if task == REPLAN_TASK and replans:
                    _write_replan_scenes(
                        writer,
                        env,
                        replans,
                        seed_start + REPLAN_SEED_OFFSET,
                        num_waypoints,
                        frame_size,
                        history_stride,
                        bar,
                    )
            finally:
                env.close()
    bar.close()
    return writer.summary


def fresh_scene(env, seed: int, arm_pose_std: float | None) -> tuple[dict, dict | None]:
    """The first observation of ``seed``, with the arm randomised where ``arm_pose_std`` is set
    (its own stream per scene and task), and the metadata that records the draw."""
    observation, _ = env.reset(seed=seed)
    if arm_pose_std is None:
        return observation, None
    task_index = available_tasks().index(env.unwrapped.task)
    appearance = apply_arm_appearance(
        env, np.random.default_rng([seed, ARM_STREAM, task_index]), arm_pose_std
    )
    return env.observe(), {"arm": appearance.record()}


def _write_scene(
    writer,
    env,
    observation,
    source_id,
    labels,
    num_waypoints,
    seed,
    frame_size,
    history_stride,
    metadata=None,
):
    instruction, waypoints, mask = scene_label(env, labels, num_waypoints, np.random.default_rng(seed))
    frames = [_scene_frame(observation, waypoints, mask, frame_size)]
    if history_stride is not None:
        frames = previous_frames(frames, history_stride, [CAMERA])
    writer.add_episode(Episode(source_id, instruction, frames, metadata))


def _write_replan_scenes(writer, env, count, first_seed, num_waypoints, frame_size, history_stride, bar):
    """``count`` replan scenes; seeds whose short sweep wiped the board (or could not be planned)
    are skipped and the next seeds taken, up to 3 x ``count`` tries."""
    expert = ScriptedExpert(env)
    written = sum(writer.has_episode(_replan_id(env, first_seed + k)) for k in range(3 * count))
    for seed in range(first_seed, first_seed + 3 * count):
        if written >= count:
            break
        source_id = _replan_id(env, seed)
        if writer.has_episode(source_id):
            continue
        observation = replan_scene(env, expert, seed)
        if observation is None:
            continue
        _write_scene(
            writer, env, observation, source_id, "waypoints", num_waypoints, seed, frame_size, history_stride
        )
        written += 1
        bar.update(1)
    if written < count:
        logger.warning("replan scenes: %d of %d written (the short sweeps wiped the rest)", written, count)


def _replan_id(env, seed: int) -> str:
    return f"{env.task}-{env.robot}-replan-seed{seed:07d}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="lerobot-a0-pointing",
        description="Write still a0_tabletop scenes labelled from the simulator (pointing pretraining set).",
    )
    parser.add_argument("--output", required=True, help="dataset folder (must not exist unless --resume)")
    parser.add_argument("--tasks", nargs="+", default=["all"], help=f"'all' or any of {available_tasks()}")
    parser.add_argument("--robot", default="panda", choices=available_robots())
    parser.add_argument("--scenes", type=int, default=500, help="scenes (seeds) per task")
    parser.add_argument("--labels", default="contact", choices=LABEL_KINDS)
    parser.add_argument("--seed-start", type=int, default=DEFAULT_SEED_START)
    parser.add_argument("--repo-id", default=None)
    parser.add_argument("--image-size", type=int, nargs=2, default=[224, 224], metavar=("HEIGHT", "WIDTH"))
    parser.add_argument(
        "--frame-size",
        type=int,
        default=None,
        help="store frames shrunk to this model input size (e.g. 64 for a0_tiny); faster training",
    )
    parser.add_argument(
        "--history-stride",
        type=int,
        default=None,
        help="store the previous frame beside each scene (for --policy.previous_frame_source=stored)",
    )
    parser.add_argument(
        "--replan-scenes",
        type=int,
        default=0,
        help="wipe_board scenes after a short first sweep (needs --labels waypoints); see above",
    )
    parser.add_argument(
        "--randomize-arm",
        action="store_true",
        help="draw each scene's arm colours, link thickness and a pose near home (see above)",
    )
    parser.add_argument(
        "--arm-pose-std",
        type=float,
        default=DEFAULT_POSE_STD,
        help=f"with --randomize-arm: rad per joint around home (default {DEFAULT_POSE_STD}; 0: home)",
    )
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        tasks = resolve_tasks(args.tasks)
    except ValueError as err:
        parser.error(str(err))
    if args.scenes < 1:
        parser.error("--scenes must be >= 1.")
    if args.replan_scenes < 0:
        parser.error("--replan-scenes must be >= 0.")
    if args.arm_pose_std < 0:
        parser.error("--arm-pose-std must be >= 0.")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    start = time.perf_counter()
    try:
        summary = write_pointing_dataset(
            args.output,
            tasks,
            args.robot,
            args.scenes,
            labels=args.labels,
            seed_start=args.seed_start,
            repo_id=args.repo_id,
            image_size=tuple(args.image_size),
            frame_size=args.frame_size,
            history_stride=args.history_stride,
            replan_scenes=args.replan_scenes,
            arm_pose_std=args.arm_pose_std if args.randomize_arm else None,
            resume=args.resume,
            progress=not args.no_progress,
        )
    except (FileExistsError, DatasetRepairError) as err:  # a folder that cannot be resumed
        print(f"lerobot-a0-pointing: {err}", file=sys.stderr)
        return 1
    print(f"{args.output}: {summary} ({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
