"""Test-wide settings: offline hub, headless MuJoCo, quiet logs, a small shared fixture dataset."""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("TOKENIZERS_PARALLELISM", "false")
os.environ.setdefault("WANDB_MODE", "disabled")
# The suite tests the built-in robot models: a MENAGERIE_ROOT set in the shell is kept aside for the
# opt-in real-checkout test of tests/test_sim_menagerie.py.
if os.environ.get("MENAGERIE_ROOT"):
    os.environ["A0_REAL_MENAGERIE_ROOT"] = os.environ.pop("MENAGERIE_ROOT")

import logging  # noqa: E402

import pytest  # noqa: E402

# torchcodec cannot find FFmpeg's shared libraries here and logs a long traceback before LeRobot
# falls back to PyAV; the fallback is what the tests use, so keep the log readable.
logging.getLogger("lerobot.utils.import_utils").setLevel(logging.ERROR)


@pytest.fixture(scope="session")
def synthetic_dataset_root(tmp_path_factory):
    """A small synthetic waypoint dataset (12 episodes x 12 frames, 64x64), written once per run."""
    from lerobot_a0.fixtures.synthetic_dataset import make_synthetic_dataset

    root = tmp_path_factory.mktemp("synthetic") / "dataset"
    make_synthetic_dataset(root, num_episodes=12, seed=0)
    return root
