"""lerobot-a0-closed-loop: resumable stages, the results' schema, and a tiny end-to-end run."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lerobot_a0.benchmarks.stages import StageState
from lerobot_a0.benchmarks.tabletop.results import markdown_table, merge_results, results_json
from lerobot_a0.benchmarks.tabletop.settings import COLUMNS, Settings
from lerobot_a0.benchmarks.training import metrics_path, training_seconds

TASKS = ("place_object", "open_drawer", "press_button", "wipe_board")


def test_a_finished_stage_is_not_run_again(tmp_path):
    calls = []

    def stage(value):
        calls.append(value)
        return {"value": value}

    state = StageState(tmp_path / "state.json")
    assert state.run("record/panda", stage, 1) == {"value": 1}
    resumed = StageState(tmp_path / "state.json")  # a new process reads what the last one finished
    assert resumed.done("record/panda") and not resumed.done("train/a0")
    assert resumed.run("record/panda", stage, 2) == {"value": 1}
    assert calls == [1]
    assert resumed.seconds("record/panda") >= 0.0


def test_an_interrupted_stage_leaves_no_result(tmp_path):
    state = StageState(tmp_path / "state.json")

    def interrupted():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        state.run("train/a0", interrupted)
    assert not StageState(tmp_path / "state.json").done("train/a0")


def _finished_state(tmp_path, settings):
    state = StageState(tmp_path / "state.json")
    for column in settings.columns:
        for robot in ("panda",) if column in ("diffusion", "act") else settings.robots:
            for k, task in enumerate(settings.tasks):
                rate = (k + 1) / 4
                state.results[f"eval/{column}/{robot}/{task}"] = {
                    "success_rate": rate,
                    "successes": {"1000": True},
                }
    state.results["grounding"] = {t: {"hit_rate": 0.9, "hits": 9, "scenes": 10} for t in settings.tasks}
    state.results["failures/a0/panda/wipe_board"] = {
        "1001": "wrong object: the contact point is off the named object",
        "1002": "IK infeasible (pose 3)",
    }
    return state


def test_results_follow_the_issue_schema(tmp_path):
    settings = Settings(work_dir=tmp_path, columns=COLUMNS, finetune_steps=1500)
    results = results_json(settings, _finished_state(tmp_path, settings), train_budget_s=3600.0)
    for column in ("a0", "oracle", "a0_both_robots"):
        assert set(results[column]) == {"panda", "kinova_gen3"}
        assert set(results[column]["panda"]) == set(TASKS)
    for column in ("diffusion", "act"):
        assert set(results[column]) == {"panda"}  # trained and evaluated on the Panda only
    assert all(0.0 <= v <= 1.0 for c in COLUMNS for r in results[c].values() for v in r.values())
    assert results["episodes_per_cell"] == 50 and results["train_budget_s"] == 3600.0
    assert results["grounding"] == dict.fromkeys(TASKS, 0.9)
    assert results["failures"]["panda/wipe_board"] == {"wrong object": 1, "IK infeasible": 1}
    json.dumps(results)  # serialisable
    table = markdown_table(results, settings.tasks)
    assert "| place_object | 25% | 25% |" in table and "first-frame grounding" in table
    assert "panda/wipe_board: 1 wrong object, 1 IK infeasible" in table


def test_unfinished_columns_are_left_out_of_the_results(tmp_path):
    settings = Settings(work_dir=tmp_path, columns=COLUMNS, finetune_steps=1500)
    state = _finished_state(tmp_path, settings)
    del state.results["eval/a0/kinova_gen3/open_drawer"]
    assert set(results_json(settings, state, 0.0)["a0"]) == {"panda"}


def test_merging_replaces_only_the_rerun_columns(tmp_path):
    full = Settings(work_dir=tmp_path / "full", columns=COLUMNS)
    previous = results_json(full, _finished_state(tmp_path / "full", full), train_budget_s=1480.0)
    previous["stage_seconds"] = {"pointing": 800.0, "train/a0_pointing": 1500.0, "train/act_wipe_board": 9.0}
    rerun = Settings(work_dir=tmp_path / "rerun", columns=("a0_both_robots", "act"), baseline_episodes=10)
    (tmp_path / "rerun").mkdir()
    state = StageState(tmp_path / "rerun" / "state.json")
    for robot in ("panda", "kinova_gen3"):
        for task in TASKS:
            state.results[f"eval/a0_both_robots/{robot}/{task}"] = {"success_rate": 1.0, "successes": {}}
    for task in TASKS:
        state.results[f"eval/act/panda/{task}"] = {
            "success_rate": 0.5,
            "successes": dict.fromkeys("0123456789"),
        }
    state.results["_seconds"] = {"pointing": 900.0, "train/act_wipe_board": 370.0}
    new = results_json(rerun, state, train_budget_s=0.0)

    merged = merge_results(previous, new)
    assert merged["a0_both_robots"]["kinova_gen3"] == dict.fromkeys(TASKS, 1.0)
    assert merged["act"] == {"panda": dict.fromkeys(TASKS, 0.5)}
    for kept in ("a0", "oracle", "diffusion", "grounding", "failures", "train_budget_s"):
        assert merged[kept] == previous[kept]
    assert (
        merged["episodes_per_column"]["act"] == [10]
        and merged["episodes_per_column"]["a0"] == previous["episodes_per_column"]["a0"]
    )
    assert merged["stage_seconds"] == {
        "pointing": 900.0,
        "train/a0_pointing": 1500.0,
        "train/act_wipe_board": 370.0,
    }
    assert merged["runs"]["a0"]["work_dir"] == str(tmp_path / "full")
    assert merged["runs"]["act"]["work_dir"] == str(tmp_path / "rerun")
    assert "| place_object | 25% | 25% | 25% | 25% | 100% | 100% | 25% | 50% | 90% |" in markdown_table(
        merged, TASKS
    )

    fewer = {**new, "episodes_per_cell": 10}
    with pytest.raises(
        ValueError, match="with 10 episodes per cell into a file with 50: run with --episodes 50"
    ):
        merge_results(previous, fewer)


def test_settings_are_checked():
    with pytest.raises(ValueError, match="Unknown column"):
        Settings(work_dir=Path("x"), columns=("a0", "pi0"))
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        Settings(work_dir=Path("x"), episodes=0)
    with pytest.raises(ValueError, match="replan_scenes must be >= 0"):
        Settings(work_dir=Path("x"), replan_scenes=-1)
    with pytest.raises(ValueError, match="baseline_episodes must be >= 1"):
        Settings(work_dir=Path("x"), baseline_episodes=0)


@pytest.mark.parametrize(("column", "expected"), [("a0", 50), ("diffusion", 10), ("act", 10)])
def test_baseline_cells_can_run_fewer_episodes(tmp_path, monkeypatch, column, expected):
    from lerobot_a0.benchmarks.tabletop import evaluation

    def fake_lerobot_eval(command, log):
        episodes = int(next(a for a in command if a.startswith("--eval.n_episodes=")).split("=")[1])
        output = Path(next(a for a in command if a.startswith("--output_dir=")).split("=", 1)[1])
        output.mkdir(parents=True)
        info = {
            "per_task": [{"metrics": {"successes": [True] + [False] * (episodes - 1)}}],
            "overall": {"eval_ep_s": 1.0},
        }
        (output / "eval_info.json").write_text(json.dumps(info))

    monkeypatch.setattr(evaluation, "run_command", fake_lerobot_eval)
    settings = Settings(work_dir=tmp_path, baseline_episodes=10)
    cell = evaluation.evaluate_cell(settings, column, "panda", "press_button", str(tmp_path / "ckpt"))
    assert len(cell["successes"]) == expected and cell["success_rate"] == pytest.approx(1 / expected)
    assert min(cell["successes"]) == "1000"


@pytest.mark.slow
@pytest.mark.timeout(1500)
def test_closed_loop_end_to_end_on_a_tiny_budget_and_resume(tmp_path):
    """Every stage for real (record, pointing set, two-stage A0 training, diffusion and ACT through
    lerobot-train, lerobot-eval of every column on both robots, grounding, failure reasons, GIFs) at
    a toy size; a second run finds everything done and rewrites the same results."""
    work = tmp_path / "closed_loop"
    results_file = tmp_path / "results" / "closed_loop.json"
    command = [
        sys.executable,
        "-m",
        "lerobot_a0.benchmarks.tabletop.cli",
        "--work-dir",
        str(work),
        "--results",
        str(results_file),
        "--tasks",
        "press_button",
        "--demo-seeds",
        "1",
        "--pointing-scenes",
        "2",
        "--pointing-steps",
        "2",
        "--finetune-steps",
        "2",
        "--columns",
        *COLUMNS,
        "--episodes",
        "1",
        "--grounding-scenes",
        "2",
        "--episode-length",
        "40",
        "--batch-size",
        "4",
        "--baseline-budget-s",
        "1",
    ]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    first = subprocess.run(command, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-4000:]
    results = json.loads(results_file.read_text())
    assert set(results["a0"]) == {"panda", "kinova_gen3"} and set(results["diffusion"]) == {"panda"}
    for column in COLUMNS:
        for rates in results[column].values():
            assert set(rates) == {"press_button"} and 0.0 <= rates["press_button"] <= 1.0
    assert results["oracle"]["panda"]["press_button"] == 1.0  # ground-truth waypoints through the planner
    assert results["episodes_per_cell"] == 1 and 0.0 <= results["grounding"]["press_button"] <= 1.0
    assert (work / "gifs" / "a0_kinova_gen3_press_button.gif").stat().st_size > 1000
    assert results_file.with_suffix(".md").read_text().startswith("| task |")
    for cell, failures in results["failures_per_episode"].items():
        assert all(isinstance(reason, str) and reason for reason in failures.values()), cell

    state_before = (work / "state.json").read_text()
    second = subprocess.run(command, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert second.returncode == 0, second.stderr[-4000:]
    assert "done before, skipped" in second.stderr + second.stdout
    assert (work / "state.json").read_text() == state_before
    assert json.loads(results_file.read_text())["a0"] == results["a0"]


def _write_metrics(path, samples_per_s):
    """A metrics file as `lerobot_a0.benchmarks.logged_train` writes it: one logged window a line."""
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [
        {"steps": 100 * (k + 1), "loss": 0.2, "update_s": 0.2, "dataloading_s": 0.1, "samples_per_s": rate}
        for k, rate in enumerate(samples_per_s)
    ]
    path.write_text("".join(json.dumps(row) + "\n" for row in rows))


def test_training_time_is_the_median_logged_step_time_times_the_steps(tmp_path):
    metrics = tmp_path / "train.metrics.jsonl"
    # A resumed run logs at its own speed (128); the last window was slowed by another job (8).
    _write_metrics(metrics, [64, 128, 8])
    assert training_seconds(metrics, batch_size=64, steps=200) == pytest.approx(200 * 64 / 64)
    assert training_seconds(tmp_path / "missing.metrics.jsonl", 64, 100) == 0.0


def test_baseline_steps_fill_the_budget_at_the_probes_logged_speed(tmp_path, monkeypatch):
    from lerobot_a0.benchmarks import budget
    from lerobot_a0.benchmarks.tabletop import columns

    speeds = {"diffusion": [16, 32, 32], "act": []}  # act: no throughput logged
    commands = []

    def fake_probe(command, log):
        commands.append(command)
        kind = next(a for a in command if a.startswith("--policy.type=")).split("=")[1]
        _write_metrics(metrics_path(log), speeds[kind])

    monkeypatch.setattr(budget, "run_command", fake_probe)
    monkeypatch.setattr(columns, "task_episodes", lambda dataset, task: [0, 1])
    settings = Settings(work_dir=tmp_path)
    # 2 s per step at 32 samples/s and batch 64: 370 s of steps is 185 steps, startup not counted
    assert columns.baseline_steps(settings, "diffusion", tmp_path / "demos", "place_object", 370.0) == 185
    assert "--log_freq=10" in commands[0] and "--log_freq=20" not in commands[0]
    with pytest.raises(RuntimeError, match="No samples/s logged by the act speed probe"):
        columns.baseline_steps(settings, "act", tmp_path / "demos", "place_object", 370.0)
    # LeRobot's 500 warm-up steps would outlast a 185-step run: a tenth of the steps instead
    assert budget.budget_schedule("diffusion", 185) == ["--policy.scheduler_warmup_steps=18"]
    assert budget.budget_schedule("act", 185) == []


def test_the_both_robots_set_resumes_every_robots_scenes(tmp_path, monkeypatch):
    """A copy of the first robot's set from a smaller run: its new scenes are written too."""
    from lerobot_a0.benchmarks.tabletop import datasets

    calls = []
    monkeypatch.setattr(
        datasets, "write_pointing", lambda settings, output, robot: calls.append((output, robot)) or {}
    )
    first = tmp_path / "pointing"
    (first / "meta").mkdir(parents=True)
    (first / "meta" / "info.json").write_text("{}")
    output = tmp_path / "pointing_both"
    datasets.pointing_both_robots(Settings(work_dir=tmp_path), first, output)
    assert (output / "meta" / "info.json").exists()
    assert calls == [(output, "panda"), (output, "kinova_gen3")]


