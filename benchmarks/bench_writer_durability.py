"""What durable episodes cost: the writer's time per episode, and the time LeRobot takes to load
the files it leaves.

    python benchmarks/bench_writer_durability.py [--episodes 200]

Writes ``--episodes`` one-frame episodes (64 x 64 PNG frames with waypoint labels, like
``lerobot-a0-pointing --frame-size 64``) with two `WaypointDatasetWriter`s in turn: one with
LeRobot's own layout (the parquet writers stay open until the end, episodes share files: what
the writer did before), one durable (every episode closed in files of its own as soon as it is
saved, merged when the writer closes). Then
loads three layouts with ``LeRobotDataset(repo_id, root=...)``, each in a fresh process with an
empty `datasets` cache (a cold load, as `lerobot-train` starts): LeRobot's, the durable run's
one-episode files as a kill leaves them, and the same files merged when the writer closes.
Repairing the killed copy (verify, rebuild, merge) is timed too. Numbers depend on the machine
and its load (the load average is recorded). Writes benchmarks/results/writer_durability.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from lerobot.datasets.utils import DEFAULT_DATA_FILE_SIZE_IN_MB, DEFAULT_VIDEO_FILE_SIZE_IN_MB

from lerobot_a0.data import WaypointDatasetWriter, repair_dataset, waypoint_features
from lerobot_a0.fixtures.synthetic_dataset import CAMERA, synthetic_episodes

RESULTS = Path(__file__).resolve().parent / "results" / "writer_durability.json"
REPO_ID = "lerobot_a0/bench_durability"
FEATURES = waypoint_features({CAMERA: (64, 64)})


def write_both(folder: Path, episodes: int) -> dict:
    """Write ``episodes`` episodes to two writers in turn, so that both see the same machine load:
    one with LeRobot's layout (the writer's file closing and rotation undone: what it did before),
    one durable. Returns their timings; ``folder / "killed"`` gets the durable folder as a kill
    before its writer's close would leave it."""
    writers = {
        "lerobot_layout": WaypointDatasetWriter(folder / "lerobot", REPO_ID, 10, FEATURES),
        "durable": WaypointDatasetWriter(folder / "durable", REPO_ID, 10, FEATURES),
    }
    info = writers["lerobot_layout"].dataset.meta.info
    info.data_files_size_in_mb = DEFAULT_DATA_FILE_SIZE_IN_MB
    info.video_files_size_in_mb = DEFAULT_VIDEO_FILE_SIZE_IN_MB
    writers["lerobot_layout"]._close_episode_files = lambda: None
    seconds = {name: [] for name in writers}
    streams = zip(*(synthetic_episodes(episodes, image_size=64, num_frames=1) for _ in writers), strict=True)
    for index, pair in enumerate(streams):
        order = list(zip(writers, pair, strict=True))
        for name, episode in order if index % 2 else order[::-1]:
            start = time.perf_counter()
            writers[name].add_episode(episode)
            seconds[name].append(time.perf_counter() - start)
    shutil.copytree(folder / "durable", folder / "killed")
    results = {}
    for name, writer in writers.items():
        start = time.perf_counter()
        writer.close()
        results[name] = {
            "ms_per_episode_median": round(1000 * float(np.median(seconds[name])), 1),
            "ms_per_episode_mean": round(1000 * float(np.mean(seconds[name])), 1),
            "close_s": round(time.perf_counter() - start, 2),
            "files": _file_counts(writer.root),
        }
    return results


def _file_counts(root: Path) -> dict:
    return {
        "data": len(list((root / "data").glob("*/*.parquet"))),
        "episodes": len(list((root / "meta" / "episodes").glob("*/*.parquet"))),
    }


def cold_load_s(root: Path) -> float:
    """Seconds for ``LeRobotDataset(repo_id, root)`` in a new process with an empty `datasets` cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "HF_DATASETS_CACHE": cache, "HF_HUB_OFFLINE": "1"}
        done = subprocess.run(
            [sys.executable, __file__, "--load", str(root)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
    return float(done.stdout.strip().splitlines()[-1])


def _load(root: str) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    start = time.perf_counter()
    dataset = LeRobotDataset(REPO_ID, root=root)
    dataset[len(dataset) - 1]
    print(f"{time.perf_counter() - start:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--load", help=argparse.SUPPRESS)  # the child process of `cold_load_s`
    args = parser.parse_args()
    if args.load:
        return _load(args.load)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        written = write_both(tmp, args.episodes)
        one_episode_files = _file_counts(tmp / "killed")
        load_s = {
            "lerobot_layout": cold_load_s(tmp / "lerobot"),
            "one_episode_files": cold_load_s(tmp / "killed"),
            "merged_on_close": cold_load_s(tmp / "durable"),
        }
        start = time.perf_counter()
        report = repair_dataset(tmp / "killed")
        repair_s = time.perf_counter() - start
    results = {
        "episodes": args.episodes,
        "frames_per_episode": 1,
        "frame": [64, 64, 3],
        "cpu_count": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "write": written,
        "durable_extra_ms_per_episode": round(
            written["durable"]["ms_per_episode_median"] - written["lerobot_layout"]["ms_per_episode_median"],
            1,
        ),
        "durable_close_s_per_episode_ms": round(1000 * written["durable"]["close_s"] / args.episodes, 1),
        "one_episode_files": one_episode_files,
        "cold_load_s": load_s,
        "cold_load_ms_per_one_episode_file": round(
            1000 * (load_s["one_episode_files"] - load_s["merged_on_close"]) / args.episodes, 1
        ),
        "repair_of_the_killed_copy_s": round(repair_s, 2),
        "repair_report": str(report).split(": ", 1)[1],
    }
    RESULTS.write_text(json.dumps(results, indent=1) + "\n")
    print(f"{args.episodes} one-frame episodes, 64x64 PNG (load average {results['load_average_1min']})")
    print(f"{'':28s} {'ms/episode':>10s} {'close s':>8s} {'data files':>10s} {'episodes files':>14s}")
    for name, run in results["write"].items():
        files = run["files"]
        print(
            f"{name:28s} {run['ms_per_episode_median']:10.1f} {run['close_s']:8.2f} {files['data']:10d} "
            f"{files['episodes']:14d}"
        )
    print(f"durable writing costs {results['durable_extra_ms_per_episode']:+.1f} ms per episode (median)")
    for name, seconds in load_s.items():
        print(f"cold LeRobotDataset load, {name:18s} {seconds:6.2f} s")
    print(f"repair of the killed copy: {repair_s:.2f} s ({results['repair_report']})")
    print(f"wrote {RESULTS.relative_to(Path.cwd()) if RESULTS.is_relative_to(Path.cwd()) else RESULTS}")


if __name__ == "__main__":
    main()
