"""`lerobot-a0-closed-loop`: A0 against LeRobot's diffusion and ACT on a0_tabletop, from nothing.

One command records the demonstrations, writes the pointing set, trains A0 in two stages
(pointing pretraining, then fine-tuning on the Panda demonstrations), trains the baselines
through ``lerobot-train`` with the same wall-clock budget, evaluates every column through
``lerobot-eval`` on held-out seeds, measures first-frame grounding, explains every failed A0
episode and writes ``closed_loop.json``, ``closed_loop.md`` and one GIF per task and robot.

Every stage leaves its result in ``<work-dir>/state.json``; a rerun skips what is done and
resumes what was interrupted (recording and training resume from their own checkpoints).

    lerobot-a0-closed-loop --work-dir outputs/closed_loop
    lerobot-a0-closed-loop --work-dir outputs/closed_loop --episodes 10 --columns a0 oracle   # smaller
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from lerobot_a0.configuration_a0 import A0_PRESETS
from lerobot_a0.data.contract import ACTION, OBSERVATION_PREFIX, STATE, image_key
from lerobot_a0.sim.config import CAMERA, ROBOT_NAMES, TASK_NAMES

logger = logging.getLogger(__name__)

COLUMNS = ("oracle", "a0", "a0_both_robots", "diffusion", "act")
DEFAULT_COLUMNS = ("oracle", "a0", "diffusion", "act")
CONFIGS = Path(__file__).resolve().parents[1] / "configs"
A0_PRESET = "a0_tiny"
# Datasets store each frame's previous frame at the preset's stride (one row per sample: fast loading).
HISTORY_STRIDE = A0_PRESETS[A0_PRESET]["policy"]["history_stride"]
A0_LOG_FREQ = 100
BASELINE_LOG_FREQ = 20
SAMPLES_PER_S = re.compile(r"smp/s:([\d.]+)")


@dataclass
class Settings:
    """What the benchmark runs. Defaults are the documented full run (see the README)."""

    work_dir: Path
    tasks: tuple[str, ...] = TASK_NAMES
    robots: tuple[str, ...] = ROBOT_NAMES
    columns: tuple[str, ...] = DEFAULT_COLUMNS
    demo_seeds: int = 30  # demonstrations per task and robot (seeds 0...)
    pointing_scenes: int = 2000  # pointing scenes per task (seeds 100000...)
    replan_scenes: int = 800  # wipe_board scenes after a short first sweep (what a replan sees)
    pointing_steps: int = 4000
    # 0: the pointing checkpoint is the A0 column. Fine-tuning it on the 120 demonstrations lowered
    # first-frame grounding in every variant measured (docs/closed_loop.md), so it is opt-in.
    finetune_steps: int = 0
    episodes: int = 50  # evaluation episodes per cell (seeds eval_seed...)
    baseline_episodes: int | None = None  # per diffusion / ACT cell (None: episodes)
    eval_seed: int = 1000
    grounding_scenes: int = 50  # first frames per task for the grounding metric
    frame_size: int = 64  # frames are stored at the model's input size
    batch_size: int = 64
    baseline_budget_s: float | None = None  # per baseline type, all tasks together (None: A0's training time)
    episode_length: int = 300
    save_freq: int = 500

    def __post_init__(self):
        self.work_dir = Path(self.work_dir)
        unknown = [c for c in self.columns if c not in COLUMNS]
        if unknown:
            raise ValueError(f"Unknown column(s) {unknown}; choose from {list(COLUMNS)}.")
        for name in ("demo_seeds", "pointing_scenes", "pointing_steps", "episodes", "grounding_scenes"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}.")
        if self.replan_scenes < 0:
            raise ValueError(f"replan_scenes must be >= 0, got {self.replan_scenes}.")
        if self.baseline_episodes is not None and self.baseline_episodes < 1:
            raise ValueError(
                f"baseline_episodes must be >= 1 (or None: episodes), got {self.baseline_episodes}."
            )
        if self.finetune_steps < 0:
            raise ValueError(f"finetune_steps must be >= 0, got {self.finetune_steps}.")


# ------------------------------------------------------------------------------------------ state
class StageState:
    """``state.json``: the result of every finished stage, written atomically after each one."""

    def __init__(self, path: Path):
        self.path = path
        self.results: dict[str, object] = json.loads(path.read_text()) if path.exists() else {}

    def done(self, name: str) -> bool:
        return name in self.results

    def run(self, name: str, function, *args, **kwargs):
        if self.path.exists():  # another process may have finished stages meanwhile
            self.results = {**json.loads(self.path.read_text()), **self.results}
        if name in self.results:
            logger.info("[closed-loop] %s: done before, skipped", name)
            return self.results[name]
        logger.info("[closed-loop] %s ...", name)
        start = time.perf_counter()
        result = function(*args, **kwargs)
        # Merge with what is on disk: another process may work on other stages of the same benchmark
        # (e.g. the baselines beside the A0 evaluations).
        on_disk = json.loads(self.path.read_text()) if self.path.exists() else {}
        seconds = {**on_disk.get("_seconds", {}), **self.results.get("_seconds", {})}
        self.results = {**on_disk, **self.results, name: result}
        self.results["_seconds"] = {**seconds, name: round(time.perf_counter() - start, 1)}
        tmp = self.path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(self.results, indent=1))
        os.replace(tmp, self.path)
        return result

    def seconds(self, name: str) -> float:
        return float(self.results.get("_seconds", {}).get(name, 0.0))


def _bin(name: str) -> str:
    return str(Path(sys.executable).parent / name)


def _run(command: list[str], log: Path) -> str:
    """Run a CLI with its output in ``log``; raise with the log's tail if it fails."""
    log.parent.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    with log.open("a") as handle:
        handle.write(f"\n$ {' '.join(command)}\n")
        handle.flush()
        result = subprocess.run(command, stdout=handle, stderr=subprocess.STDOUT, env=env)
    if result.returncode != 0:
        raise RuntimeError(
            f"{Path(command[0]).name} failed (exit {result.returncode}); see {log}:\n"
            + log.read_text()[-3000:]
        )
    return log.read_text()