def test_a_copy_cut_short_is_made_again(tmp_path):
    from lerobot_a0.benchmarks.tabletop.datasets import copy_once

    source = tmp_path / "pointing"
    (source / "meta").mkdir(parents=True)
    (source / "meta" / "info.json").write_text("{}")
    output = tmp_path / "pointing_both"
    partial = tmp_path / ".pointing_both.partial"
    partial.mkdir()  # a kill during the copy leaves only this half-copied folder
    (partial / "half").write_text("")
    copy_once(source, output)
    assert sorted(p.name for p in output.rglob("*")) == ["info.json", "meta"]
    assert not partial.exists()
    (output / "meta" / "info.json").write_text('{"kept": true}')
    copy_once(source, output)  # a finished copy is not made again
    assert (output / "meta" / "info.json").read_text() == '{"kept": true}'


@pytest.mark.parametrize(
    ("kind", "message", "reason"),
    [
        ("no_grasp", "no feasible grasp around the contact point", "no grasp at the contact point"),
        ("ik_infeasible", "keyframe 'touch': the IK cannot reach " + "x" * 80, "IK infeasible"),
        ("no_plan", "waypoint 0 (the contact point, uv [0.5, 0.5]): no valid depth", "no plan"),
    ],
)
def test_a_planning_failure_is_explained_by_its_kind(kind, message, reason):
    import numpy as np

    from lerobot_a0.benchmarks.tabletop.failures import failure_reason
    from lerobot_a0.planner.execution import PlanningError

    on_target = np.ones((8, 8), dtype=bool)  # the contact point lies on the named object
    waypoints = np.full((5, 2), 0.5)
    explained = failure_reason("press_button", {}, waypoints, on_target, PlanningError(message, kind), 0.0)
    assert explained == f"{reason} ({message[:80]})"
    missed = failure_reason(
        "press_button", {"is_success": False, "pressed": 0.25}, waypoints, on_target, None, 0.001
    )
    assert missed == "press missed: the named object moved 1 mm (pressed=0.25)"
    off = failure_reason("place_object", {}, waypoints, ~on_target, None, 0.0)
    assert off == "wrong object: the contact point is off the named object"
