"""`lerobot-a0-embodiment` (issue 21): its stages, its results schema (runs, mean and min over
runs, held-out wordings), its settings' errors, and (slow) a tiny run end to end on the UR5e."""

import json
import os
import subprocess
import sys

import pytest

from lerobot_a0.benchmarks.tabletop.embodiment import (
    EmbodimentSettings,
    embodiment_stages,
    markdown_table,
    results_json,
)

TASKS = ("press_button", "open_drawer")


def _settings(tmp_path, **overrides):
    options = {"work_dir": tmp_path, "tasks": TASKS, "seeds": (1, 2), "episodes": 2, "grounding_scenes": 2}
    return EmbodimentSettings(**{**options, **overrides})


def _cell(rate):
    successes = {"7000": rate >= 0.5, "7001": rate >= 1.0}
    return {"success_rate": rate, "successes": successes, "seconds_per_episode": 1.0}


def _grounding(rate):
    return {t: {"hit_rate": rate, "hits": int(rate * 2), "scenes": 2} for t in TASKS}


def _state(settings, rates):
    """A finished state: ``rates[seed][robot]`` is every task's success rate of that run."""
    state = {"pointing": {"episodes": 8}}
    for seed, by_robot in rates.items():
        state[f"train/a0_seed{seed}"] = {"checkpoint": "x", "steps": 4, "seconds": 1.0, "loss_curve": []}
        state[f"grounding/a0_seed{seed}/heldout"] = _grounding(0.5)
        for robot, rate in by_robot.items():
            state[f"grounding/a0_seed{seed}/{robot}"] = _grounding(1.0)
            for task in settings.tasks:
                state[f"eval/a0_seed{seed}/{robot}/{task}"] = _cell(rate)
    for robot in settings.robots[1:]:
        for task in settings.tasks:
            state[f"eval/oracle/{robot}/{task}"] = _cell(1.0)
    return state


def test_stages_train_and_measure_every_run_on_every_arm(tmp_path):
    settings = _settings(tmp_path)
    names = [stage.name for stage in embodiment_stages(settings)]
    assert names[0] == "pointing" and len(names) == len(set(names))
    for seed in settings.seeds:
        assert f"train/a0_seed{seed}" in names and f"grounding/a0_seed{seed}/heldout" in names
        for robot in settings.robots:
            assert {f"eval/a0_seed{seed}/{robot}/{task}" for task in TASKS} <= set(names)
    # each run is measured on every arm before the next run trains; the oracle needs no training
    assert names.index("eval/a0_seed1/ur5e/press_button") < names.index("train/a0_seed2")
    assert names.index("eval/oracle/ur5e/press_button") < names.index("train/a0_seed1")
    assert "eval/oracle/panda/press_button" not in names and "eval/oracle/ur5e/press_button" in names


def test_results_give_each_run_and_the_mean_and_min_over_runs(tmp_path):
    settings = _settings(tmp_path)
    rates = {
        1: {"panda": 1.0, "kinova_gen3": 0.5, "ur5e": 0.5},
        2: {"panda": 1.0, "kinova_gen3": 1.0, "ur5e": 0.0},
    }
    results = results_json(settings, _state(settings, rates))
    assert [run["seed"] for run in results["runs"]] == [1, 2]
    assert results["mean"]["kinova_gen3"] == dict.fromkeys(TASKS, 0.75)
    assert results["min"]["kinova_gen3"] == dict.fromkeys(TASKS, 0.5)
    assert results["min"]["ur5e"] == dict.fromkeys(TASKS, 0.0)
    assert results["heldout_wordings"] == dict.fromkeys(TASKS, 0.5)
    assert results["oracle"]["ur5e"] == dict.fromkeys(TASKS, 1.0)
    assert results["oracle_episodes"]["ur5e"] == dict.fromkeys(TASKS, 2)
    assert results["runs"][0]["failures"]["ur5e/press_button"] == ["7001"]
    rates_everywhere = [v for run in results["runs"] for r in settings.robots for v in run[r].values()]
    assert all(0.0 <= v <= 1.0 for v in rates_everywhere)
    table = markdown_table(results)
    assert "| kinova_gen3 | press_button | 50% | 100% | 75% | 50% | 100% |" in table
    json.dumps(results)


