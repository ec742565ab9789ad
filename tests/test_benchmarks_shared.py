"""The benchmark wing's shared parts: structured training metrics, lerobot-train with resume, the
stage runner, and the closed loop's recipe declared as one list of stages."""

import json
import logging
from pathlib import Path

import pytest

from lerobot_a0.benchmarks.logged_train import MetricsFile
from lerobot_a0.benchmarks.stages import Stage, StageState, run_stages
from lerobot_a0.benchmarks.training import metrics_path, read_metrics


def _tracker(steps: int, loss: float, samples_per_s: float):
    from lerobot.utils.logging_utils import AverageMeter, MetricsTracker

    meters = {"loss": AverageMeter("loss", ":.3f"), "samples_per_s": AverageMeter("smp/s", ":.0f")}
    tracker = MetricsTracker(4, num_frames=100, num_episodes=2, metrics=meters, initial_step=steps)
    tracker.loss = loss
    tracker.samples_per_s = samples_per_s
    return tracker


def test_the_filter_records_every_logged_metrics_tracker_after_lerobot_clears_the_handlers(tmp_path):
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    metrics = tmp_path / "train.metrics.jsonl"
    recorder = MetricsFile(metrics)
    root.addFilter(recorder)
    try:
        root.handlers.clear()  # what LeRobot's init_logging does
        root.setLevel(logging.INFO)
        logging.info(_tracker(20, 0.5, 64.0))
        logging.info("Start offline training")  # other messages pass and are not recorded
        logging.info(_tracker(40, 0.25, 128.0))
    finally:
        root.removeFilter(recorder)
        root.handlers[:] = handlers
        root.setLevel(level)
    rows = read_metrics(metrics)
    assert [(row["steps"], row["loss"], row["samples_per_s"]) for row in rows] == [
        (20, 0.5, 64.0),
        (40, 0.25, 128.0),
    ]
    assert rows[0]["samples"] == 80 and "epochs" in rows[0]


def test_the_filter_lets_every_record_through(tmp_path):
    recorder = MetricsFile(tmp_path / "m.jsonl")
    record = logging.LogRecord("root", logging.INFO, __file__, 1, _tracker(1, 0.1, 8.0), None, None)
    assert recorder.filter(record) is True
    assert recorder.filter(logging.LogRecord("root", logging.INFO, __file__, 1, "text", None, None))
    assert len(read_metrics(tmp_path / "m.jsonl")) == 1


def test_training_resumes_from_its_last_checkpoint_and_reads_its_metrics(tmp_path, monkeypatch, caplog):
    from lerobot_a0.benchmarks import training

    commands = []

    def fake_lerobot_train(command, log):
        commands.append(command)
        rows = [
            {"steps": 10, "loss": 0.5, "samples_per_s": 30.0},
            {"steps": 20, "loss": 0.25, "samples_per_s": 50.0},
        ]
        with metrics_path(log).open("a") as handle:
            handle.writelines(json.dumps(row) + "\n" for row in rows)

    monkeypatch.setattr(training, "run_command", fake_lerobot_train)
    output, log = tmp_path / "train" / "a0", tmp_path / "logs" / "train_a0.log"
    log.parent.mkdir(parents=True)
    kwargs = {"batch_size": 4, "save_freq": 500, "log": log}
    result = training.train(output, tmp_path / "demos", ["--policy.type=act"], 20, **kwargs)
    assert commands[0][1:4] == ["-m", "lerobot_a0.benchmarks.logged_train", str(metrics_path(log))]
    assert "--output_dir=" + str(output) in commands[0] and "--save_freq=20" in commands[0]
    assert result["samples_per_s"] == 40.0 and result["loss_curve"] == [[10, 0.5], [20, 0.25]]
    assert result["checkpoint"] == str(output / "checkpoints" / "last" / "pretrained_model")
    assert result["resumed_from_step"] == 0

    _fake_checkpoint(output / "checkpoints" / "000020")
    (output / "checkpoints" / "last").symlink_to("000020")
    with caplog.at_level(logging.INFO, logger=training.__name__):
        resumed = training.train(output, tmp_path / "demos", ["--policy.type=act"], 40, **kwargs)
    assert "--resume=true" in commands[1] and not any(a.startswith("--output_dir") for a in commands[1])
    # The resumed run logged steps 10 and 20 again: each step is in the curve once.
    assert resumed["loss_curve"] == [[10, 0.5], [20, 0.25]]
    assert resumed["resumed_from_step"] == 20
    assert "train/a0: resuming from step 20 of 40 (checkpoints/last)" in caplog.messages


def _fake_checkpoint(checkpoint, step=20):
    """The files of a lerobot-train checkpoint that a resume reads first (LeRobot 0.6.1's layout)."""
    (checkpoint / "pretrained_model").mkdir(parents=True)
    (checkpoint / "pretrained_model" / "train_config.json").write_text("{}")
    (checkpoint / "training_state").mkdir()
    (checkpoint / "training_state" / "training_step.json").write_text(json.dumps({"step": step}))


