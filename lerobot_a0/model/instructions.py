"""Training-time framing of instructions: a command wrapped the ways people ask for it.

A model trained on bare commands ("press the red button") can read a request's framing as part of
its content. On a0_tabletop, 9 of the 23 held-out wordings that two A0 training runs misread began
with "please", a word their training wordings never used (docs/embodiment.md). Wrapping a share of the
training commands in a random framing ("please ...", "can you ...?") shows the model that the
framing names nothing in the scene. Only plain commands are framed: questions, statements ("the
block goes on the plate") and requests that are already polite keep their form.
"""

from __future__ import annotations

import re

import torch

REQUEST_FRAMINGS = ("please {}", "{}, please", "can you {}?", "now {}", "I need you to {}", "{} now")
# Not a plain command: a statement or fronted phrase, a question, an existing request, a label.
_NOT_A_COMMAND = re.compile(r"^\s*(the|on|with|could|can|would|will|please|i)\b|[?:!]", re.IGNORECASE)


def is_plain_command(text: str) -> bool:
    """Whether ``text`` reads as a bare imperative ("wipe the board"), which a framing may wrap."""
    return _NOT_A_COMMAND.search(text) is None


def frame_instruction(text: str, framing: str) -> str:
    """``text`` inside ``framing`` ("please {}"); a command after a prefix loses its capital."""
    command = text.strip().rstrip(".")
    if not framing.startswith("{}"):
        command = command[:1].lower() + command[1:]
    return framing.format(command)


def frame_instructions(texts: list[str], prob: float, generator: torch.Generator | None = None) -> list[str]:
    """Each plain command of ``texts`` framed with probability ``prob`` by a framing drawn from
    `REQUEST_FRAMINGS` (torch's generator: the training seed makes the draws repeatable)."""
    if prob <= 0.0:
        return list(texts)
    draws = torch.rand(len(texts), generator=generator)
    picks = torch.randint(len(REQUEST_FRAMINGS), (len(texts),), generator=generator)
    return [
        frame_instruction(text, REQUEST_FRAMINGS[pick]) if draw < prob and is_plain_command(text) else text
        for text, draw, pick in zip(texts, draws.tolist(), picks.tolist(), strict=True)
    ]
