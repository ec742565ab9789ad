"""`lerobot-a0-metaworld`: labelled scenes, lerobot-eval's per-task results by name, the results
schema and table, resume, and (slow) every column end to end on one task."""

import json

import numpy as np
import pytest

from lerobot_a0.benchmarks.metaworld.run import (
    PUBLISHED,
    Settings,
    build_results,
    checkpoint_every,
    main,
    per_task_successes,
    results_table,
    run,
)
from lerobot_a0.benchmarks.metaworld.scenes import REWORDINGS, scene_instruction


def test_scene_instructions_are_lerobots_description_or_a_rewording():
    assert scene_instruction("push-v3", 0) == "Push the puck to a goal"
    assert scene_instruction("push-v3", 2) == "Can you push the puck to a goal?"
    assert len({scene_instruction("drawer-open-v3", seed) for seed in range(10)}) == len(REWORDINGS)


def _eval_info(settings, outcomes):
    """lerobot-eval's ``per_task`` for ``outcomes`` {task: [success per episode]}."""
    from lerobot_a0.metaworld.tasks import resolve_tasks

    ids: dict[str, int] = {}
    entries = []
    for group, task in resolve_tasks(settings.tasks):
        entries.append(
            {"task_group": group, "task_id": ids.get(group, 0), "metrics": {"successes": outcomes[task]}}
        )
        ids[group] = ids.get(group, 0) + 1
    return {"per_task": entries}


def test_results_name_tasks_average_groups_and_quote_the_published_rows(tmp_path):
    settings = Settings(
        work_dir=tmp_path, tasks="push-v3,reach-v3,door-open-v3", episodes=2, columns=("oracle",)
    )
    outcomes = {"push-v3": [True, False], "reach-v3": [True, True], "door-open-v3": [False, False]}
    successes = per_task_successes(_eval_info(settings, outcomes), settings.tasks, settings.eval_seed)
    assert successes["push-v3"] == {"5000": True, "5001": False}
    assert settings.group_tasks() == {"hard": ["push-v3"], "easy": ["reach-v3", "door-open-v3"]}
    by_group = {
        f"eval_oracle_{group}": {task: successes[task] for task in tasks}
        for group, tasks in settings.group_tasks().items()
    }
    results = build_results(settings, by_group)
    assert results["columns"]["oracle"] == {"push-v3": 0.5, "reach-v3": 1.0, "door-open-v3": 0.0}
    groups = results["groups"]["oracle"]
    assert groups["hard"] == 0.5 and groups["easy"] == 0.5 and groups["medium"] is None
    assert groups["mt50"] == pytest.approx(0.5)
    assert results["published"]["SmolVLA (2.25B)"]["mt50"] == pytest.approx(
        PUBLISHED["SmolVLA (2.25B)"]["mt50"] / 100
    )
    assert results["episodes_per_task"] == 2 and results["eval_seeds"] == [5000, 5001]
    table = results_table(results)
    assert "| mt50 | 50% | 10.5% (published)" in table and "| door-open-v3 | 0% |" in table