# ------------------------------------------------------------------------------------------- data
def record_demos(settings: Settings, robot: str, output: Path) -> dict:
    _run(
        [
            _bin("lerobot-a0-record"),
            "--output",
            str(output),
            "--tasks",
            *settings.tasks,
            "--robot",
            robot,
            "--episodes",
            str(settings.demo_seeds),
            "--frame-size",
            str(settings.frame_size),
            "--history-stride",
            str(HISTORY_STRIDE),
            "--no-progress",
            *(["--resume"] if output.exists() else []),
        ],
        settings.work_dir / "logs" / f"record_{robot}.log",
    )
    info = json.loads((output / "meta" / "info.json").read_text())
    return {"episodes": info["total_episodes"], "frames": info["total_frames"]}


def merge_demos(settings: Settings, robots: tuple[str, ...], output: Path) -> dict:
    """One dataset of several robots' demonstrations (for the both-robots A0 column): the first
    robot's recording copied, the others recorded into it (A0 reads frames and waypoints only)."""
    first = settings.work_dir / "data" / f"demos_{robots[0]}"
    if not output.exists():
        shutil.copytree(first, output)
    for robot in robots[1:]:
        record_demos(settings, robot, output)
    info = json.loads((output / "meta" / "info.json").read_text())
    return {"episodes": info["total_episodes"], "frames": info["total_frames"]}


def write_pointing(settings: Settings, output: Path, robot: str = "panda") -> dict:
    _run(
        [
            _bin("lerobot-a0-pointing"),
            "--output",
            str(output),
            "--robot",
            robot,
            "--tasks",
            *settings.tasks,
            "--labels",
            "waypoints",
            "--scenes",
            str(settings.pointing_scenes),
            "--frame-size",
            str(settings.frame_size),
            "--history-stride",
            str(HISTORY_STRIDE),
            "--replan-scenes",
            str(settings.replan_scenes),
            "--no-progress",
            *(["--resume"] if output.exists() else []),
        ],
        settings.work_dir / "logs" / f"pointing_{robot}.log",
    )
    info = json.loads((output / "meta" / "info.json").read_text())
    return {"episodes": info["total_episodes"]}


def pointing_both_robots(settings: Settings, first: Path, output: Path) -> dict:
    """The pointing set of the first robot copied, the same scenes rendered with the others added
    (their source ids name the robot, so nothing collides). Every robot's writer runs, resuming: a
    copy from an earlier, smaller run gets the first robot's new scenes too."""
    if not output.exists():
        shutil.copytree(first, output)
    result = {}
    for robot in settings.robots:
        result = write_pointing(settings, output, robot)
    return result


BASELINE_KEYS = (image_key(CAMERA), STATE, ACTION)


def baseline_dataset(source: Path, output: Path) -> dict:
    """The demonstrations with what LeRobot's diffusion and ACT read (frames, state, actions): their
    observation delta indices query every ``observation.*`` key per sample, so the A0-only keys
    (waypoints, stored previous frames, calibration) would only slow their training down."""
    _, extra = only_keys(source, BASELINE_KEYS, output)
    shutil.copy(
        source / "meta" / "a0_episodes.json", output / "meta" / "a0_episodes.json"
    )  # episode -> source id
    return {"removed": extra}