def test_a_run_not_measured_on_every_arm_stays_out_of_the_mean(tmp_path):
    settings = _settings(tmp_path)
    state = _state(settings, {1: {"panda": 1.0, "kinova_gen3": 1.0, "ur5e": 1.0}, 2: {"panda": 0.0}})
    results = results_json(settings, state)
    assert results["mean"]["panda"] == dict.fromkeys(TASKS, 0.5)
    assert "kinova_gen3" not in results["mean"]  # run 2 has no Kinova cells yet


def test_settings_refuse_what_cannot_be_compared(tmp_path):
    with pytest.raises(ValueError, match=r"seeds must be distinct"):
        _settings(tmp_path, seeds=(1, 1))
    with pytest.raises(ValueError, match=r"robots must start with 'panda', the arm A0 trains on"):
        _settings(tmp_path, robots=("kinova_gen3", "panda"))
    with pytest.raises(ValueError, match=r"Unknown robot\(s\) \['so101'\]"):
        _settings(tmp_path, robots=("panda", "so101"))
    with pytest.raises(ValueError, match=r"instruction_framing_prob must be in \[0, 1\], got 1.5"):
        _settings(tmp_path, instruction_framing_prob=1.5)


def test_framed_instructions_reach_the_training_command(tmp_path, monkeypatch):
    from lerobot_a0.benchmarks.tabletop import embodiment

    commands = []
    monkeypatch.setattr(embodiment.columns, "train_run", lambda *args: commands.append(args[3]) or {})
    embodiment._train(_settings(tmp_path), 1, tmp_path, {})
    embodiment._train(_settings(tmp_path, instruction_framing_prob=0.5), 1, tmp_path, {})
    assert not any("framing" in a for a in commands[0])
    assert "--policy.augment_instruction_framing_prob=0.5" in commands[1] and "--seed=1" in commands[1]
    state = _state(_settings(tmp_path), {1: {"panda": 1.0}})
    assert (
        results_json(_settings(tmp_path, instruction_framing_prob=0.5), state)["settings"][
            "instruction_framing_prob"
        ]
        == 0.5
    )


@pytest.mark.slow
def test_a_tiny_run_end_to_end_on_the_ur5e_resumes(tmp_path):
    command = [
        sys.executable,
        "-m",
        "lerobot_a0.benchmarks.tabletop.embodiment",
        "--work-dir",
        str(tmp_path / "work"),
        "--results",
        str(tmp_path / "embodiment.json"),
        "--robots",
        "panda",
        "ur5e",
        "--tasks",
        "press_button",
        "--pointing-scenes",
        "2",
        "--replan-scenes",
        "0",
        "--pointing-steps",
        "2",
        "--save-freq",
        "2",
        "--episodes",
        "1",
        "--oracle-episodes",
        "1",
        "--grounding-scenes",
        "2",
    ]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    subprocess.run([*command, "--seeds", "1"], check=True, env=env, timeout=900)
    first = json.loads((tmp_path / "embodiment.json").read_text())
    first_training = (tmp_path / "work" / "logs" / "train_a0_seed1.log").stat().st_mtime_ns
    assert [run["seed"] for run in first["runs"]] == [1]
    assert set(first["runs"][0]) >= {"panda", "ur5e", "heldout_wordings", "grounding"}
    assert first["oracle"]["ur5e"]["press_button"] == 1.0
    assert (tmp_path / "work" / "gifs" / "a0_ur5e_press_button.gif").stat().st_size > 0
    subprocess.run([*command, "--seeds", "1", "2"], check=True, env=env, timeout=900)
    state = json.loads((tmp_path / "work" / "state.json").read_text())
    assert "train/a0_seed2" in state
    second = json.loads((tmp_path / "embodiment.json").read_text())
    assert [run["seed"] for run in second["runs"]] == [1, 2]
    assert (tmp_path / "work" / "logs" / "train_a0_seed1.log").stat().st_mtime_ns == first_training
