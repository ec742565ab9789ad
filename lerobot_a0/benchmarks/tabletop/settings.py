"""What the a0_tabletop closed loop runs: its columns, A0's preset and `Settings`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lerobot_a0.configuration_a0 import A0_PRESETS
from lerobot_a0.robots import BENCHMARK_ROBOTS
from lerobot_a0.sim.config import TASK_NAMES

COLUMNS = ("oracle", "a0", "a0_both_robots", "diffusion", "act")
DEFAULT_COLUMNS = ("oracle", "a0", "diffusion", "act")
A0_COLUMNS = ("a0", "a0_both_robots")  # trained with A0's recipe
BASELINES = ("diffusion", "act")  # LeRobot's policies, trained and evaluated on the Panda only
A0_PRESET = "a0_tiny"
# Datasets store each frame's previous frame at the preset's stride (one row per sample: fast loading).
HISTORY_STRIDE = A0_PRESETS[A0_PRESET]["policy"]["history_stride"]


@dataclass
class Settings:
    """What the benchmark runs. Defaults are the documented full run (see the README)."""

    work_dir: Path
    tasks: tuple[str, ...] = TASK_NAMES
    robots: tuple[str, ...] = BENCHMARK_ROBOTS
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

    def robots_of(self, column: str) -> tuple[str, ...]:
        """The robots a column is evaluated on."""
        return ("panda",) if column in BASELINES else self.robots

    def episodes_of(self, column: str) -> int:
        """Evaluation episodes per cell of a column."""
        if column in BASELINES and self.baseline_episodes is not None:
            return self.baseline_episodes
        return self.episodes

    def log(self, name: str) -> Path:
        """A stage's log file."""
        return self.work_dir / "logs" / f"{name}.log"