def only_keys(source: Path, keep: tuple[str, ...], output: Path):
    """A copy of a dataset with only the ``keep`` observation / action features (LeRobot's tools)."""
    from lerobot.datasets.dataset_tools import remove_feature
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if output.exists():
        shutil.rmtree(output)
    dataset = LeRobotDataset(f"lerobot_a0/{source.name}", root=source)
    extra = [k for k in dataset.meta.features if k not in keep and k.startswith((OBSERVATION_PREFIX, ACTION))]
    return remove_feature(dataset, extra, output_dir=output, repo_id=f"lerobot_a0/{output.name}"), extra


def task_episodes(dataset: Path, task: str) -> list[int]:
    """Episode indices of one task in a recorded dataset (source ids are ``<task>-<robot>-seed...``)."""
    from lerobot_a0.data.writer import load_bookkeeping

    return [
        i for i, source in enumerate(load_bookkeeping(dataset)["source_ids"]) if source.startswith(f"{task}-")
    ]


# --------------------------------------------------------------------------------------- training
def train(settings: Settings, name: str, dataset: Path, arguments: list[str], steps: int) -> dict:
    """``lerobot-train`` into ``<work-dir>/train/<name>``, resuming from its last checkpoint."""
    output = settings.work_dir / "train" / name
    last = output / "checkpoints" / "last" / "pretrained_model"
    common = [f"--steps={steps}", f"--save_freq={min(settings.save_freq, steps)}", "--wandb.enable=false"]
    if (last / "train_config.json").exists():
        command = [
            _bin("lerobot-train"),
            f"--config_path={last / 'train_config.json'}",
            "--resume=true",
            *common,
        ]
    else:
        if output.exists():  # interrupted before its first checkpoint
            shutil.rmtree(output)
        command = [
            _bin("lerobot-train"),
            f"--dataset.repo_id=lerobot_a0/{dataset.name}",
            f"--dataset.root={dataset}",
            f"--output_dir={output}",
            f"--batch_size={settings.batch_size}",
            "--policy.push_to_hub=false",
            "--policy.device=cpu",
            *arguments,
            *common,
        ]
    start = time.perf_counter()
    log = _run(command, settings.work_dir / "logs" / f"train_{name}.log")
    rates = [float(m) for m in SAMPLES_PER_S.findall(log)]
    return {
        "checkpoint": str(last),
        "steps": steps,
        "seconds": round(time.perf_counter() - start, 1),
        "samples_per_s": round(float(np.median(rates)), 1) if rates else None,
    }


def training_seconds(log: Path, batch_size: int, steps: int) -> float:
    """Seconds ``steps`` training steps take at the median step time of a lerobot-train log (each
    logged ``smp/s``): robust to an interval slowed by another job or a resumed run's repeats;
    startup is not counted."""
    rates = (
        [float(rate) for rate in SAMPLES_PER_S.findall(log.read_text()) if float(rate) > 0]
        if log.exists()
        else []
    )
    return steps * float(np.median([batch_size / rate for rate in rates])) if rates else 0.0


def a0_arguments() -> list[str]:
    return [
        f"--config_path={CONFIGS / f'{A0_PRESET}.json'}",
        "--policy.previous_frame_source=stored",
        f"--log_freq={A0_LOG_FREQ}",
    ]


def finetune_arguments(pretrained: str) -> list[str]:
    # The pointing stage's settings and weights; the fine-tuning schedule restarts from warm-up. The
    # image encoder (where the still-scene grounding lives) stays fixed: fine-tuned on the few
    # demonstrations it drifts to tracking held objects and first-frame hits fall (docs/closed_loop.md).
    return [
        f"--policy.path={pretrained}",
        "--policy.freeze_image_encoder=true",
        "--num_workers=0",
        f"--log_freq={A0_LOG_FREQ}",
    ]


BASELINE_ARGUMENTS = {
    # CPU-sized: small U-Net, no pretrained backbone (nothing downloads), crop inside the 64 px frames.
    # DDIM with 10 steps at inference: a chunk of 8 actions costs 10 U-Net passes instead of 100.
    "diffusion": [
        "--policy.type=diffusion",
        "--policy.down_dims=[64,128,256]",
        "--policy.crop_shape=[56,56]",
        "--policy.pretrained_backbone_weights=null",
        "--policy.use_group_norm=true",
        "--policy.noise_scheduler_type=DDIM",
        "--policy.num_inference_steps=10",
        "--num_workers=0",
    ],
    "act": [
        "--policy.type=act",
        "--policy.pretrained_backbone_weights=null",
        "--policy.dim_model=256",
        "--policy.dim_feedforward=1024",
        # LeRobot's 1e-5 suits its 100k-step runs; over this budget's ~100 steps it barely moves.
        "--policy.optimizer_lr=1e-4",
        "--policy.optimizer_lr_backbone=1e-4",
        "--num_workers=0",
    ],
}