def test_the_command_refuses_scene_seeds_that_are_evaluated_on(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--work-dir", str(tmp_path), "--scene-seed", "5003", "--eval-seed", "5000"])
    assert "--scene-seed overlaps the evaluation seeds" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--work-dir", str(tmp_path), "--tasks", "push-v2"])
    assert "Meta-World 3 names end in -v3" in capsys.readouterr().err


def test_a0_training_runs_are_reported_one_by_one_with_their_mean_and_minimum(tmp_path):
    settings = Settings(
        work_dir=tmp_path, tasks="push-v3,reach-v3", episodes=2, columns=("a0",), a0_seeds=(1000, 7)
    )
    assert settings.a0_runs() == {"a0": 1000, "a0_seed7": 7} and settings.trained_runs() == ["a0", "a0_seed7"]
    outcomes = {
        "a0": {"push-v3": [True, True], "reach-v3": [True, False]},
        "a0_seed7": {"push-v3": [False, False], "reach-v3": [True, True]},
    }
    stages = {
        f"eval_{run}_{group}": {
            task: {str(settings.eval_seed + i): s for i, s in enumerate(outcomes[run][task])}
            for task in tasks
        }
        for run in outcomes
        for group, tasks in settings.group_tasks().items()
    }
    results = build_results(settings, stages)
    assert results["columns"]["a0"] == {"push-v3": 1.0, "reach-v3": 0.5}  # the column is the first run
    spread = results["a0_runs"]
    assert [run["seed"] for run in spread["runs"]] == [1000, 7]
    assert [run["groups"]["mt50"] for run in spread["runs"]] == [0.75, 0.5]
    assert spread["mean"]["mt50"] == pytest.approx(0.625) and spread["min"]["hard"] == 0.0
    assert spread["mean"]["medium"] is None  # no medium task was run
    table = results_table(results)
    assert "| seed 7 | 100% |  | 0% |  | 50% |" in table and "| min | 50% |  | 0% |  | 50% |" in table
    assert "| A0 training run | easy |" in table
    # A spread measured on other seeds than the columns' names them.
    results["a0_runs"]["eval_seeds"] = [3000, 3002]
    assert "| A0 training run (seeds 3000-3002) | easy |" in results_table(results)


def test_the_command_refuses_a_repeated_training_seed(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--work-dir", str(tmp_path), "--a0-seeds", "1000", "1000"])
    assert "--a0-seeds repeats a seed" in capsys.readouterr().err


pytest.importorskip("metaworld", reason="Meta-World is not installed (pip install -e '.[metaworld]')")


def test_scenes_are_labelled_one_frame_episodes_and_a_rerun_resumes(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_a0.benchmarks.metaworld.scenes import write_scenes
    from lerobot_a0.data.contract import WAYPOINTS

    summary = write_scenes(
        tmp_path / "scenes", ["reach-v3"], 2, seed_start=100, observation_size=64, progress=False
    )
    assert summary.written == 2
    again = write_scenes(
        tmp_path / "scenes",
        ["reach-v3", "push-v3"],
        2,
        seed_start=100,
        observation_size=64,
        resume=True,
        progress=False,
    )
    assert again.skipped_existing == 2 and again.written == 2
    dataset = LeRobotDataset("lerobot_a0/metaworld_scenes", root=tmp_path / "scenes")
    assert dataset.meta.total_episodes == 4
    sample = dataset[3]
    assert sample[WAYPOINTS].shape == (5, 2) and sample["observation.images.top"].shape == (3, 64, 64)
    assert np.ptp(sample[WAYPOINTS].numpy(), axis=0).max() > 0.05  # push-v3: the path goes somewhere
    with pytest.raises(FileExistsError, match="already exists"):
        write_scenes(tmp_path / "scenes", ["reach-v3"], 1, seed_start=100, progress=False)


@pytest.mark.slow
def test_every_column_runs_end_to_end_on_one_task_and_resumes(tmp_path):
    settings = Settings(
        work_dir=tmp_path / "work",
        tasks="door-close-v3",
        scenes=4,
        episodes=1,
        steps=10,
        batch_size=4,
        observation_size=64,
        demonstrations=2,
        demonstration_size=32,
    )
    results = run(settings, tmp_path / "metaworld.json")
    written = json.loads((tmp_path / "metaworld.json").read_text())
    assert set(written) >= {"columns", "groups", "published", "episodes_per_task", "train_budget_s"}
    assert (
        set(written["columns"]) == {"oracle", "a0", "diffusion"}
        and written["columns"]["oracle"]["door-close-v3"] == 1.0
    )
    for column in ("a0", "diffusion"):
        assert 0.0 <= written["columns"][column]["door-close-v3"] <= 1.0
        assert written["train_budget_s"][column] > 0 and written["loss_curve"][column]
    assert written["demonstrations"]["episodes"] == 2 and written["train_steps"]["diffusion"] >= 1
    assert (tmp_path / "metaworld.md").read_text().startswith("| group | oracle | a0 | diffusion |")
    assert written["gifs"]["oracle"] == {"easy": "gifs/oracle/easy.gif"}
    assert (settings.work_dir / "gifs" / "oracle" / "easy.gif").stat().st_size > 1000
    state = json.loads((settings.work_dir / "state.json").read_text())
    stages = {"scenes", "train_a0", "demonstrations", "train_diffusion", "failures_a0"}
    assert stages | {f"eval_{column}_easy" for column in ("oracle", "a0", "diffusion")} <= set(state)
    failed = sorted(
        seed for seed, success in written["episodes"]["a0"]["door-close-v3"].items() if not success
    )
    reasons = written["failure_reasons"].get("a0", {}).get("door-close-v3", {})
    assert sorted(reasons) == failed and all(
        isinstance(reason, str) and reason for reason in reasons.values()
    )
    assert run(settings, tmp_path / "metaworld.json") == results  # every stage done: nothing reruns


def test_a_short_training_run_still_checkpoints_four_times():
    # The diffusion's budget gave 319 steps, under the 500-step interval: it had only its last checkpoint.
    assert checkpoint_every(319) == 79 and checkpoint_every(2000) == 500 and checkpoint_every(3) == 1