def test_a_kill_while_lerobot_train_moves_its_last_link_resumes_from_the_newest_checkpoint(tmp_path):
    from lerobot_a0.benchmarks import training

    output = tmp_path / "train" / "a0"
    _fake_checkpoint(output / "checkpoints" / "000500", step=500)
    assert training.resume_checkpoint(output) is None  # a lone folder: its first save was killed
    _fake_checkpoint(output / "checkpoints" / "001000", step=1000)
    # lerobot-train deletes the link before making it again: killed in between, no link is left and
    # the newest numbered checkpoint is complete.
    assert training.resume_checkpoint(output) == output / "checkpoints" / "001000"
    assert training.checkpoint_step(output / "checkpoints" / "001000") == 1000
    (output / "checkpoints" / "last").symlink_to("000500")
    assert training.resume_checkpoint(output) == output / "checkpoints" / "last"


def test_a_rerun_relinks_the_checkpoint_a_killed_link_update_left(tmp_path, monkeypatch):
    from lerobot_a0.benchmarks import training

    commands = []
    monkeypatch.setattr(training, "run_command", lambda command, log: commands.append(command))
    output = tmp_path / "train" / "a0"
    _fake_checkpoint(output / "checkpoints" / "000010", step=10)
    _fake_checkpoint(output / "checkpoints" / "000020", step=20)
    result = training.train(
        output, tmp_path / "demos", [], 40, batch_size=4, save_freq=10, log=tmp_path / "a.log"
    )
    link = output / "checkpoints" / "last"
    assert link.readlink() == Path("000020") and result["resumed_from_step"] == 20
    assert f"--config_path={link / 'pretrained_model' / 'train_config.json'}" in commands[0]


def test_a_run_started_again_from_nothing_forgets_the_old_metrics(tmp_path, monkeypatch):
    from lerobot_a0.benchmarks import training

    def fake_lerobot_train(command, log):
        with metrics_path(log).open("a") as handle:
            handle.write(json.dumps({"steps": 5, "loss": 1.0, "samples_per_s": 8.0}) + "\n")

    monkeypatch.setattr(training, "run_command", fake_lerobot_train)
    output, log = tmp_path / "train" / "a0", tmp_path / "train_a0.log"
    metrics_path(log).write_text(json.dumps({"steps": 5, "loss": 9.0, "samples_per_s": 1.0}) + "\n")
    output.mkdir(parents=True)  # killed before its first checkpoint
    result = training.train(output, tmp_path / "demos", [], 5, batch_size=4, save_freq=5, log=log)
    assert result["loss_curve"] == [[5, 1.0]] and result["samples_per_s"] == 8.0


def test_stages_run_in_order_with_the_results_before_them_and_skip_what_is_done(tmp_path):
    calls = []

    def count(results):
        calls.append(dict(results))
        return len(results)

    stages = [Stage("a", count), Stage("b", count), Stage("c", lambda results: results["b"] + 10)]
    state = StageState(tmp_path / "state.json")
    assert run_stages(stages, state, "test") == {"a": 0, "b": 1, "c": 11}
    assert calls == [{}, {"a": 0}]
    assert run_stages(stages, StageState(tmp_path / "state.json"), "test") == {"a": 0, "b": 1, "c": 11}
    assert len(calls) == 2
    with pytest.raises(ValueError, match="repeated"):
        run_stages([Stage("a", count), Stage("a", count)], state, "test")


def test_the_closed_loop_declares_its_stages_in_the_order_they_run(tmp_path):
    from lerobot_a0.benchmarks.tabletop.run import closed_loop_stages
    from lerobot_a0.benchmarks.tabletop.settings import COLUMNS, Settings

    settings = Settings(work_dir=tmp_path, tasks=("press_button",), columns=COLUMNS, finetune_steps=2)
    names = [stage.name for stage in closed_loop_stages(settings)]
    assert names == [
        "record/panda",
        "pointing",
        "train/a0_pointing",
        "train/a0",
        "pointing/both_robots",
        "record/both_robots",
        "train/a0_both_robots_pointing",
        "train/a0_both_robots",
        "grounding",
        "record/baselines",
        "steps/diffusion",
        "train/diffusion_press_button",
        "steps/act",
        "train/act_press_button",
        "eval/oracle/panda/press_button",
        "eval/oracle/kinova_gen3/press_button",
        *[
            name
            for robot in ("panda", "kinova_gen3")
            for name in (
                f"eval/a0/{robot}/press_button",
                f"failures/a0/{robot}/press_button",
                f"gif/{robot}/press_button",
            )
        ],
        "eval/a0_both_robots/panda/press_button",
        "eval/a0_both_robots/kinova_gen3/press_button",
        "eval/diffusion/panda/press_button",
        "eval/act/panda/press_button",
    ]
    only_oracle = Settings(work_dir=tmp_path, columns=("oracle",))
    assert [stage.name for stage in closed_loop_stages(only_oracle)][:1] == ["eval/oracle/panda/place_object"]