def budget_schedule(kind: str, steps: int) -> list[str]:
    """The learning-rate schedule fitted to the budget's steps: LeRobot's diffusion warms up over
    500 steps, which would keep its learning rate under a fifth of the peak for the whole run."""
    return [f"--policy.scheduler_warmup_steps={max(1, steps // 10)}"] if kind == "diffusion" else []


BASELINE_PROBE_STEPS = 30  # three logged intervals of 10 steps


def baseline_steps(settings: Settings, kind: str, dataset: Path, task: str, seconds: float) -> int:
    """Steps that fit ``seconds`` of ``lerobot-train`` steps for this baseline: a short run's median
    logged step time, startup not counted, the same measure as A0's training time."""
    probe = settings.work_dir / "train" / f"_speed_{kind}"
    if probe.exists():
        shutil.rmtree(probe)
    log = settings.work_dir / "logs" / f"speed_{kind}.log"
    _run(
        [
            _bin("lerobot-train"),
            f"--dataset.repo_id=lerobot_a0/{dataset.name}",
            f"--dataset.root={dataset}",
            f"--dataset.episodes={task_episodes(dataset, task)}",
            f"--output_dir={probe}",
            f"--batch_size={settings.batch_size}",
            "--policy.push_to_hub=false",
            "--policy.device=cpu",
            f"--steps={BASELINE_PROBE_STEPS}",
            f"--log_freq={BASELINE_PROBE_STEPS // 3}",
            "--save_checkpoint=false",
            "--wandb.enable=false",
            *BASELINE_ARGUMENTS[kind],
        ],
        log,
    )
    shutil.rmtree(probe, ignore_errors=True)
    per_step = training_seconds(log, settings.batch_size, 1)
    if per_step <= 0:
        raise RuntimeError(f"No samples/s logged by the {kind} speed probe; see {log}.")
    return max(1, int(seconds / per_step))


# ------------------------------------------------------------------------------------- evaluation
def evaluate_cell(settings: Settings, column: str, robot: str, task: str, checkpoint: str | None) -> dict:
    """``lerobot-eval`` of one (column, robot, task) cell on seeds eval_seed...; per-episode results."""
    output = settings.work_dir / "eval" / column / robot / task
    if output.exists():
        shutil.rmtree(output)
    episodes = settings.episodes
    if column in ("diffusion", "act") and settings.baseline_episodes is not None:
        episodes = settings.baseline_episodes
    common = [
        f"--env.task={task}",
        f"--env.robot={robot}",
        f"--env.episode_length={settings.episode_length}",
        f"--eval.n_episodes={episodes}",
        "--eval.batch_size=1",
        "--eval.use_async_envs=false",
        "--policy.device=cpu",
        f"--seed={settings.eval_seed}",
        f"--output_dir={output}",
    ]
    planner = [f'--policy.planner_kwargs={{"robot": "{robot}", "on_failure": "hold"}}']
    if column == "oracle":
        command = [
            _bin("lerobot-eval"),
            "--env.type=a0_tabletop_oracle",
            "--policy.type=a0_oracle",
            "--policy.push_to_hub=false",
            *planner,
            *common,
        ]
    elif column in ("a0", "a0_both_robots"):
        command = [
            _bin("lerobot-eval"),
            "--env.type=a0_tabletop",
            f"--policy.path={checkpoint}",
            "--policy.planner=action_execution",
            *planner,
            *common,
        ]
    else:  # LeRobot baselines see the frames at their training size
        command = [
            _bin("lerobot-eval"),
            "--env.type=a0_tabletop",
            f"--env.pixels_size={settings.frame_size}",
            f"--policy.path={checkpoint}",
            *common,
        ]
    _run(command, settings.work_dir / "logs" / f"eval_{column}_{robot}_{task}.log")
    info = json.loads((output / "eval_info.json").read_text())
    # One task, batch size 1: episode i ran on seed eval_seed + i.
    outcomes = info["per_task"][0]["metrics"]["successes"]
    successes = {str(settings.eval_seed + i): bool(s) for i, s in enumerate(outcomes)}
    return {
        "success_rate": float(np.mean(outcomes)),
        "successes": successes,
        "seconds_per_episode": round(info["overall"]["eval_ep_s"], 2),
    }


