"""open_drawer: pull the drawer of a small cabinet open by its handle.

The cabinet stands on the table with its front turned towards the camera side. The drawer slides
out of the front on a slide joint. Its handle is a fin sticking out of the drawer front with a
cross bar at the end: a top-down grasp straddles the fin, and pulling hooks the fingers behind the
cross bar, so the pull does not rely on friction alone.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_a0.robots import RobotSpec

from .base import COLORS, TabletopTask, TaskOracle, add_geom, distractor_objects, wrap_half_pi, yaw_quat

CABINET_HALF_DEPTH = 0.11  # along the pull axis
CABINET_HALF_WIDTH = 0.13
CABINET_HEIGHT = 0.12
WALL = 0.005
DRAWER_TRAVEL = 0.15
HANDLE_HEIGHT = 0.075  # fin centre above the table
FIN_HALF = (0.03, 0.01, 0.008)  # along the pull axis, across, up
BAR_HALF = (0.008, 0.025, 0.012)
OPEN_FRACTION = 0.5  # success: opened past this share of the travel
PULL_FRACTION = 0.7  # the oracle pulls this far


class OpenDrawer(TabletopTask):
    name = "open_drawer"

    def __init__(self, rng: np.random.Generator, robot: RobotSpec, num_distractors: tuple[int, int] = (0, 2)):
        super().__init__(rng, robot)
        colors = list(rng.permutation(list(COLORS)))
        self.color = colors[0]
        # The front faces the -y side (towards the camera), turned by up to +-25 degrees.
        self.pull_angle = -np.pi / 2 + rng.uniform(-0.45, 0.45)
        self.pull_direction = np.array([np.cos(self.pull_angle), np.sin(self.pull_angle)])
        self.cabinet_yaw = self.pull_angle + np.pi  # the cabinet's local +x points away from its front
        grasp_offset = CABINET_HALF_DEPTH + FIN_HALF[0]
        while True:  # keep the handle inside the workspace before and after the pull
            center = np.array([rng.uniform(0.40, 0.60), rng.uniform(0.02, 0.20)])
            handle = center + grasp_offset * self.pull_direction
            pulled = handle + PULL_FRACTION * DRAWER_TRAVEL * self.pull_direction
            if all(0.33 <= p[0] <= 0.66 and -0.25 <= p[1] <= 0.25 for p in (handle, pulled)):
                break
        self.center = center
        self.body_rgba = [0.35 + 0.3 * rng.random()] * 3 + [1.0]
        self.front_rgba = list(COLORS[self.color])
        count = int(rng.integers(num_distractors[0], num_distractors[1] + 1))
        obstacles = [(center, 0.2), (handle, 0.08), (pulled, 0.1)]
        self.distractors = distractor_objects(rng, colors[1:], count, obstacles)
        self.word(rng, color=self.color)

    def build(self, spec: mujoco.MjSpec) -> None:
        hx, hy, h = CABINET_HALF_DEPTH, CABINET_HALF_WIDTH, CABINET_HEIGHT
        cabinet = spec.worldbody.add_body(
            name="cabinet", pos=[*self.center, 0.0], quat=yaw_quat(self.cabinet_yaw)
        )
        shell = {"rgba": self.body_rgba}
        add_geom(cabinet, "box", [hx, hy, WALL], [0, 0, WALL], name="cabinet_bottom", **shell)
        add_geom(cabinet, "box", [hx, hy, WALL], [0, 0, h - WALL], name="cabinet_top", **shell)
        add_geom(cabinet, "box", [WALL, hy, h / 2], [hx - WALL, 0, h / 2], name="cabinet_back", **shell)
        for side in (-1, 1):
            add_geom(cabinet, "box", [hx, WALL, h / 2], [0, side * (hy - WALL), h / 2], **shell)

        drawer = cabinet.add_body(name="drawer", pos=[0.0, 0.0, 0.0])
        drawer.add_joint(
            name="drawer_slide",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[-1.0, 0.0, 0.0],
            range=[0.0, DRAWER_TRAVEL],
            damping=3.0,
            frictionloss=0.3,
            armature=0.05,
        )
        inner_y, inner_h = hy - 2 * WALL - 0.003, h - 2 * WALL - 0.006
        front = {"rgba": self.front_rgba, "mass": 0.15}
        add_geom(
            drawer,
            "box",
            [0.008, hy - 0.004, h / 2 - 0.006],
            [-hx + 0.008, 0, h / 2],
            name="drawer_front",
            **front,
        )
        inside = {"rgba": [c * 0.8 for c in self.body_rgba[:3]] + [1.0], "mass": 0.1}
        add_geom(drawer, "box", [hx - 0.03, inner_y, 0.004], [-0.012, 0, 2 * WALL + 0.006], **inside)
        add_geom(
            drawer, "box", [0.004, inner_y, inner_h / 3], [hx - 0.046, 0, 2 * WALL + inner_h / 3], **inside
        )
        for side in (-1, 1):
            add_geom(
                drawer,
                "box",
                [hx - 0.03, 0.004, inner_h / 3],
                [-0.012, side * inner_y, 2 * WALL + inner_h / 3],
                **inside,
            )
        handle = {"rgba": [0.2, 0.2, 0.22, 1.0], "mass": 0.05, "friction": [1.5, 0.01, 0.001]}
        add_geom(drawer, "box", FIN_HALF, [-hx - FIN_HALF[0], 0, HANDLE_HEIGHT], name="drawer_fin", **handle)
        add_geom(
            drawer,
            "box",
            BAR_HALF,
            [-hx - 2 * FIN_HALF[0] - BAR_HALF[0], 0, HANDLE_HEIGHT],
            name="drawer_bar",
            **handle,
        )
        spec.add_exclude(bodyname1="cabinet", bodyname2="drawer")
        for obj in self.distractors:
            obj.build(spec)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        super().bind(model, data)
        self._joint_qpos = model.jnt_qposadr[model.joint("drawer_slide").id]
        self._fin = model.geom("drawer_fin").id

    def opening(self, data: mujoco.MjData) -> float:
        """How far the drawer is pulled out (m)."""
        return float(data.qpos[self._joint_qpos])

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return self.opening(data) >= OPEN_FRACTION * DRAWER_TRAVEL

    def metrics(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        return {"drawer_open_fraction": self.opening(data) / DRAWER_TRAVEL}

    def oracle(self, model: mujoco.MjModel, data: mujoco.MjData) -> TaskOracle:
        fin_center = data.geom_xpos[self._fin].copy()
        top = fin_center + np.array([0.0, 0.0, FIN_HALF[2]])
        remaining = max(PULL_FRACTION * DRAWER_TRAVEL - self.opening(data), 0.0)
        steps = np.linspace(0.0, remaining, 5)[:, None]
        path = top + steps * np.array([*self.pull_direction, 0.0])
        return TaskOracle(
            interaction="grasp",
            contact_point=top,
            object_path=path,
            grasp_point=fin_center,
            grasp_yaw=wrap_half_pi(self.pull_angle + np.pi / 2),  # close across the fin
            release_at_end=True,
            target_name=f"{self.color} drawer",
            target_body="drawer",
        )
