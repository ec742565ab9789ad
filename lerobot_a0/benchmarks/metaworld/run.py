"""`lerobot-a0-metaworld`: A0 on Meta-World MT50 through LeRobot's env, trained without robot actions.

Stages (resumable: ``<work-dir>/state.json`` keeps each finished one; a killed training resumes
from its last checkpoint and the scene writer from its last complete scene):

1. ``scenes``: ``--scenes`` labelled still scenes per task (`scenes`, seeds from ``--scene-seed``);
2. ``train_a0``: ``lerobot-train --policy.type=a0`` on them (``--preset``, ``--steps``), and
   ``train_a0_seed<s>`` for every further seed of ``--a0-seeds`` (the spread over training runs);
3. ``demonstrations``: the expert's demonstrations, with actions, of the first ``--demonstrations``
   of those scenes per task (`demonstrations`), at ``--demonstration-size`` px;
4. ``train_diffusion``: LeRobot's ``diffusion`` on them, multi-task, for A0's training time (its
   steps from a short probe of its step time, `lerobot_a0.benchmarks.budget`);
5. ``eval_<column>_<group>``: one ``lerobot-eval`` per column and difficulty group, the same seeds
   (``--eval-seed`` ..., never a scene's), so an interrupted evaluation keeps its finished groups:
   ``oracle`` (the expert's waypoints through the ``mocap_gripper`` planner: the ceiling of the
   representation), ``a0`` (the checkpoint's own waypoints through the same planner) and
   ``diffusion`` (its actions, from LeRobot's start pose as it was trained, at its frame size);
6. ``failures_a0``: the reason of every failed A0 episode.

Writes ``--results`` (JSON: per-task rates per column, the groups' means, the published MT50 rows,
the episodes and the training time) and its markdown table beside it, and one GIF per group and
column under ``<work-dir>/gifs/`` (an episode of the group's first task that succeeded).

    lerobot-a0-metaworld --work-dir outputs/metaworld --tasks mt50 --scenes 40 --episodes 2
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_a0.benchmarks.baselines import diffusion_arguments
from lerobot_a0.benchmarks.budget import budget_schedule, steps_in_budget
from lerobot_a0.benchmarks.commands import executable, run_command
from lerobot_a0.benchmarks.report import loss_table, percent, write_results
from lerobot_a0.benchmarks.stages import Stage, StageState, run_stages
from lerobot_a0.benchmarks.training import metrics_path, train, training_seconds
from lerobot_a0.metaworld.tasks import GROUPS, MT50, resolve_tasks, tasks_by_group

logger = logging.getLogger(__name__)

CONFIGS = Path(__file__).resolve().parents[3] / "configs"
COLUMNS = ("oracle", "a0", "diffusion")
TRAINED = ("a0", "diffusion")
SAVE_EVERY = 500  # training steps between checkpoints: an interrupted run resumes from the last
A0_LOG_FREQ = 100  # the preset's
FIRST_SEED = 1000  # lerobot-train's default seed: the A0 column's first training run
DIFFUSION_LOG_FREQ = 20
# SmolVLA paper (arXiv 2506.01844), Table 2: MT50 success (%), trained on demonstrations with actions.
PUBLISHED = {
    "Diffusion Policy": {"easy": 23.1, "medium": 10.7, "hard": 1.9, "very_hard": 6.1, "mt50": 10.5},
    "pi0 (3.5B)": {"easy": 71.8, "medium": 48.2, "hard": 41.7, "very_hard": 30.0, "mt50": 47.9},
    "SmolVLA (0.45B)": {"easy": 82.5, "medium": 41.8, "hard": 45.0, "very_hard": 60.0, "mt50": 57.3},
    "SmolVLA (2.25B)": {"easy": 87.1, "medium": 51.8, "hard": 70.0, "very_hard": 64.0, "mt50": 68.2},
}


def log_freq(steps: int, every: int = A0_LOG_FREQ) -> int:
    """Steps between logged windows: ``every``, or a few windows for a short run (the diffusion's
    budget is A0's logged step time)."""
    return max(1, min(every, steps // 4))


@dataclass(frozen=True)
class Settings:
    work_dir: Path
    tasks: str = MT50
    scenes: int = 40
    scene_seed: int = 100_000
    episodes: int = 10
    eval_seed: int = 5_000
    preset: str = "a0_metaworld"
    steps: int = 2000
    batch_size: int = 64
    observation_size: int = 224
    demonstrations: int | None = None  # per task; None: one per scene
    demonstration_size: int = 96  # A0's model input size (a0_metaworld preset)
    a0_seeds: tuple[int, ...] = (FIRST_SEED,)  # one A0 training run per seed, on the same scenes
    columns: tuple[str, ...] = COLUMNS

    def a0_runs(self) -> dict[str, int]:
        """Each A0 training run's name (of its stages, folders and logs) and seed, where a column
        needs them (the diffusion's budget is A0's time). The first run is the ``a0`` column (its
        failures explained, its GIFs); the others measure the spread."""
        if not set(TRAINED) & set(self.columns):
            return {}
        return {("a0" if i == 0 else f"a0_seed{seed}"): seed for i, seed in enumerate(self.a0_seeds)}

    def trained_runs(self) -> list[str]:
        """The names of every training run the columns asked for need."""
        return [*self.a0_runs(), *(["diffusion"] if "diffusion" in self.columns else [])]

    @property
    def demonstrations_per_task(self) -> int:
        return self.scenes if self.demonstrations is None else self.demonstrations

    def log(self, name: str) -> Path:
        return self.work_dir / "logs" / f"{name}.log"

    def task_names(self) -> list[str]:
        return [task for _, task in resolve_tasks(self.tasks)]

    def group_tasks(self) -> dict[str, list[str]]:
        """The tasks asked for, by difficulty group, in LeRobot's order."""
        return tasks_by_group(self.tasks)


# ------------------------------------------------------------------------------------------ stages
def write_scenes_stage(settings: Settings) -> dict:
    from lerobot_a0.benchmarks.metaworld.scenes import write_scenes

    summary = write_scenes(
        settings.work_dir / "scenes",
        settings.task_names(),
        settings.scenes,
        seed_start=settings.scene_seed,
        observation_size=settings.observation_size,
        resume=True,
    )
    if summary.failed:
        raise RuntimeError(f"Some scenes could not be labelled:\n{summary}")
    return {
        "dataset": str(settings.work_dir / "scenes"),
        "scenes": settings.scenes * len(settings.task_names()),
    }


def checkpoint_every(steps: int) -> int:
    """Steps between a run's checkpoints: every `SAVE_EVERY`, and at least four times a run, so that
    a short run (the diffusion's budget gave 319 steps) killed half-way resumes from its middle."""
    return min(SAVE_EVERY, max(1, steps // 4))


def train_a0_stage(settings: Settings, scenes: dict, run: str = "a0", seed: int = FIRST_SEED) -> dict:
    return train(
        settings.work_dir / "train" / run,
        Path(scenes["dataset"]),
        [
            f"--config_path={CONFIGS / f'{settings.preset}.json'}",
            "--policy.previous_frame_source=stored",
            "--policy.planner=mocap_gripper",
            f"--log_freq={log_freq(settings.steps)}",
            f"--seed={seed}",
        ],
        settings.steps,
        batch_size=settings.batch_size,
        save_freq=checkpoint_every(settings.steps),
        log=settings.log(f"train_{run}"),
    )


def write_demonstrations_stage(settings: Settings) -> dict:
    from lerobot_a0.benchmarks.metaworld.demonstrations import write_demonstrations

    output = settings.work_dir / "demonstrations"
    summary = write_demonstrations(
        output,
        settings.task_names(),
        settings.demonstrations_per_task,
        seed_start=settings.scene_seed,
        observation_size=settings.demonstration_size,
        resume=True,
    )
    logger.info("Meta-World demonstrations: %s", summary)
    return {
        "dataset": str(output),
        "episodes": summary.written + summary.skipped_existing,
        "expert_failures": dict(summary.failed),
    }


def budget_seconds(settings: Settings, name: str, steps: int) -> float:
    """The training time a run was given: its steps at its median logged step time, startup not
    counted. For the diffusion, at the step time of its probe on idle cores, which set its steps:
    its own run may share the cores with another job."""
    log = settings.log("speed_diffusion" if name == "diffusion" else f"train_{name}")
    return training_seconds(metrics_path(log), settings.batch_size, steps)


def train_diffusion_stage(settings: Settings, demonstrations: dict) -> dict:
    """LeRobot's diffusion on the demonstrations for the seconds A0's training took (its median
    logged step time, startup not counted, on both sides)."""
    dataset = Path(demonstrations["dataset"])
    budget = budget_seconds(settings, "a0", settings.steps)
    if budget <= 0:
        raise RuntimeError(f"A0's training logged no step time ({settings.log('train_a0')}): no budget.")
    arguments = diffusion_arguments(settings.demonstration_size)
    steps = steps_in_budget(
        "diffusion", dataset, arguments, budget, batch_size=settings.batch_size, work_dir=settings.work_dir
    )
    result = train(
        settings.work_dir / "train" / "diffusion",
        dataset,
        [
            *arguments,
            *budget_schedule("diffusion", steps),
            f"--log_freq={log_freq(steps, DIFFUSION_LOG_FREQ)}",
        ],
        steps,
        batch_size=settings.batch_size,
        save_freq=checkpoint_every(steps),
        log=settings.log("train_diffusion"),
    )
    return {**result, "budget_s": round(budget, 1)}


def column_arguments(settings: Settings, column: str, checkpoint: str | None) -> list[str]:
    """``lerobot-eval``'s env and policy arguments for ``column``."""
    if column == "diffusion":  # from LeRobot's start pose and at the frame size it was trained on
        return [
            "--env.type=a0_metaworld",
            "--env.park_hand=false",
            f"--env.observation_size={settings.demonstration_size}",
            f"--policy.path={checkpoint}",
        ]
    policy = (
        ["--env.type=a0_metaworld_oracle", "--policy.type=a0_oracle", "--policy.push_to_hub=false"]
        if column == "oracle"
        else ["--env.type=a0_metaworld", f"--policy.path={checkpoint}"]
    )
    return [
        *policy,
        "--policy.planner=mocap_gripper",
        '--policy.planner_kwargs={"on_failure": "hold"}',  # a contact on the sky fails its episode
        f"--env.observation_size={settings.observation_size}",
    ]


def evaluate_column(
    settings: Settings, column: str, checkpoint: str | None, group: str, run: str | None = None
) -> dict:
    """One ``lerobot-eval`` of ``column`` (its training ``run``, default the column's own) over
    ``group``'s tasks; per-task success per seed."""
    run = run or column
    tasks = ",".join(settings.group_tasks()[group])
    output = settings.work_dir / "eval" / run / group
    if output.exists():
        shutil.rmtree(output)
    run_command(
        [
            executable("lerobot-eval"),
            *column_arguments(settings, column, checkpoint),
            f"--env.task={tasks}",
            f"--eval.n_episodes={settings.episodes}",
            "--eval.batch_size=1",
            "--eval.use_async_envs=false",
            "--policy.device=cpu",
            f"--seed={settings.eval_seed}",
            f"--output_dir={output}",
        ],
        settings.log(f"eval_{run}_{group}"),
    )
    return per_task_successes(json.loads((output / "eval_info.json").read_text()), tasks, settings.eval_seed)


def per_task_successes(info: dict, tasks: str, eval_seed: int) -> dict[str, dict[str, bool]]:
    """lerobot-eval's ``per_task`` entries ({task_group, task_id}) of a run over ``tasks`` (its
    ``--env.task``) by task name, episode i on seed ``eval_seed + i`` (batch size 1)."""
    names = {
        (group, index): task
        for group, group_tasks in tasks_by_group(tasks).items()
        for index, task in enumerate(group_tasks)
    }
    return {
        names[(entry["task_group"], entry["task_id"])]: {
            str(eval_seed + i): bool(s) for i, s in enumerate(entry["metrics"]["successes"])
        }
        for entry in info["per_task"]
    }


def failures_stage(settings: Settings, done: dict) -> dict:
    """The reason of every failed A0 episode (`failures.explain_failures`)."""
    from lerobot_a0.benchmarks.metaworld.failures import explain_failures

    oracle = column_episodes(settings, done, "oracle") if "oracle" in settings.columns else None
    return explain_failures(
        done["train_a0"]["checkpoint"],
        column_episodes(settings, done, "a0"),
        oracle,
        settings.observation_size,
    )


# ------------------------------------------------------------------------------------------ results
def group_rates(rates: dict[str, float], settings: Settings) -> dict[str, float | None]:
    """Each group's mean over its tasks that were run, and MT50's over all of them."""
    tasks = settings.group_tasks()
    means: dict[str, float | None] = {}
    for group in GROUPS:
        measured = [rates[task] for task in tasks.get(group, []) if task in rates]
        means[group] = float(np.mean(measured)) if measured else None
    means[MT50] = float(np.mean(list(rates.values()))) if rates else None
    return means


def column_episodes(settings: Settings, results: dict, column: str) -> dict[str, dict[str, bool]]:
    """Every group's evaluation of ``column`` in one {task: {seed: success}}."""
    return {
        task: seeds
        for group in settings.group_tasks()
        for task, seeds in results[f"eval_{column}_{group}"].items()
    }


def task_rates(episodes: dict[str, dict[str, bool]]) -> dict[str, float]:
    return {task: float(np.mean(list(seeds.values()))) for task, seeds in episodes.items()}


def a0_spread(settings: Settings, results: dict) -> dict:
    """Every A0 training run's group rates, with their mean and minimum per group."""
    runs = [
        {"seed": seed, "groups": group_rates(task_rates(column_episodes(settings, results, run)), settings)}
        for run, seed in settings.a0_runs().items()
    ]
    summary = {}
    for name, reduce in (("mean", np.mean), ("min", np.min)):
        summary[name] = {
            group: float(reduce(values))
            if None not in (values := [r["groups"][group] for r in runs])
            else None
            for group in (*GROUPS, MT50)
        }
    return {"runs": runs, **summary}


def build_results(settings: Settings, results: dict) -> dict:
    episodes = {column: column_episodes(settings, results, column) for column in settings.columns}
    columns = {column: task_rates(episodes[column]) for column in settings.columns}
    from lerobot_a0.benchmarks.metaworld.failures import failure_kinds

    training = {run: results[f"train_{run}"] for run in settings.trained_runs() if f"train_{run}" in results}
    reasons = results.get("failures_a0") or {}
    return {
        "columns": columns,
        "groups": {column: group_rates(rates, settings) for column, rates in columns.items()},
        "episodes": episodes,
        "published": {name: {g: v / 100 for g, v in row.items()} for name, row in PUBLISHED.items()},
        "episodes_per_task": settings.episodes,
        "eval_seeds": [settings.eval_seed, settings.eval_seed + settings.episodes - 1],
        "a0_runs": a0_spread(settings, results) if "a0" in settings.columns else {},
        "failure_reasons": {"a0": reasons} if reasons else {},
        "failure_kinds": {"a0": failure_kinds(reasons)} if reasons else {},
        "train_budget_s": {
            name: round(budget_seconds(settings, name, trained["steps"]), 1)
            for name, trained in training.items()
        },
        "train_wall_s": {name: trained["seconds"] for name, trained in training.items()},
        "train_steps": {name: trained["steps"] for name, trained in training.items()},
        "loss_curve": {name: trained["loss_curve"] for name, trained in training.items()},
        "demonstrations": {key: results["demonstrations"][key] for key in ("episodes", "expert_failures")}
        if "demonstrations" in results
        else {},
        "settings": {
            "tasks": settings.tasks,
            "scenes_per_task": settings.scenes,
            "scene_seeds": [settings.scene_seed, settings.scene_seed + settings.scenes - 1],
            "preset": settings.preset,
            "steps": settings.steps,
            "batch_size": settings.batch_size,
            "observation_size": settings.observation_size,
            "demonstrations_per_task": settings.demonstrations_per_task,
            "demonstration_size": settings.demonstration_size,
            "a0_seeds": list(settings.a0_seeds),
            "columns": list(settings.columns),
        },
    }


def results_table(results: dict) -> str:
    columns = list(results["columns"])
    lines = [
        "| group | " + " | ".join(columns) + " | " + " | ".join(results["published"]) + " |",
        "|---|" + "---|" * (len(columns) + len(results["published"])),
    ]
    for group in (*GROUPS, MT50):
        ours = [percent(results["groups"][c][group]) for c in columns]
        published = [f"{row[group]:.1%} (published)" for row in results["published"].values()]
        lines.append(f"| {group} | " + " | ".join(ours + published) + " |")
    lines += ["", "| task | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
    for task in results["columns"][columns[0]]:
        lines.append(
            f"| {task} | " + " | ".join(percent(results["columns"][c].get(task)) for c in columns) + " |"
        )
    table = "\n".join(lines) + "\n" + runs_table(results.get("a0_runs") or {})
    curves = results.get("loss_curve", {})
    return table + "\n" + loss_table(curves) if any(curves.values()) else table


def runs_table(spread: dict) -> str:
    """The A0 column's training runs by group, with their mean and minimum ("" for a single run)."""
    if len(spread.get("runs", [])) < 2:
        return ""
    groups = (*GROUPS, MT50)
    # A spread measured on other episodes than the columns' says on which.
    seeds = spread.get("eval_seeds")
    header = f"A0 training run (seeds {seeds[0]}-{seeds[1]})" if seeds else "A0 training run"
    lines = ["", f"| {header} | " + " | ".join(groups) + " |", "|---|" + "---|" * len(groups)]
    rows = [(f"seed {run['seed']}", run["groups"]) for run in spread["runs"]]
    for name, rates in [*rows, ("mean", spread["mean"]), ("min", spread["min"])]:
        lines.append(f"| {name} | " + " | ".join(percent(rates[group]) for group in groups) + " |")
    return "\n".join(lines) + "\n"


def run(settings: Settings, results_path: Path) -> dict:
    state = StageState(settings.work_dir / "state.json", label="metaworld")
    stages = []
    a0_runs = settings.a0_runs()
    if a0_runs:  # the diffusion's budget is A0's training time
        stages.append(Stage("scenes", lambda _: write_scenes_stage(settings)))
        stages += [
            Stage(
                f"train_{run}",
                lambda done, run=run, seed=seed: train_a0_stage(settings, done["scenes"], run, seed),
            )
            for run, seed in a0_runs.items()
        ]
    if "diffusion" in settings.columns:
        stages += [
            Stage("demonstrations", lambda _: write_demonstrations_stage(settings)),
            Stage("train_diffusion", lambda done: train_diffusion_stage(settings, done["demonstrations"])),
        ]
    for column in settings.columns:
        for run in a0_runs if column == "a0" else [column]:
            stages += [
                Stage(
                    f"eval_{run}_{group}",
                    lambda done, column=column, run=run, group=group: evaluate_column(
                        settings, column, (done.get(f"train_{run}") or {}).get("checkpoint"), group, run
                    ),
                )
                for group in settings.group_tasks()
            ]
    if "a0" in settings.columns:
        stages.append(Stage("failures_a0", lambda done: failures_stage(settings, done)))
    results = build_results(settings, run_stages(stages, state, "Meta-World"))
    results["gifs"] = {column: column_gifs(settings, column, results) for column in settings.columns}
    write_results(results, results_path, results_table(results))
    return results


def column_gifs(settings: Settings, column: str, results: dict) -> dict[str, str]:
    """``<work-dir>/gifs/<column>/<group>.gif``, named relative to the work dir."""
    from lerobot_a0.benchmarks.metaworld.pictures import group_gif

    written = {}
    for group, tasks in settings.group_tasks().items():
        gif = group_gif(
            settings.work_dir / "eval" / column / group,
            group,
            tasks,
            results["episodes"][column],
            settings.work_dir / "gifs" / column / f"{group}.gif",
        )
        if gif is not None:
            written[group] = gif
    return {group: str(Path(path).relative_to(settings.work_dir)) for group, path in written.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lerobot-a0-metaworld", description=__doc__.split("\n\n")[0])
    parser.add_argument("--work-dir", type=Path, required=True)
    parser.add_argument("--results", type=Path, default=Path("benchmarks/results/metaworld.json"))
    parser.add_argument("--tasks", default=MT50, help="a task, a group, mt50, or a comma-separated list")
    parser.add_argument("--columns", nargs="+", choices=COLUMNS, default=list(COLUMNS))
    parser.add_argument("--scenes", type=int, default=40, help="labelled scenes per task")
    parser.add_argument("--scene-seed", type=int, default=100_000)
    parser.add_argument("--episodes", type=int, default=10, help="evaluation episodes per task")
    parser.add_argument("--eval-seed", type=int, default=5_000)
    parser.add_argument("--preset", default="a0_metaworld", help="a config in configs/")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--observation-size", type=int, default=224)
    parser.add_argument(
        "--demonstrations", type=int, default=None, help="expert demonstrations per task (default: --scenes)"
    )
    parser.add_argument("--demonstration-size", type=int, default=96, help="their frames' side (px)")
    parser.add_argument(
        "--a0-seeds", type=int, nargs="+", default=[FIRST_SEED], help="one A0 training run per seed"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        resolve_tasks(args.tasks)
    except ValueError as err:
        parser.error(str(err))
    if len(set(args.a0_seeds)) < len(args.a0_seeds):
        parser.error(f"--a0-seeds repeats a seed ({args.a0_seeds}): each run needs its own.")
    scene_seeds = max(args.scenes, args.demonstrations or 0)  # demonstrations play the scenes' seeds
    if args.scene_seed <= args.eval_seed + args.episodes and args.scene_seed + scene_seeds > args.eval_seed:
        parser.error("--scene-seed overlaps the evaluation seeds: the scenes must not be evaluated on.")
    settings = Settings(
        work_dir=args.work_dir,
        tasks=args.tasks,
        scenes=args.scenes,
        scene_seed=args.scene_seed,
        episodes=args.episodes,
        eval_seed=args.eval_seed,
        preset=args.preset,
        steps=args.steps,
        batch_size=args.batch_size,
        observation_size=args.observation_size,
        demonstrations=args.demonstrations,
        demonstration_size=args.demonstration_size,
        a0_seeds=tuple(args.a0_seeds),
        columns=tuple(args.columns),
    )
    results = run(settings, args.results)
    print(results_table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