def measure_grounding(settings: Settings, checkpoint: str) -> dict:
    from lerobot_a0.sim.grounding import grounding_report, grounding_scenes, predict_first_waypoints

    policy = load_policy(checkpoint)
    start = settings.eval_seed
    scenes = [
        s
        for task in settings.tasks
        for s in grounding_scenes(task, range(start, start + settings.grounding_scenes))
    ]
    return grounding_report(scenes, predict_first_waypoints(policy, scenes))


def load_policy(checkpoint: str):
    from lerobot_a0.modeling_a0 import A0Policy

    policy = A0Policy.from_pretrained(checkpoint)
    policy.eval()
    return policy


# ---------------------------------------------------------------------------------- explanations
@dataclass
class Replay:
    success: bool
    reason: str
    waypoints: list = field(default_factory=list)
    frames: list = field(default_factory=list)


def replay_episode(
    policy,
    task: str,
    robot: str,
    seed: int,
    episode_length: int,
    keep_frames: bool = False,
    first_plan_only: bool = False,
) -> Replay:
    """Run one A0 episode in process as lerobot-eval does (same env, policy and planner) and say
    what happened: the first plan's contact point against the named object's pixels, the planner's
    verdict, then the task's own progress numbers. ``first_plan_only`` stops once the first plan
    has played out (what decides the reason; the later replans repeat it from a moved scene)."""
    import torch
    from lerobot.envs.utils import preprocess_observation

    from lerobot_a0.planner import make_planner
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.grounding import contact_hits, target_pixels

    policy.planner = make_planner("action_execution", robot=robot, on_failure="hold")
    env = A0TabletopEnv(task=task, robot=robot)
    try:
        observation, info = env.reset(seed=seed)
        target = target_pixels(env)
        body = env.model.body(env.task_oracle().target_body).id
        start_position = env.data.xpos[body].copy()
        policy.reset()
        frames, first_failure, waypoints = [], None, None
        for _ in range(episode_length):
            if keep_frames:
                frames.append(env.render().copy())
            batch = preprocess_observation(_as_batch_of_one(observation))  # as from a vector env
            batch["task"] = [env.task_description]
            with torch.no_grad():
                action = policy.select_action(batch)
            if waypoints is None:
                waypoints = policy.last_waypoints[0].cpu().numpy()
                first_failure = policy.planner.last_failures[0]
            observation, _, terminated, truncated, info = env.step(action[0].cpu().numpy())
            if terminated or truncated or (first_plan_only and not policy._action_queue):
                break
        moved = float(np.linalg.norm(env.data.xpos[body] - start_position))
    finally:
        env.close()
    success = bool(info["is_success"])
    progress = ", ".join(
        f"{k}={v:.2f}" for k, v in info.items() if k != "is_success" and isinstance(v, float)
    )
    if success:
        reason = "success"
    elif not contact_hits(waypoints[0], target):
        reason = "wrong object: the contact point is off the named object"
    elif first_failure is not None:
        reason = (
            "no grasp at the contact point"
            if "grasp" in first_failure.lower()
            else "IK infeasible"
            if re.search(r"\bik\b|reach|joint", first_failure, re.IGNORECASE)
            else "no plan"
        ) + f" ({first_failure[:80]})"
    elif moved < (0.002 if task == "press_button" else 0.01):
        action = "press" if task == "press_button" else "grasp"
        reason = f"{action} missed: the named object moved {moved * 1000:.0f} mm ({progress})"
    else:
        reason = f"moved, goal not reached: the named object moved {moved * 100:.0f} cm ({progress})"
    return Replay(success, reason, waypoints.tolist(), frames)


def _as_batch_of_one(observation: dict) -> dict:
    return {
        k: _as_batch_of_one(v) if isinstance(v, dict) else np.asarray(v)[None] for k, v in observation.items()
    }


def explain_failures(
    settings: Settings, column: str, robot: str, task: str, checkpoint: str, successes: dict
) -> dict:
    policy = load_policy(checkpoint)
    reasons = {}
    for seed, success in successes.items():
        if not success:
            replay = replay_episode(
                policy, task, robot, int(seed), settings.episode_length, first_plan_only=True
            )
            reasons[str(seed)] = replay.reason if not replay.success else "first plan succeeded on replay"
    return reasons


def write_gif(settings: Settings, checkpoint: str, robot: str, task: str) -> str:
    """One A0 episode (the first held-out seed) with its predicted waypoints drawn on every frame."""
    from PIL import Image, ImageDraw

    replay = replay_episode(
        load_policy(checkpoint), task, robot, settings.eval_seed, settings.episode_length, keep_frames=True
    )
    images = []
    for frame in replay.frames[::2]:
        image = Image.fromarray(frame)
        draw = ImageDraw.Draw(image)
        points = [(u * image.width, v * image.height) for u, v in replay.waypoints]
        draw.line(points, fill=(230, 30, 30), width=2)
        for k, (x, y) in enumerate(points):
            r = 5 if k == 0 else 3
            draw.ellipse((x - r, y - r, x + r, y + r), fill=(230, 30, 30), outline=(0, 0, 0))
        draw.text((4, 4), ("success" if replay.success else "failure"), fill=(255, 255, 255))
        images.append(image)
    path = settings.work_dir / "gifs" / f"a0_{robot}_{task}.gif"
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=200, loop=0)
    return str(path)


