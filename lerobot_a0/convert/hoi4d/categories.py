"""What HOI4D's annotation codes mean: each object category's part labels and tasks, which parts
are the manipulated object, the instruction verb of each event name and the color palette of the
part masks."""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Hoi4dCategory:
    """One HOI4D object category: its part labels, tasks and which parts are the manipulated object."""

    name: str
    parts: tuple[str, ...]  # motion-segmentation labels; label i (1-based) has palette color i
    tasks: tuple[str, ...]  # T1, T2, ... (HOI4D-Instructions definitions/task/task_definitions.csv)
    object_parts: tuple[int, ...]  # 1-based part labels whose union is the manipulated object
    object_name: str  # how instructions name it
    # Task keyword -> (parts, name) where the manipulated part depends on the task.
    by_task: tuple[tuple[str, tuple[int, ...], str], ...] = ()

    def manipulated_object(self, task: str | None) -> tuple[tuple[int, ...], str]:
        for keyword, parts, name in self.by_task:
            if task and keyword in task.lower():
                return parts, name
        return self.object_parts, self.object_name


# Part and task tables from HOI4D-Instructions; the choice of manipulated part follows the A0 authors'
# HOI4D preprocessing (e.g. the safe's door, the trash can's lid, the bucket's handles), except that
# scissors and pliers use both halves so the centroid is the tool's, not one blade's.
CATEGORIES: dict[str, Hoi4dCategory] = {
    "C1": Hoi4dCategory(
        "Toy Car",
        ("Toy Car", "Right Hand"),
        ("Pick and place", "Push toy car", "Put it in the drawer", "Take it out of the drawer"),
        (1,),
        "toy car",
    ),
    "C2": Hoi4dCategory(
        "Mug",
        ("Mug", "Right Hand", "Mug"),
        (
            "Pick and place",
            "Put it in the drawer",
            "Take it out of the drawer",
            "Fill with water by a kettle",
            "Pour water into another mug",
            "Pick and place (with water)",
        ),
        (1,),
        "mug",
    ),
    "C3": Hoi4dCategory(
        "Laptop",
        ("Screen", "Right Hand", "Keyboard"),
        ("Pick and place", "Open and close the display"),
        (1,),
        "laptop",
    ),
    "C4": Hoi4dCategory(
        "Storage Furniture",
        ("Door", "Right Hand", "Body of the Cabinet", "Drawer", "Bottle"),
        (
            "Open and close the drawer",
            "Open and close the door",
            "Put the drink in the door",
            "Put the drink in the drawer",
        ),
        (1,),
        "cabinet door",
        by_task=(("drawer", (4,), "drawer"), ("door", (1,), "cabinet door")),
    ),
    "C5": Hoi4dCategory(
        "Bottle",
        ("Bottle", "Right Hand", "Mug"),
        (
            "Pick and place",
            "Pour all the water into a mug",
            "Put it in the drawer",
            "Take it out of the drawer",
            "Reposition the bottle",
            "Pick and place (with water)",
        ),
        (1,),
        "bottle",
    ),
    "C6": Hoi4dCategory(
        "Safe",
        ("Body of the Safe", "Right Hand", "Door", "Bottle"),
        ("Open and close the door", "Put something in it", "Take something out of it"),
        (3,),
        "safe door",
    ),
    "C7": Hoi4dCategory(
        "Bowl",
        ("Bowl", "Right Hand", "Ball"),
        (
            "Pick and place",
            "Put it in the drawer",
            "Take it out of the drawer",
            "Take the ball out of the bowl",
            "Put the ball in the bowl",
            "Pick and place (with ball)",
        ),
        (1,),
        "bowl",
    ),
    "C8": Hoi4dCategory(
        "Bucket",
        ("Body of the Bucket", "Right Hand", "Handle", "Body of the Bucket", "Handle", "Left Hand"),
        ("Pick and place", "Pour water into another bucket"),
        (3, 5),
        "bucket",
    ),
    "C9": Hoi4dCategory(
        "Scissors",
        ("Left Part of the Scissors", "Right Hand", "Right Part of the Scissors"),
        ("Pick and place", "Cut something"),
        (1, 3),
        "scissors",
    ),
    "C11": Hoi4dCategory(
        "Pliers",
        ("Left Part of the Pliers", "Right Hand", "Right Part of the Pliers"),
        ("Pick and place", "Take it out of the drawer", "Put it in the drawer", "Clamp something"),
        (1, 3),
        "pliers",
    ),
    "C12": Hoi4dCategory(
        "Kettle", ("Kettle", "Right Hand", "Mug"), ("Pick and place", "Pour water into a mug"), (1,), "kettle"
    ),
    "C13": Hoi4dCategory(
        "Knife",
        ("Knife", "Right Hand", "Apple"),
        ("Pick and place", "Take it out of the drawer", "Put it in the drawer", "Cut apple"),
        (1,),
        "knife",
    ),
    "C14": Hoi4dCategory(
        "Trash Can",
        ("Body of the Trash Can", "Right Hand", "Lid", "Bottle"),
        ("Open and close", "Throw something in it"),
        (3,),
        "trash can lid",
    ),
    "C17": Hoi4dCategory(
        "Lamp",
        ("Base", "Right Hand", "Tube", "Top Link", "Bottom Link", "Left Hand"),
        ("Pick and place", "Turn and fold", "Turn on and turn off"),
        (3,),
        "lamp",
    ),
    "C18": Hoi4dCategory(
        "Stapler",
        ("Base", "Right Hand", "Slot", "Lid", "Paper"),
        ("Pick and place", "Bind the paper"),
        (4,),
        "stapler",
    ),
    "C20": Hoi4dCategory(
        "Chair",
        ("Chair", "Right Hand", "Left Hand"),
        (
            "Pick and place to the original position",
            "Pick and place to the original position",
            "Pick and place to a new position",
            "Pick and place to a new position",
        ),
        (1,),
        "chair",
    ),
}

# HOI4D event names -> instruction verbs; other names are lower-cased and split ("TurnOn" -> "turn on").
EVENT_VERBS = {
    "pickup": "pick up",
    "putdown": "put down",
    "reachout": "reach for",
    "pickandplace": "pick and place",
}


def palette_color(label: int) -> tuple[int, int, int]:
    """PASCAL-VOC palette color of a label index (HOI4D's 2-D mask color coding)."""
    r = g = b = 0
    c = label
    for bit in range(8):
        r |= ((c >> 0) & 1) << (7 - bit)
        g |= ((c >> 1) & 1) << (7 - bit)
        b |= ((c >> 2) & 1) << (7 - bit)
        c >>= 3
    return r, g, b


def event_verb(event: str) -> str:
    key = re.sub(r"[\s_-]+", "", event).lower()
    if key in EVENT_VERBS:
        return EVENT_VERBS[key]
    spaced = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", event.strip())
    return re.sub(r"[\s_-]+", " ", spaced).lower()
