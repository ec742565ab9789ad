"""What every tabletop task shares: the oracle record, the task interface, colours, layout
sampling and small MjSpec helpers.

A task instance is one randomised episode: its constructor draws everything (poses, colours,
distractors, the instruction) from the episode's random generator, so the same seed gives the
same scene. `build` adds the objects to the scene spec; after compiling, `bind` resolves ids;
`after_substep` runs after every physics step (latches such as "button was pressed");
`is_success` and `oracle` read the simulator state.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import mujoco
import numpy as np

from lerobot_a0.robots import RobotSpec

from ..scene import SCENE_CONAFFINITY, SCENE_CONTYPE
from ..wordings import instruction, wording_generator

# Named colours for objects; every scene uses each colour at most once so instructions are unambiguous.
COLORS: dict[str, tuple[float, float, float, float]] = {
    "red": (0.85, 0.12, 0.12, 1.0),
    "green": (0.15, 0.65, 0.2, 1.0),
    "blue": (0.12, 0.3, 0.85, 1.0),
    "yellow": (0.95, 0.82, 0.1, 1.0),
    "orange": (0.98, 0.5, 0.08, 1.0),
    "purple": (0.5, 0.2, 0.7, 1.0),
    "pink": (0.95, 0.45, 0.7, 1.0),
    "cyan": (0.1, 0.75, 0.8, 1.0),
}

# Stiffer than MuJoCo's default (0.02 s) so a 70-100 N grasp does not press objects into the table.
OBJECT_SOLREF = [0.005, 1.0]

# Where task elements are placed: in front of the robot, inside both arms' top-down workspace.
WORKSPACE_X = (0.34, 0.66)
WORKSPACE_Y = (-0.24, 0.24)


@dataclass
class TaskOracle:
    """Ground truth for scripted experts, in world coordinates (= robot base frame, metres).

    interaction: "grasp" (close the gripper on the object) or "press" (push with the closed gripper).
    contact_point: (3,) the visible surface point to grasp or press (top centre of the part); its
        projection is the first ground-truth waypoint.
    object_path: (N, 3) where the contact point should go after contact, starting at
        ``contact_point`` (place: lift, carry over the plate, lower; drawer: the handle's pull line;
        button: the press stroke; wipe: lift, carry onto the board, zig-zag over the marks, lift).
        The projections of these points are the post-contact waypoints.
    grasp_point: (3,) where the TCP should be at contact (inside the part; for a press, the
        contact point itself, the closed fingertips touching it).
    grasp_yaw: world yaw (rad) of the finger-closing direction (TCP x axis) for a top-down
        grasp, in [-pi/2, pi/2).
    approach: (3,) unit approach direction (TCP z axis); (0, 0, -1) is top-down.
    release_at_end: open the gripper after the last path point.
    target_name: the object the instruction names.
    target_body: the MuJoCo body that moves with the contact point.
    """

    interaction: str
    contact_point: np.ndarray
    object_path: np.ndarray
    grasp_point: np.ndarray
    grasp_yaw: float
    release_at_end: bool
    target_name: str
    target_body: str
    approach: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))


def wrap_half_pi(angle: float) -> float:
    """An angle of an undirected axis, folded into [-pi/2, pi/2)."""
    return float((angle + np.pi / 2) % np.pi - np.pi / 2)


def yaw_quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


class LayoutError(RuntimeError):
    """This draw of a scene left no room for its objects; a fresh draw of the whole scene usually fits
    (`tasks.make_task` redraws)."""


def sample_layout(
    rng: np.random.Generator,
    radii: list[float],
    x_range: tuple[float, float] = WORKSPACE_X,
    y_range: tuple[float, float] = WORKSPACE_Y,
    gap: float = 0.02,
    obstacles: list[tuple[np.ndarray, float]] = (),
    attempts: int = 200,
) -> list[np.ndarray]:
    """Non-overlapping (x, y) centres for discs of the given radii, clear of ``obstacles``
    ((centre, radius) pairs), by rejection sampling in the given box (restarting the whole layout
    when one disc finds no room). Raises ValueError if the discs cannot fit in the box at all, and
    `LayoutError` if this draw's obstacles left no room in ``attempts`` tries."""
    _check_room(radii, x_range, y_range, gap)
    for _ in range(attempts):
        centers = _try_layout(rng, radii, x_range, y_range, gap, obstacles)
        if centers is not None:
            return centers
    raise LayoutError(
        f"Could not place {len(radii)} objects without overlap in x={x_range}, y={y_range} clear of "
        f"{len(obstacles)} obstacles in {attempts} tries."
    )


def _try_layout(rng, radii, x_range, y_range, gap, obstacles) -> list[np.ndarray] | None:
    """One pass of the rejection sampler: the centres, or None when a disc found no room."""
    placed: list[tuple[np.ndarray, float]] = list(obstacles)
    for radius in radii:
        for _ in range(50):
            center = np.array([rng.uniform(*x_range), rng.uniform(*y_range)])
            if all(np.linalg.norm(center - c) >= radius + r + gap for c, r in placed):
                placed.append((center, radius))
                break
        else:
            return None
    return [center for center, _ in placed[len(obstacles) :]]


def _check_room(radii, x_range, y_range, gap) -> None:
    """Fail fast where no draw can succeed: the discs grown by gap / 2 must not overlap and lie in the
    box grown by the largest of them, so their areas cannot add up to more than its area."""
    if not radii:
        return
    grown = np.asarray(radii, dtype=float) + gap / 2
    needed = float(np.pi * np.sum(grown**2))
    room = (x_range[1] - x_range[0] + 2 * grown.max()) * (y_range[1] - y_range[0] + 2 * grown.max())
    if needed > room:
        raise ValueError(
            f"{len(radii)} objects of radius up to {max(radii):.3f} m with {gap} m gaps cannot fit without "
            f"overlap in x={x_range}, y={y_range} (they need {needed:.3f} m^2, the box offers {room:.3f}); "
            "use fewer or smaller objects."
        )