# ---------------------------------------------------------------------------------------- report
def results_json(settings: Settings, state: StageState, train_budget_s: float) -> dict:
    results: dict[str, object] = {
        "episodes_per_cell": settings.episodes,
        "train_budget_s": round(train_budget_s, 1),
    }
    results["episodes_per_column"] = {}
    for column in settings.columns:
        robots = ("panda",) if column in ("diffusion", "act") else settings.robots
        cells = [state.results[k] for k in state.results if k.startswith(f"eval/{column}/")]
        if cells:
            results["episodes_per_column"][column] = sorted({len(c["successes"]) for c in cells})
        results[column] = {
            robot: {
                task: state.results[f"eval/{column}/{robot}/{task}"]["success_rate"]
                for task in settings.tasks
            }
            for robot in robots
            if all(state.done(f"eval/{column}/{robot}/{task}") for task in settings.tasks)
        }
    if state.done("grounding"):
        results["grounding"] = {task: row["hit_rate"] for task, row in state.results["grounding"].items()}
        results["grounding_detail"] = state.results["grounding"]
    results["failures"] = {
        f"{robot}/{task}": dict(Counter(_reason_kind(r) for r in state.results[key].values()))
        for key in state.results
        if key.startswith("failures/a0/")
        for robot, task in [key.split("/")[2:4]]
    }
    results["failures_per_episode"] = {
        key[len("failures/") :]: value for key, value in state.results.items() if key.startswith("failures/")
    }
    results["training"] = {k[len("train/") :]: v for k, v in state.results.items() if k.startswith("train/")}
    results["stage_seconds"] = state.results.get("_seconds", {})
    results["settings"] = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(settings).items()}
    return results


def merge_results(previous: dict, new: dict) -> dict:
    """``previous`` with ``new``'s columns in place of its own: re-measure some columns without
    running the others again. Per-stage times and training logs are merged (``new`` wins where both
    ran a stage); ``runs`` names the settings each column was measured with."""
    for name, before, now, flag in (
        ("episodes per cell", previous["episodes_per_cell"], new["episodes_per_cell"], "--episodes"),
        (
            "first evaluation seed",
            previous["settings"]["eval_seed"],
            new["settings"]["eval_seed"],
            "--eval-seed",
        ),
    ):
        if before != now:
            raise ValueError(
                f"Cannot merge results with {now} {name} into a file with {before}: "
                f"run with {flag} {before} or write a new --results file."
            )
    columns = new["settings"]["columns"]
    old_columns = [c for c in COLUMNS if c in previous]
    merged = {**previous, **{column: new[column] for column in columns}}
    merged["episodes_per_column"] = {**previous["episodes_per_column"], **new["episodes_per_column"]}
    for key in ("training", "stage_seconds", "failures", "failures_per_episode"):
        merged[key] = {**previous.get(key, {}), **new.get(key, {})}
    if "a0" in columns:  # grounding and the training budget are the A0 column's
        for key in ("train_budget_s", "grounding", "grounding_detail"):
            if key in new:
                merged[key] = new[key]
    merged["runs"] = {
        **previous.get("runs", dict.fromkeys(old_columns, previous["settings"])),
        **dict.fromkeys(columns, new["settings"]),
    }
    merged["settings"] = new["settings"]
    return merged


def _reason_kind(reason: str) -> str:
    return reason.split(" (")[0].split(":")[0]


