"""Training-time framing of instructions (issue 21): plain commands wrapped in request framings,
repeatable under a seed, never a held-out wording, and applied by the policy in training only."""

import pytest
import torch

from lerobot_a0.configuration_a0 import A0Config
from lerobot_a0.fixtures.policies import random_batch, tiny_policy
from lerobot_a0.model.instructions import (
    REQUEST_FRAMINGS,
    frame_instruction,
    frame_instructions,
    is_plain_command,
)
from lerobot_a0.sim.tasks.base import COLORS
from lerobot_a0.sim.wordings import all_instructions


def test_only_plain_commands_are_framed():
    assert is_plain_command("press the red button")
    assert is_plain_command("Push the puck to a goal")
    for text in (
        "could you press the red button?",
        "the red block goes on the plate",
        "on the plate, put the red block",
        "please depress the red key",
        "the drawer: open it",
    ):
        assert not is_plain_command(text), text


def test_a_framing_wraps_the_command():
    assert frame_instruction("Push the puck to a goal.", "please {}") == "please push the puck to a goal"
    assert frame_instruction("open the blue drawer", "{}, please") == "open the blue drawer, please"
    assert frame_instruction("wipe the board", "can you {}?") == "can you wipe the board?"


def test_framing_draws_follow_the_probability_and_the_seed():
    texts = ["press the red button"] * 400 + ["could you press the red button?"] * 100
    framed = frame_instructions(texts, 0.5, torch.Generator().manual_seed(0))
    changed = [a != b for a, b in zip(texts, framed, strict=True)]
    assert 150 < sum(changed[:400]) < 250 and not any(changed[400:])  # questions keep their form
    assert {f for f in framed[:400] if f != texts[0]} == {
        frame_instruction(texts[0], framing) for framing in REQUEST_FRAMINGS
    }
    assert framed == frame_instructions(texts, 0.5, torch.Generator().manual_seed(0))
    assert frame_instructions(texts, 0.0) == texts


@pytest.mark.parametrize("task", ["place_object", "open_drawer", "press_button", "wipe_board"])
def test_a_framed_training_wording_is_never_a_heldout_one(task):
    shapes = ["block", "cylinder"] if task == "place_object" else [None]
    for color in COLORS:
        for shape in shapes:
            train = all_instructions(task, "train", color=color, shape=shape)
            heldout = all_instructions(task, "heldout", color=color, shape=shape)
            framed = {frame_instruction(t, f) for t in train if is_plain_command(t) for f in REQUEST_FRAMINGS}
            assert not framed & heldout


class RecordingText:
    """The policy's text conditioner, keeping every batch of instructions it encodes."""

    def __init__(self, inner):
        self.inner, self.seen = inner, []

    def __call__(self, texts, device):
        self.seen.append(list(texts))
        return self.inner(texts, device)

    def __getattr__(self, name):
        return getattr(self.inner, name)


def test_the_policy_frames_instructions_in_training_only():
    policy = tiny_policy(augment_instruction_framing_prob=1.0)
    policy.text = RecordingText(policy.text)
    seen = policy.text.seen
    batch = random_batch(3, tasks=["press the red button"] * 3)
    policy.train()
    loss, _ = policy.forward(batch)
    assert torch.isfinite(loss)
    assert all(text != "press the red button" and "press the red button" in text for text in seen[-1])
    policy.eval()
    policy.forward(batch)
    assert seen[-1] == ["press the red button"] * 3


def test_an_invalid_framing_probability_is_named():
    with pytest.raises(ValueError, match=r"augment_instruction_framing_prob must be in \[0, 1\], got 2"):
        A0Config(device="cpu", augment_instruction_framing_prob=2)