def add_geom(body: mujoco.MjsBody, kind: str, size, pos=(0.0, 0.0, 0.0), **attributes) -> mujoco.MjsGeom:
    """A scene geom ("box" half extents / "cylinder" (radius, half height)) that collides with the
    robot's hand and arm."""
    types = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}
    size = list(size) + [0.0] * (3 - len(size))
    attributes.setdefault("solref", OBJECT_SOLREF)
    attributes.setdefault("contype", SCENE_CONTYPE)
    attributes.setdefault("conaffinity", SCENE_CONAFFINITY)
    return body.add_geom(type=types[kind], size=size, pos=list(pos), **attributes)


@dataclass
class TableObject:
    """A small graspable object (box or upright cylinder) with a free joint."""

    name: str  # e.g. "red block"
    body: str  # MuJoCo body name
    shape: str  # "block" | "cylinder"
    color: str
    half_width: float  # half of the footprint (box half extent / cylinder radius)
    half_height: float
    xy: np.ndarray
    yaw: float

    @property
    def footprint_radius(self) -> float:
        return self.half_width * (np.sqrt(2.0) if self.shape == "block" else 1.0)

    def build(self, spec: mujoco.MjSpec) -> None:
        body = spec.worldbody.add_body(
            name=self.body, pos=[*self.xy, self.half_height], quat=yaw_quat(self.yaw)
        )
        body.add_freejoint(name=f"{self.body}_free")
        kind = "box" if self.shape == "block" else "cylinder"
        size = (
            [self.half_width, self.half_width, self.half_height]
            if self.shape == "block"
            else [self.half_width, self.half_height]
        )
        add_geom(
            body,
            kind,
            size,
            name=f"{self.body}_geom",
            rgba=list(COLORS[self.color]),
            mass=0.06,
            friction=[1.0, 0.01, 0.001],
            condim=4,
        )


def random_object(rng: np.random.Generator, body: str, color: str, xy=None) -> TableObject:
    shape = str(rng.choice(["block", "cylinder"]))
    return TableObject(
        name=f"{color} {shape}",
        body=body,
        shape=shape,
        color=color,
        half_width=float(rng.uniform(0.017, 0.022)),
        half_height=float(rng.uniform(0.022, 0.03)),
        xy=np.zeros(2) if xy is None else np.asarray(xy, dtype=float),
        yaw=float(rng.uniform(-np.pi, np.pi)),
    )


def body_geoms(model: mujoco.MjModel, body_names) -> set[int]:
    ids = {model.body(name).id for name in body_names}
    return {g for g in range(model.ngeom) if model.geom_bodyid[g] in ids}


def gripper_geoms(model: mujoco.MjModel, robot: RobotSpec) -> set[int]:
    return body_geoms(model, [robot.hand_body, f"{robot.name}_left_finger", f"{robot.name}_right_finger"])


def in_contact(data: mujoco.MjData, geoms_a: set[int], geoms_b: set[int]) -> bool:
    for contact in data.contact[: data.ncon]:
        g1, g2 = int(contact.geom1), int(contact.geom2)
        if (g1 in geoms_a and g2 in geoms_b) or (g1 in geoms_b and g2 in geoms_a):
            return True
    return False


class TabletopTask(ABC):
    """One randomised episode of a task; see the module docstring for the life cycle."""

    name: ClassVar[str]

    def __init__(self, rng: np.random.Generator, robot: RobotSpec):
        self.robot = robot
        self.instruction = ""  # set by subclasses with `word`

    def word(self, rng: np.random.Generator, **facts: str) -> None:
        """Word the instruction from the training wordings (`sim.wordings`); ``facts`` name the target
        (``color``, and for place_object ``shape``). The wording comes from a child of ``rng``, so
        the scene does not depend on it, and `reword` can word the same scene from another split."""
        self._wording_seed = wording_generator(rng).bit_generator.seed_seq
        self._wording_facts = facts
        self.reword("train")

    def reword(self, split: str) -> None:
        """Word this scene's instruction from ``split`` ("train" or "heldout"); deterministic per scene."""
        self.instruction = instruction(
            self.name, np.random.default_rng(self._wording_seed), split, **self._wording_facts
        )

    @abstractmethod
    def build(self, spec: mujoco.MjSpec) -> None:
        """Add this episode's objects to the scene spec."""

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Resolve ids in the compiled model and reset per-episode bookkeeping."""
        self._gripper_geoms = gripper_geoms(model, self.robot)

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:  # noqa: B027  (optional hook)
        """Bookkeeping after each physics step (default: nothing)."""

    @abstractmethod
    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool: ...

    def metrics(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        """Task-specific progress numbers reported in ``info``."""
        return {}

    @abstractmethod
    def oracle(self, model: mujoco.MjModel, data: mujoco.MjData) -> TaskOracle: ...


def distractor_objects(
    rng: np.random.Generator, colors: list[str], count: int, obstacles: list[tuple[np.ndarray, float]]
) -> list[TableObject]:
    """``count`` small objects placed clear of the task's own elements."""
    objects = [random_object(rng, f"distractor{i}", color) for i, color in enumerate(colors[:count])]
    centers = sample_layout(rng, [o.footprint_radius for o in objects], gap=0.03, obstacles=obstacles)
    for obj, center in zip(objects, centers, strict=True):
        obj.xy = center
    return objects