def markdown_table(results: dict, tasks: tuple[str, ...]) -> str:
    columns = [(c, r) for c in COLUMNS if c in results for r in results[c]]
    header = "| task | " + " | ".join(f"{c} ({r})" for c, r in columns) + " | first-frame grounding |"
    lines = [header, "|" + "---|" * (len(columns) + 2)]
    for task in tasks:
        cells = [f"{results[c][r][task]:.0%}" for c, r in columns]
        grounding = results.get("grounding", {}).get(task)
        lines.append(
            f"| {task} | " + " | ".join(cells) + f" | {'' if grounding is None else f'{grounding:.0%}'} |"
        )
    means = [f"**{np.mean([results[c][r][t] for t in tasks]):.0%}**" for c, r in columns]
    lines.append("| mean | " + " | ".join(means) + " | |")
    budget = (
        f"; A0's training time {results['train_budget_s'] / 60:.1f} min" if results["train_budget_s"] else ""
    )
    seeds = f"seeds {results['settings']['eval_seed']}+"
    lines.append(f"\n{results['episodes_per_cell']} episodes per cell ({seeds}){budget}.")
    other = {
        c: n for c, n in results.get("episodes_per_column", {}).items() if n != [results["episodes_per_cell"]]
    }
    for column, counts in other.items():
        lines.append(f"{column}: {'/'.join(map(str, counts))} episodes per cell.")
    if results.get("failures"):
        lines.append("\nWhy A0 episodes failed:\n")
        for cell, counts in results["failures"].items():
            if counts:
                lines.append(f"- {cell}: " + ", ".join(f"{n} {kind}" for kind, n in counts.items()))
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------- run
def train_a0_recipe(stage, settings: Settings, name: str, pointing: Path, demos: Path) -> str:
    """Pointing pretraining (``train/<name>_pointing``), then, with ``finetune_steps``, fine-tuning
    on the demonstrations (``train/<name>``); returns the column's checkpoint."""
    checkpoint = stage(
        f"train/{name}_pointing",
        train,
        settings,
        f"{name}_pointing",
        pointing,
        a0_arguments(),
        settings.pointing_steps,
    )["checkpoint"]
    if settings.finetune_steps:
        checkpoint = stage(
            f"train/{name}",
            train,
            settings,
            name,
            demos,
            finetune_arguments(checkpoint),
            settings.finetune_steps,
        )["checkpoint"]
    return checkpoint


def run(settings: Settings, results_path: Path | None = None, update_results: bool = False) -> dict:
    from tqdm.auto import tqdm

    work = settings.work_dir
    work.mkdir(parents=True, exist_ok=True)
    state = StageState(work / "state.json")
    data = work / "data"
    needs_a0 = any(c in settings.columns for c in ("a0", "a0_both_robots"))
    plan = _stage_count(settings, needs_a0)
    bar = tqdm(total=plan, desc="closed loop", unit="stage")

    def stage(name, function, *args, **kwargs):
        bar.set_postfix_str(name)
        result = state.run(name, function, *args, **kwargs)
        bar.update(1)
        return result

    if needs_a0 or any(c in settings.columns for c in ("diffusion", "act")):
        stage("record/panda", record_demos, settings, "panda", data / "demos_panda")
    checkpoints: dict[str, str] = {}
    if needs_a0:
        stage("pointing", write_pointing, settings, data / "pointing")
        if "a0" in settings.columns:  # a column not asked for is not trained
            checkpoints["a0"] = train_a0_recipe(
                stage, settings, "a0", data / "pointing", data / "demos_panda"
            )
        if "a0_both_robots" in settings.columns:
            # The same recipe on both robots' data: still scenes rendered with each arm, then (if
            # fine-tuning is on) both robots' demonstrations.
            stage(
                "pointing/both_robots",
                pointing_both_robots,
                settings,
                data / "pointing",
                data / "pointing_both",
            )
            if settings.finetune_steps:
                stage(
                    "record/both_robots", merge_demos, settings, settings.robots, data / "demos_both_robots"
                )
            checkpoints["a0_both_robots"] = train_a0_recipe(
                stage, settings, "a0_both_robots", data / "pointing_both", data / "demos_both_robots"
            )
        if "a0" in settings.columns:
            stage("grounding", measure_grounding, settings, checkpoints["a0"])
    logs = settings.work_dir / "logs"
    a0_seconds = training_seconds(
        logs / "train_a0_pointing.log", settings.batch_size, settings.pointing_steps
    )
    if settings.finetune_steps:
        a0_seconds += training_seconds(logs / "train_a0.log", settings.batch_size, settings.finetune_steps)
    budget = settings.baseline_budget_s if settings.baseline_budget_s is not None else a0_seconds
    baselines = [kind for kind in ("diffusion", "act") if kind in settings.columns]
    if baselines:
        stage("record/baselines", baseline_dataset, data / "demos_panda", data / "demos_panda_baselines")
    demos = data / "demos_panda_baselines"
    for kind in baselines:
        # One timed run per policy type: every task's share of the budget in steps.
        steps = stage(
            f"steps/{kind}",
            baseline_steps,
            settings,
            kind,
            demos,
            settings.tasks[0],
            budget / len(settings.tasks),
        )
        for task in settings.tasks:
            name = f"{kind}_{task}"
            arguments = [
                *BASELINE_ARGUMENTS[kind],
                *budget_schedule(kind, steps),
                f"--log_freq={BASELINE_LOG_FREQ}",
                f"--dataset.episodes={task_episodes(demos, task)}",
            ]
            checkpoints[name] = stage(f"train/{name}", train, settings, name, demos, arguments, steps)[
                "checkpoint"
            ]
    for column in settings.columns:
        robots = ("panda",) if column in ("diffusion", "act") else settings.robots
        for robot in robots:
            for task in settings.tasks:
                checkpoint = checkpoints.get(column) or checkpoints.get(f"{column}_{task}")
                cell = stage(
                    f"eval/{column}/{robot}/{task}", evaluate_cell, settings, column, robot, task, checkpoint
                )
                if column == "a0":
                    stage(
                        f"failures/a0/{robot}/{task}",
                        explain_failures,
                        settings,
                        column,
                        robot,
                        task,
                        checkpoint,
                        cell["successes"],
                    )
                    stage(f"gif/{robot}/{task}", write_gif, settings, checkpoint, robot, task)
    bar.close()
    results = results_json(settings, state, a0_seconds)
    (work / "closed_loop.json").write_text(json.dumps(results, indent=1))
    (work / "closed_loop.md").write_text(markdown_table(results, settings.tasks))
    if results_path is not None:
        if update_results and results_path.exists():
            results = merge_results(json.loads(results_path.read_text()), results)
        results_path.parent.mkdir(parents=True, exist_ok=True)
        results_path.write_text(json.dumps(results, indent=1))
        results_path.with_suffix(".md").write_text(markdown_table(results, settings.tasks))
    return results


