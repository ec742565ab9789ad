"""Does A0 trained on labels converted from joint states act as well as A0 trained on the
simulator's own labels of the same demonstrations? The closed loop of both, same steps, same seeds.

    python benchmarks/bench_recording_closed_loop.py --work-dir outputs/recording_cl [--seeds 0 1]

1. `lerobot-a0-record`: the Panda expert's demonstrations of the four tasks (seeds 0-29), frames
   stored at the model's 64 px with their previous frame, labelled by the simulator.
   (``--demo-seeds``).
2. The same episodes as `lerobot-record` would have written them (frames, joint state, action, task)
   and the env camera's calibration, converted with ``lerobot-a0-convert lerobot``.
3. ``lerobot-train`` of the a0_tiny preset on each dataset, ``--steps`` steps, once per ``--seeds``
   (``--sources``: the converter's default labels, and a variant that masks the padding).
4. ``lerobot-eval`` of every checkpoint on the Panda, ``--episodes`` per task on seeds 7000...

Every stage resumes: a rerun keeps the datasets, checkpoints and evaluations already made.
Writes benchmarks/results/recording_closed_loop.json.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "recording_closed_loop.json"
CAMERA = "front"
ROBOT = "panda"
DEMO_SEEDS = 30
# The label sources: the simulator's, and the converter's with extra options (its default, and with the
# repeats of the last point masked where fewer than T points remain).
CONVERTED = {"converted": [], "converted_masked_padding": ["--mask-padding"]}
SOURCES = ("simulator", *CONVERTED)


def datasets(work: Path, demo_seeds: int, sources: list[str]) -> dict[str, Path]:
    """The label sources of the same demonstrations, each made once."""
    from lerobot_a0.benchmarks.tabletop.record import record
    from lerobot_a0.benchmarks.tabletop.settings import HISTORY_STRIDE
    from lerobot_a0.convert.cli import build_parser, convert
    from lerobot_a0.fixtures.plain_recording import plain_copy, recorded_calibration
    from lerobot_a0.robots import get_robot_spec
    from lerobot_a0.sim.config import TASK_NAMES

    labelled, plain = work / "demos_simulator", work / "demos_plain"
    if not (labelled / "meta" / "a0_done").exists():
        record(
            labelled,
            list(TASK_NAMES),
            ROBOT,
            demo_seeds,
            frame_size=64,
            history_stride=HISTORY_STRIDE,
            resume=labelled.exists(),
            progress=True,
        )
        (labelled / "meta" / "a0_done").touch()
    if not (plain / "meta" / "a0_done").exists():
        joints = [f"{joint}.pos" for joint in get_robot_spec(ROBOT).arm_joints]
        if plain.exists():
            import shutil

            shutil.rmtree(plain)
        plain_copy(labelled, plain, camera=CAMERA, state_names=[*joints, "gripper.width"])
        (plain / "meta" / "a0_done").touch()
    calibration = (
        recorded_calibration(labelled, work / "calibration.json", camera=CAMERA, serial="sim-front")
        if not (work / "calibration.json").exists()
        else work / "calibration.json"
    )
    paths = {"simulator": labelled}
    for source in (s for s in sources if s in CONVERTED):
        converted = paths[source] = work / f"demos_{source}"
        arguments = [
            "lerobot",
            "--root",
            str(plain),
            "--robot",
            ROBOT,
            "--camera",
            CAMERA,
            *CONVERTED[source],
        ]
        arguments += ["--calibration", str(calibration), "--output", str(converted), "--history-stride"]
        arguments += [str(HISTORY_STRIDE), "--no-progress"] + (["--resume"] if converted.exists() else [])
        convert(build_parser().parse_args(arguments))
    return paths


def run(work: Path, source: str, dataset: Path, seed: int, steps: int, episodes: int) -> dict:
    from lerobot_a0.benchmarks.tabletop.columns import a0_arguments, train_run
    from lerobot_a0.benchmarks.tabletop.evaluation import evaluate_cell
    from lerobot_a0.benchmarks.tabletop.settings import Settings
    from lerobot_a0.sim.config import TASK_NAMES

    settings = Settings(
        work / f"{source}_seed{seed}", robots=(ROBOT,), columns=("a0",), episodes=episodes, eval_seed=7000
    )
    training = train_run(settings, "a0", dataset, [*a0_arguments(), f"--seed={seed}"], steps)
    cells = settings.work_dir / "cells.json"
    done = json.loads(cells.read_text()) if cells.exists() else {}
    for task in TASK_NAMES:
        if task not in done:
            done[task] = evaluate_cell(settings, "a0", ROBOT, task, training["checkpoint"])
            cells.write_text(json.dumps(done, indent=1))
    return {"training": training, "cells": done}


def finished_run(work: Path, source: str, seed: int) -> dict | None:
    """A run an earlier invocation trained and evaluated completely, or None."""
    from lerobot_a0.benchmarks.training import loss_curve, metrics_path, read_metrics
    from lerobot_a0.sim.config import TASK_NAMES

    folder = work / f"{source}_seed{seed}"
    cells = json.loads((folder / "cells.json").read_text()) if (folder / "cells.json").exists() else {}
    if set(cells) != set(TASK_NAMES):
        return None
    metrics = read_metrics(metrics_path(folder / "logs" / "train_a0.log"))
    return {"training": {"loss_curve": loss_curve(metrics)}, "cells": cells}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work-dir", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="training seeds")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--demo-seeds", type=int, default=DEMO_SEEDS, help="demonstrations per task")
    parser.add_argument("--episodes", type=int, default=50, help="evaluation episodes per task")
    parser.add_argument(
        "--sources",
        nargs="+",
        choices=SOURCES,
        default=["simulator", "converted"],
        help="label sources to train and evaluate; finished runs of the others are reported too",
    )
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    started = time.perf_counter()
    paths = datasets(args.work_dir, args.demo_seeds, args.sources)
    runs: dict[str, dict] = {source: {} for source in SOURCES}
    for seed in args.seeds:  # seed by seed: an interrupted run still compares the sources
        for source in SOURCES:
            if source in args.sources:
                runs[source][str(seed)] = run(
                    args.work_dir, source, paths[source], seed, args.steps, args.episodes
                )
            elif (finished := finished_run(args.work_dir, source, seed)) is not None:
                runs[source][str(seed)] = finished
    runs = {source: seeds for source, seeds in runs.items() if seeds}
    rates = {
        source: {
            task: [run["cells"][task]["success_rate"] for run in seeds.values()]
            for task in next(iter(seeds.values()))["cells"]
        }
        for source, seeds in runs.items()
    }
    result = {
        "robot": ROBOT,
        "demonstrations": {"seeds": [0, args.demo_seeds - 1], "per_task": args.demo_seeds},
        "training": {
            "preset": "a0_tiny",
            "steps": args.steps,
            "seeds": {s: list(v) for s, v in runs.items()},
        },
        "evaluation": {"episodes_per_task": args.episodes, "seeds": [7000, 7000 + args.episodes - 1]},
        "success": {
            s: {t: {"runs": r, "mean": float(np.mean(r)), "min": float(np.min(r))} for t, r in v.items()}
            for s, v in rates.items()
        },
        "difference_points": {  # converted minus simulator, mean over each source's runs
            source: {
                task: round(100 * (np.mean(rates[source][task]) - np.mean(rates["simulator"][task])), 1)
                for task in rates["simulator"]
            }
            for source in rates
            if source != "simulator"
        },
        "runs": {
            s: {
                seed: {
                    "training": {k: v for k, v in r["training"].items() if k != "checkpoint"},
                    "successes": {t: c["successes"] for t, c in r["cells"].items()},
                }
                for seed, r in v.items()
            }
            for s, v in runs.items()
        },
        "seconds": round(time.perf_counter() - started, 1),
    }
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    converted = [source for source in rates if source != "simulator"]
    print("| task | simulator's labels | " + " | ".join(converted) + " |")
    print("|---|---|" + "---|" * len(converted))
    for task, success in result["success"]["simulator"].items():
        cells = [
            f"{result['success'][source][task]['mean']:.0%} "
            f"({result['difference_points'][source][task]:+.1f})"
            for source in converted
        ]
        print(f"| {task} | {success['mean']:.0%} | " + " | ".join(cells) + " |")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
