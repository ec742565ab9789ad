"""How close `lerobot-a0-convert lerobot` comes to the truth: labels from joint states against the
simulator's own labels of the same frames.

    python benchmarks/bench_recording_labels.py [--episodes 20] [--seed-start 5000]

For each arm, records a0_tabletop expert episodes with `lerobot-a0-record` (labels from the
simulator: the tracked point on the manipulated part), copies them as `lerobot-record` would have
written them (frames, joint state named like this package's robot types, action, task; no labels,
no object poses, no calibration), writes the env camera's calibration JSON, converts the copy
with ``lerobot-a0-convert lerobot`` and compares frame by frame, per task:

* contact: the first frame's contact point, converted vs simulator, in pixels of the 224 px frame
  (share of episodes within 3 px, mean, max);
* post-contact: the mean distance over the waypoints both label as supervised.

The defaults are measured beside variants (no grasp depth; the post-contact waypoints every 5
frames, as the paper samples them, or evenly spaced along the path instead of at its corners).
Writes benchmarks/results/recording_labels.json.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "recording_labels.json"
CAMERA = "front"
WITHIN_PX = 3.0
# Post-contact errors count the points still ahead: the repeats of the last one are left out here.
BASE = {"mask_padding": True}
VARIANTS = {
    "default": {},
    "grasp_depth_0": {"grasp_depth": 0.0},
    "stride_sampling": {"sampling": "stride"},
    "even_sampling": {"sampling": "even"},
}


def _labelled_rows(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("local/labelled", root=root)
    table = dataset.hf_dataset.with_format("numpy")
    episode_index = np.asarray(table["episode_index"])
    for index in range(dataset.meta.total_episodes):
        yield table[np.flatnonzero(episode_index == index)]


def compare(labelled: Path, plain: Path, calibration: Path, robot: str, settings) -> dict:
    """Contact and post-contact errors (px) of the converted labels against the simulator's."""
    from lerobot_a0.convert.recordings import Recording, RecordingOptions
    from lerobot_a0.data.contract import WAYPOINTS, WAYPOINTS_MASK

    recording = Recording(RecordingOptions(plain, robot, CAMERA, calibration, contact=settings))
    scale = np.array(recording.image_size)
    contact, post, rules = [], [], []
    for index, truth in enumerate(_labelled_rows(labelled)):
        labels, _ = recording.labels(recording.source.rows(index, recording.columns))
        contact.append(float(np.linalg.norm((labels.waypoints[0, 0] - truth[WAYPOINTS][0, 0]) * scale)))
        both = (labels.mask[:, 1:] > 0) & (np.asarray(truth[WAYPOINTS_MASK])[:, 1:] > 0)
        error = np.linalg.norm((labels.waypoints[:, 1:] - truth[WAYPOINTS][:, 1:]) * scale, axis=-1)
        post.extend(error[both].tolist())
        rules.append(labels.contact.rule)
    return {
        "episodes": len(contact),
        "contact_within_3px": float(np.mean(np.array(contact) <= WITHIN_PX)),
        "contact_error_px_mean": round(float(np.mean(contact)), 3),
        "contact_error_px_max": round(float(np.max(contact)), 3),
        "post_contact_error_px_mean": round(float(np.mean(post)), 3) if post else None,
        "contact_rules": {rule: rules.count(rule) for rule in sorted(set(rules))},
    }


def run_task(robot: str, task: str, episodes: int, seed_start: int, work: Path) -> dict:
    from lerobot_a0.benchmarks.tabletop.record import record
    from lerobot_a0.convert.cli import build_parser, convert
    from lerobot_a0.convert.tcp_labels import ContactSettings
    from lerobot_a0.fixtures.plain_recording import plain_copy, recorded_calibration
    from lerobot_a0.robots import get_robot_spec

    labelled, plain = work / f"{robot}_{task}_labelled", work / f"{robot}_{task}_plain"
    started = time.perf_counter()
    record(labelled, [task], robot, episodes, seed_start=seed_start, progress=False)
    recorded_s = time.perf_counter() - started
    joints = [f"{joint}.pos" for joint in get_robot_spec(robot).arm_joints]
    plain_copy(labelled, plain, camera=CAMERA, state_names=[*joints, "gripper.width"])
    calibration = recorded_calibration(
        labelled, work / f"{robot}_{task}.json", camera=CAMERA, serial="sim-front"
    )
    started = time.perf_counter()
    arguments = ["lerobot", "--root", str(plain), "--robot", robot, "--camera", CAMERA, "--no-progress"]
    arguments += ["--calibration", str(calibration), "--output", str(work / f"{robot}_{task}_converted")]
    summary = convert(build_parser().parse_args(arguments))
    convert_s = time.perf_counter() - started
    defaults = ContactSettings(**BASE)
    return {
        "record_s": round(recorded_s, 1),
        "convert_s": round(convert_s, 1),
        "converted": str(summary),
        **{
            name: compare(labelled, plain, calibration, robot, replace(defaults, **change))
            for name, change in VARIANTS.items()
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="expert episodes per task and arm")
    parser.add_argument("--seed-start", type=int, default=5000)
    parser.add_argument("--robots", nargs="+", default=["panda", "kinova_gen3"])
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    from lerobot_a0.data.writer import quiet_episode_progress

    quiet_episode_progress()
    from lerobot_a0.convert.tcp_labels import ContactSettings
    from lerobot_a0.sim.tasks import available_tasks

    with tempfile.TemporaryDirectory() as work:
        robots = {
            robot: {
                task: run_task(robot, task, args.episodes, args.seed_start, Path(work))
                for task in available_tasks()
            }
            for robot in args.robots
        }
    result = {
        "episodes_per_task": args.episodes,
        "seeds": [args.seed_start, args.seed_start + args.episodes - 1],
        "image_size": [224, 224],
        "within_px": WITHIN_PX,
        "defaults": vars(ContactSettings(**BASE)),
        "variants": VARIANTS,
        "robots": robots,
    }
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    print("| arm | task | variant | contact <= 3 px | contact mean / max px | post-contact mean px |")
    print("|---|---|---|---|---|---|")
    for robot, tasks in robots.items():
        for task, entry in tasks.items():
            for name in VARIANTS:
                m = entry[name]
                print(
                    f"| {robot} | {task} | {name} | {m['contact_within_3px']:.0%} | "
                    f"{m['contact_error_px_mean']:.2f} / {m['contact_error_px_max']:.2f} | "
                    f"{m['post_contact_error_px_mean']} |"
                )
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