def _stage_count(settings: Settings, needs_a0: bool) -> int:
    count = 1 if needs_a0 or any(c in settings.columns for c in ("diffusion", "act")) else 0
    finetune = 1 if settings.finetune_steps else 0
    count += 1 if needs_a0 else 0  # the pointing set
    if "a0" in settings.columns:
        count += 2 + finetune  # training (+ fine-tuning), grounding
    if "a0_both_robots" in settings.columns:
        count += 2 + 2 * finetune  # both robots' scenes, training (+ both robots' demos, fine-tuning)
    baselines = sum(c in settings.columns for c in ("diffusion", "act"))
    count += (1 + len(settings.tasks)) * baselines + (1 if baselines else 0)
    for column in settings.columns:
        cells = len(settings.tasks) * (1 if column in ("diffusion", "act") else len(settings.robots))
        count += cells * (3 if column == "a0" else 1)
    return count


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lerobot-a0-closed-loop", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--work-dir", required=True, type=Path, help="everything is written here; rerun to resume"
    )
    parser.add_argument(
        "--results",
        type=Path,
        default=None,
        help="also write the JSON (and a .md table) here, e.g. benchmarks/results/closed_loop.json",
    )
    parser.add_argument(
        "--update-results",
        action="store_true",
        help="replace only this run's columns in the existing --results file and keep the others",
    )
    parser.add_argument("--columns", nargs="+", default=list(DEFAULT_COLUMNS), choices=COLUMNS)
    parser.add_argument("--tasks", nargs="+", default=list(TASK_NAMES), choices=TASK_NAMES)
    parser.add_argument("--robots", nargs="+", default=list(ROBOT_NAMES), choices=ROBOT_NAMES)
    defaults = Settings(work_dir=Path("."))
    for name in (
        "demo_seeds",
        "pointing_scenes",
        "replan_scenes",
        "pointing_steps",
        "finetune_steps",
        "episodes",
        "eval_seed",
        "grounding_scenes",
        "episode_length",
        "save_freq",
        "batch_size",
    ):
        parser.add_argument(f"--{name.replace('_', '-')}", type=int, default=getattr(defaults, name))
    parser.add_argument(
        "--baseline-episodes",
        type=int,
        default=None,
        help="evaluation episodes per diffusion / ACT cell (default: --episodes)",
    )
    parser.add_argument(
        "--baseline-budget-s",
        type=float,
        default=None,
        help="training seconds per baseline type, all tasks together (default: A0's training time)",
    )
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO, format="%(message)s", force=True
    )  # LeRobot's import set a handler
    settings = Settings(
        **{
            k: (tuple(v) if isinstance(v, list) else v)
            for k, v in vars(args).items()
            if k not in ("results", "update_results")
        }
    )
    if settings.robots[0] != "panda":
        parser.error(
            "--robots must start with panda: A0 and the baselines are trained on Panda demonstrations."
        )
    if args.update_results and args.results is None:
        parser.error("--update-results needs --results: the file whose other columns are kept.")
    results = run(settings, args.results, args.update_results)
    print(markdown_table(results, settings.tasks))
    return 0


if __name__ == "__main__":
    sys.exit(main())
