"""Training throughput of `lerobot-train` on recorded a0_tabletop demonstrations.

Runs LeRobot's own trainer for a few steps on each dataset / worker setting and reads its logged
metrics (samples/s, update and data-loading seconds, as `lerobot_a0.benchmarks.logged_train`
writes them; the first log interval is warm-up and skipped). Compares frames stored at full size
(224 x 224 PNG) with frames stored at the model's input size
(``lerobot-a0-record --frame-size 64``), which the model letterboxes to the same 64 x 64 input, and
the previous frame from LeRobot's observation delta indices with the previous frame stored beside
each frame (``--history-stride 2``, ``--policy.previous_frame_source=stored``).

    python benchmarks/bench_train_speed.py --dataset full=data/demos_panda224 \
        --dataset small=data/demos_panda64 \
        --num-workers 0 --steps 60
Writes benchmarks/results/train_speed.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lerobot_a0.benchmarks.training import lerobot_train, read_metrics

ROOT = Path(__file__).resolve().parents[1]


def run_training(
    dataset: Path,
    config: Path,
    steps: int,
    log_freq: int,
    num_workers: int,
    batch_size: int,
    previous_frame_source: str,
) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        metrics = Path(tmp) / "metrics.jsonl"
        command = [
            *lerobot_train(metrics),
            f"--config_path={config}",
            "--dataset.repo_id=lerobot_a0/bench",
            f"--dataset.root={dataset}",
            f"--output_dir={tmp}/out",
            f"--steps={steps}",
            f"--log_freq={log_freq}",
            f"--save_freq={steps}",
            "--save_checkpoint=false",
            f"--num_workers={num_workers}",
            f"--batch_size={batch_size}",
            "--policy.push_to_hub=false",
            "--wandb.enable=false",
            f"--policy.previous_frame_source={previous_frame_source}",
        ]
        start = time.perf_counter()
        result = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - start
        rows = read_metrics(metrics)[1:]  # skip warm-up
    if result.returncode != 0:
        raise RuntimeError(f"lerobot-train failed on {dataset}:\n{result.stderr[-3000:]}")
    if not rows:
        output = result.stdout + result.stderr
        raise RuntimeError(f"No log line after warm-up; use --steps >= 2 * --log-freq.\n{output[-2000:]}")
    rates = [row["samples_per_s"] for row in rows]
    update = [row["update_s"] for row in rows]
    data = [row["dataloading_s"] for row in rows]
    return {
        "samples_per_s": sum(rates) / len(rates),
        "update_s": sum(update) / len(update),
        "data_s": sum(data) / len(data),
        "wall_s": wall,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", action="append", required=True, metavar="LABEL=DIR")
    parser.add_argument("--config", default=str(ROOT / "configs" / "a0_tiny.json"))
    parser.add_argument("--num-workers", type=int, nargs="+", default=[0])
    parser.add_argument(
        "--sources",
        nargs="+",
        default=["delta", "stored"],
        choices=["delta", "stored"],
        help="previous frame from LeRobot's delta indices or stored in the dataset (where it has them)",
    )
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--log-freq", type=int, default=20)
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--output", default=str(ROOT / "benchmarks" / "results" / "train_speed.json"))
    args = parser.parse_args(argv)
    rows = []
    for spec in args.dataset:
        label, _, folder = spec.partition("=")
        meta = json.loads((Path(folder) / "meta" / "info.json").read_text())
        shape = next(v["shape"] for k, v in meta["features"].items() if k.startswith("observation.images."))
        has_stored = any(k.startswith("observation.previous_images.") for k in meta["features"])
        for source in [s for s in args.sources if s == "delta" or has_stored]:
            for workers in args.num_workers:
                figures = run_training(
                    Path(folder),
                    Path(args.config),
                    args.steps,
                    args.log_freq,
                    workers,
                    args.batch_size,
                    source,
                )
                rows.append(
                    {
                        "dataset": label,
                        "frame_shape": shape,
                        "previous_frame_source": source,
                        "num_workers": workers,
                        **figures,
                    }
                )
                print(
                    f"{label:>8} {str(shape):>14} {source:>6} workers={workers}: "
                    f"{figures['samples_per_s']:6.1f} "
                    f"samples/s (updt_s {figures['update_s']:.3f}, data_s {figures['data_s']:.3f})",
                    flush=True,
                )
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    conditions = {
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "load_average_1min": os.getloadavg()[0],
    }
    Path(args.output).write_text(
        json.dumps({"batch_size": args.batch_size, **conditions, "runs": rows}, indent=1)
    )
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
