"""The instructions of the a0_tabletop tasks: many wordings per task, split into a training set and a
held-out set that no training scene is worded with.

A wording is a template (the verb, the word order, the politeness) filled with names for the
task's things (synonyms, and "the <colour> one"). The two splits share no template, so no
held-out instruction can equal a training one; held-out templates may also use object names that
no training wording uses ("brick", "tin", "key", ...). `instruction` draws one; `all_instructions`
expands a split in full (for the tests that check the splits stay apart).

A scene draws its wording from its own child generator (`wording_generator`), so adding wordings
here changes the instructions but never the scenes: poses, colours and distractors stay as they
were drawn before.
"""

from __future__ import annotations

import itertools
import string
from dataclasses import dataclass

import numpy as np

WORDING_SPLITS = ("train", "heldout")


@dataclass(frozen=True)
class TaskWordings:
    """One task's templates and the names that fill their slots, per split. ``names[slot]`` is a
    tuple of patterns over the scene's facts (``{color}``, ``{shape}``): "{color} block"."""

    templates: dict[str, tuple[str, ...]]
    names: dict[str, dict[str, tuple[str, ...]]]

    def slot_names(self, split: str, slot: str) -> tuple[str, ...]:
        """The patterns a split may put in ``slot``: training names only for the training split,
        every name for the held-out one."""
        train = self.names["train"].get(slot, ())
        return train if split == "train" else train + self.names["heldout"].get(slot, ())


_BLOCK = ("{color} block", "{color} cube", "{color} one")
_CYLINDER = ("{color} cylinder", "{color} can", "{color} one")

TASK_WORDINGS: dict[str, TaskWordings] = {
    "place_object": TaskWordings(
        templates={
            "train": (
                "put the {object} on the {plate}",
                "place the {object} onto the {plate}",
                "pick up the {object} and put it on the {plate}",
                "move the {object} to the {plate}",
                "set the {object} down on the {plate}",
                "grab the {object} and place it on the {plate}",
                "on the {plate}, put the {object}",
                "the {object} goes on the {plate}",
                "could you put the {object} on the {plate}?",
                "take the {object} over to the {plate}",
                "drop the {object} onto the {plate}",
                "place the {object} on top of the {plate}",
            ),
            "heldout": (
                "lay the {object} on the {plate}",
                "transfer the {object} onto the {plate}",
                "the {plate} is where the {object} belongs",
                "please carry the {object} to the {plate}",
                "get the {object} onto the {plate}",
            ),
        },
        names={
            "train": {"block": _BLOCK, "cylinder": _CYLINDER, "plate": ("plate", "dish")},
            "heldout": {"block": ("{color} brick",), "cylinder": ("{color} tin",), "plate": ("saucer",)},
        },
    ),
    "open_drawer": TaskWordings(
        templates={
            "train": (
                "open the {drawer}",
                "pull the {drawer} open",
                "pull out the {drawer}",
                "slide the {drawer} out",
                "pull on the handle of the {drawer}",
                "could you open the {drawer}?",
                "the {drawer} needs to be opened",
                "grab the handle and open the {drawer}",
                "open up the {drawer}",
                "pull the handle to open the {drawer}",
            ),
            "heldout": (
                "draw out the {drawer}",
                "get the {drawer} open",
                "please slide open the {drawer}",
                "the {drawer}: open it",
                "tug the {drawer} outwards",
            ),
        },
        names={
            "train": {
                "drawer": (
                    "{color} drawer",
                    "drawer of the {color} cabinet",
                    "{color} cabinet's drawer",
                    "{color} one",
                )
            },
            "heldout": {"drawer": ("drawer of the {color} chest",)},
        },
    ),
    "press_button": TaskWordings(
        templates={
            "train": (
                "press the {button}",
                "push the {button}",
                "push down the {button}",
                "press down on the {button}",
                "hit the {button}",
                "tap the {button}",
                "click the {button}",
                "could you press the {button}?",
                "the {button} needs pressing",
                "activate the {button}",
            ),
            "heldout": (
                "poke the {button}",
                "give the {button} a push",
                "please depress the {button}",
                "the {button}, press it",
                "punch the {button}",
            ),
        },
        names={
            "train": {"button": ("{color} button", "{color} switch", "{color} one")},
            "heldout": {"button": ("{color} key",)},
        },
    ),
    "wipe_board": TaskWordings(
        templates={
            "train": (
                "wipe the marks off the {board} with the {eraser}",
                "use the {eraser} to clean the {board}",
                "erase the marks on the {board} with the {eraser}",
                "wipe the {board} clean using the {eraser}",
                "clean the {board} with the {eraser}",
                "grab the {eraser} and wipe the {board}",
                "take the {eraser} and erase the {board}",
                "with the {eraser}, wipe the {board}",
                "could you clean the {board} with the {eraser}?",
                "rub the marks off the {board} using the {eraser}",
            ),
            "heldout": (
                "scrub the {board} with the {eraser}",
                "get the marks off the {board} using the {eraser}",
                "the {board} is dirty: wipe it with the {eraser}",
                "please polish the {board} with the {eraser}",
                "remove the writing from the {board} with the {eraser}",
            ),
        },
        names={
            "train": {
                "eraser": ("{color} eraser", "{color} sponge", "{color} one"),
                "board": ("board", "whiteboard"),
            },
            "heldout": {"eraser": ("{color} duster",), "board": ("slate",)},
        },
    ),
}


def wording_generator(rng: np.random.Generator) -> np.random.Generator:
    """A child of the scene's generator for its wording: spawning does not advance ``rng``, so the
    draws that build the scene are the same whatever the wordings."""
    return rng.spawn(1)[0]


def _slots(template: str) -> list[str]:
    return [field for _, field, _, _ in string.Formatter().parse(template) if field]


def _check_split(split: str) -> None:
    if split not in WORDING_SPLITS:
        raise ValueError(f"Unknown wordings {split!r}; choose one of {list(WORDING_SPLITS)}.")


def _slot_patterns(wordings: TaskWordings, split: str, slot: str, shape: str | None) -> tuple[str, ...]:
    # place_object's {object} slot is named by the object's shape ("block" / "cylinder").
    return wordings.slot_names(split, shape if slot == "object" else slot)


def instruction(task: str, rng: np.random.Generator, split: str = "train", **facts: str) -> str:
    """One wording of ``task`` from ``split``, e.g. ``instruction("press_button", rng, color="red")``;
    place_object also needs ``shape`` ("block" or "cylinder")."""
    _check_split(split)
    wordings = TASK_WORDINGS[task]
    template = str(rng.choice(wordings.templates[split]))
    filled = {
        slot: str(rng.choice(_slot_patterns(wordings, split, slot, facts.get("shape")))).format(**facts)
        for slot in _slots(template)
    }
    return template.format(**filled)


def all_instructions(task: str, split: str, **facts: str) -> set[str]:
    """Every instruction ``split`` can word ``task`` with, for the given facts."""
    _check_split(split)
    wordings = TASK_WORDINGS[task]
    out = set()
    for template in wordings.templates[split]:
        slots = _slots(template)
        choices = [_slot_patterns(wordings, split, slot, facts.get("shape")) for slot in slots]
        for names in itertools.product(*choices):
            out.add(template.format(**{s: n.format(**facts) for s, n in zip(slots, names, strict=True)}))
    return out
