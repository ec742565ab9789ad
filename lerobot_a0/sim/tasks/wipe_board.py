"""wipe_board: grasp the eraser and wipe the marks off the board.

Marks are thin dark patches on a white board (visual only). A mark is wiped when the eraser's
felt passes over it close to the board surface; wiped marks disappear from the image. Success:
at least ``WIPED_SHARE`` of the marks wiped.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_a0.robots import RobotSpec

from .base import (
    COLORS,
    TabletopTask,
    TaskOracle,
    add_geom,
    distractor_objects,
    sample_layout,
    wrap_half_pi,
    yaw_matrix,
    yaw_quat,
)

BOARD_HALF = (0.1, 0.13, 0.004)
MARK_RADIUS = 0.01
MARK_REGION_HALF = (0.045, 0.065)  # marks lie in this rectangle (board frame) around a random centre
NUM_MARKS = (6, 10)
ERASER_HALF = (0.03, 0.017, 0.018)  # long, narrow (grasped across), height
FELT_HALF_HEIGHT = 0.003
WIPE_HEIGHT = 0.006  # the felt must be this close to the board surface to wipe
WIPED_SHARE = 0.75
LIFT_HEIGHT = 0.08
PRESS_DEPTH = 0.002  # the oracle path pushes the eraser this far into the board


class WipeBoard(TabletopTask):
    name = "wipe_board"

    def __init__(self, rng: np.random.Generator, robot: RobotSpec, num_distractors: tuple[int, int] = (0, 1)):
        super().__init__(rng, robot)
        colors = list(rng.permutation(list(COLORS)))
        self.color = colors[0]
        self.board_yaw = float(rng.uniform(-0.3, 0.3))
        board_radius = float(np.hypot(*BOARD_HALF[:2]))
        eraser_radius = float(np.hypot(*ERASER_HALF[:2]))
        (self.board_xy,) = sample_layout(rng, [board_radius], x_range=(0.44, 0.56), y_range=(-0.12, 0.12))
        (self.eraser_xy,) = sample_layout(
            rng, [eraser_radius], gap=0.03, obstacles=[(self.board_xy, board_radius)]
        )
        self.eraser_yaw = float(rng.uniform(-np.pi, np.pi))
        region_center = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.04, 0.04)])
        count = int(rng.integers(NUM_MARKS[0], NUM_MARKS[1] + 1))
        self.marks_local = region_center + rng.uniform(-1, 1, size=(count, 2)) * np.array(MARK_REGION_HALF)
        self.mark_shade = float(rng.uniform(0.05, 0.3))
        obstacles = [(self.board_xy, board_radius), (self.eraser_xy, eraser_radius)]
        self.distractors = distractor_objects(
            rng, colors[1:], int(rng.integers(num_distractors[0], num_distractors[1] + 1)), obstacles
        )
        self.word(rng, color=self.color)

    @property
    def board_top(self) -> float:
        return 2 * BOARD_HALF[2]

    @property
    def marks_world(self) -> np.ndarray:
        return self.board_xy + self.marks_local @ yaw_matrix(self.board_yaw).T

    def build(self, spec: mujoco.MjSpec) -> None:
        board = spec.worldbody.add_body(
            name="board", pos=[*self.board_xy, 0.0], quat=yaw_quat(self.board_yaw)
        )
        add_geom(
            board,
            "box",
            BOARD_HALF,
            [0, 0, BOARD_HALF[2]],
            name="board_geom",
            rgba=[0.96, 0.96, 0.96, 1.0],
            friction=[0.3, 0.005, 0.0001],
        )
        frame_rgba = [0.55, 0.55, 0.58, 1.0]
        for sx, sy, hx, hy in ((1, 0, 0.006, BOARD_HALF[1]), (0, 1, BOARD_HALF[0], 0.006)):
            for sign in (-1, 1):
                pos = [sign * sx * BOARD_HALF[0], sign * sy * BOARD_HALF[1], 2 * BOARD_HALF[2] + 0.0005]
                add_geom(board, "box", [hx, hy, 0.0005], pos, rgba=frame_rgba, contype=0, conaffinity=0)
        for k, (x, y) in enumerate(self.marks_local):
            add_geom(
                board,
                "cylinder",
                [MARK_RADIUS, 0.0004],
                [x, y, self.board_top + 0.0004],
                name=f"mark{k}",
                rgba=[self.mark_shade] * 3 + [1.0],
                contype=0,
                conaffinity=0,
            )

        eraser = spec.worldbody.add_body(
            name="eraser", pos=[*self.eraser_xy, ERASER_HALF[2]], quat=yaw_quat(self.eraser_yaw)
        )
        eraser.add_freejoint(name="eraser_free")
        grip = ERASER_HALF[2] - FELT_HALF_HEIGHT
        add_geom(
            eraser,
            "box",
            [ERASER_HALF[0], ERASER_HALF[1], grip],
            [0, 0, FELT_HALF_HEIGHT],
            name="eraser_grip",
            rgba=list(COLORS[self.color]),
            mass=0.05,
            friction=[1.0, 0.01, 0.001],
            condim=4,
        )
        add_geom(
            eraser,
            "box",
            [ERASER_HALF[0], ERASER_HALF[1], FELT_HALF_HEIGHT],
            [0, 0, -grip],
            name="eraser_felt",
            rgba=[0.25, 0.25, 0.27, 1.0],
            mass=0.01,
            friction=[0.3, 0.005, 0.0001],
        )
        for obj in self.distractors:
            obj.build(spec)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        super().bind(model, data)
        self._eraser = model.body("eraser").id
        self._marks = [model.geom(f"mark{k}").id for k in range(len(self.marks_local))]
        self._mark_rgba = model.geom_rgba[self._marks].copy()
        self.wiped = np.zeros(len(self._marks), dtype=bool)
        self._marks_xy = self.marks_world

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        rotation = data.xmat[self._eraser].reshape(3, 3)
        if rotation[2, 2] < 0.9:  # tipped over: its felt is not facing the board
            return
        felt_bottom = data.xpos[self._eraser][2] - ERASER_HALF[2]
        if felt_bottom > self.board_top + WIPE_HEIGHT:
            return
        local = (self._marks_xy - data.xpos[self._eraser][:2]) @ rotation[:2, :2]
        under = np.all(np.abs(local) <= np.array(ERASER_HALF[:2]) + MARK_RADIUS / 2, axis=1)
        newly = under & ~self.wiped
        if newly.any():
            self.wiped |= newly
            model.geom_rgba[np.asarray(self._marks)[newly], 3] = 0.0  # alpha 0: no longer drawn

    def wiped_share(self) -> float:
        return float(self.wiped.mean())

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return self.wiped_share() >= WIPED_SHARE

    def metrics(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        return {"wiped_share": self.wiped_share()}

    def oracle(self, model: mujoco.MjModel, data: mujoco.MjData) -> TaskOracle:
        center = data.xpos[self._eraser].copy()
        rotation = data.xmat[self._eraser].reshape(3, 3)
        top = center + np.array([0.0, 0.0, ERASER_HALF[2]])
        lifted = top + np.array([0.0, 0.0, LIFT_HEIGHT])
        wipe_z = self.board_top + 2 * ERASER_HALF[2] - PRESS_DEPTH
        strokes = self._zig_zag(rotation)
        path = [top, lifted, np.array([*strokes[0], lifted[2]])]
        path += [np.array([*p, wipe_z]) for p in strokes]
        path.append(np.array([*strokes[-1], lifted[2]]))
        eraser_yaw = np.arctan2(rotation[1, 0], rotation[0, 0])
        return TaskOracle(
            interaction="grasp",
            contact_point=top,
            object_path=np.stack(path),
            grasp_point=center,
            grasp_yaw=wrap_half_pi(eraser_yaw + np.pi / 2),  # close across the narrow side
            release_at_end=True,
            target_name=f"{self.color} eraser",
            target_body="eraser",
        )

    def _zig_zag(self, eraser_rotation: np.ndarray) -> np.ndarray:
        """Stroke end points (world xy) sweeping the unwiped marks along the board's y axis; rows
        are spaced by 80% of the eraser's footprint across the stroke (its yaw stays as grasped)."""
        board = yaw_matrix(self.board_yaw)
        remaining = self.marks_local[~self.wiped] if (~self.wiped).any() else self.marks_local
        eraser_in_board = board.T @ eraser_rotation[:2, :2]
        # Footprint half extents of the eraser in the board frame.
        reach = np.abs(eraser_in_board) @ np.array(ERASER_HALF[:2])
        lo, hi = remaining.min(axis=0), remaining.max(axis=0)
        spacing = 1.6 * reach[0]
        rows = max(1, int(np.ceil((hi[0] - lo[0]) / spacing)) + 1) if hi[0] - lo[0] > spacing / 2 else 1
        xs = np.linspace(lo[0], hi[0], rows) if rows > 1 else np.array([(lo[0] + hi[0]) / 2])
        y_ends = (lo[1] - reach[1] / 2, hi[1] + reach[1] / 2)
        points = []
        for i, x in enumerate(xs):
            ends = y_ends if i % 2 == 0 else y_ends[::-1]
            points += [(x, ends[0]), (x, ends[1])]
        return self.board_xy + np.array(points) @ board.T
