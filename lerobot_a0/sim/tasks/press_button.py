"""press_button: press the named button, not one of the distractor buttons.

Each button is a coloured cap on a spring-loaded vertical slide joint inside a dark housing. A
button counts as pressed once its cap has gone down past half of its travel; presses are latched
for the episode, so touching a distractor first is a failure even if the target follows.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_a0.robots import RobotSpec

from .base import COLORS, TabletopTask, TaskOracle, add_geom, distractor_objects, sample_layout

HOUSING_RADIUS = 0.032
HOUSING_HALF_HEIGHT = 0.01
CAP_RADIUS = 0.022
CAP_HALF_HEIGHT = 0.01
TRAVEL = 0.012
PRESSED_FRACTION = 0.5
SPRING_STIFFNESS = 300.0  # N/m; with the preload below a full press takes ~5 N
SPRING_PRELOAD = 0.005  # m the spring is compressed at rest


class PressButton(TabletopTask):
    name = "press_button"

    def __init__(
        self,
        rng: np.random.Generator,
        robot: RobotSpec,
        num_buttons: tuple[int, int] = (2, 4),
        num_distractor_objects: tuple[int, int] = (0, 1),
    ):
        super().__init__(rng, robot)
        colors = list(rng.permutation(list(COLORS)))
        count = int(rng.integers(num_buttons[0], num_buttons[1] + 1))
        self.colors = colors[:count]  # index 0 is the target
        self.centers = sample_layout(rng, [HOUSING_RADIUS] * count, gap=0.045)
        objects = int(rng.integers(num_distractor_objects[0], num_distractor_objects[1] + 1))
        obstacles = [(c, HOUSING_RADIUS + 0.03) for c in self.centers]
        self.distractors = distractor_objects(rng, colors[count:], objects, obstacles)
        self.word(rng, color=self.colors[0])

    @property
    def cap_rest_top(self) -> float:
        return 2 * HOUSING_HALF_HEIGHT + 2 * CAP_HALF_HEIGHT

    def build(self, spec: mujoco.MjSpec) -> None:
        for i, (color, center) in enumerate(zip(self.colors, self.centers, strict=True)):
            housing = spec.worldbody.add_body(name=f"button{i}_housing", pos=[*center, 0.0])
            add_geom(
                housing,
                "cylinder",
                [HOUSING_RADIUS, HOUSING_HALF_HEIGHT],
                [0, 0, HOUSING_HALF_HEIGHT],
                rgba=[0.15, 0.15, 0.17, 1.0],
            )
            cap = housing.add_body(
                name=f"button{i}", pos=[0.0, 0.0, 2 * HOUSING_HALF_HEIGHT + CAP_HALF_HEIGHT]
            )
            joint = cap.add_joint(
                name=f"button{i}_slide",
                type=mujoco.mjtJoint.mjJNT_SLIDE,
                axis=[0.0, 0.0, 1.0],
                range=[-TRAVEL, 0.0],
                springref=SPRING_PRELOAD,
                damping=2.0,
                armature=0.01,
                solref_limit=[0.004, 1.0],
            )
            joint.stiffness[0] = SPRING_STIFFNESS
            add_geom(
                cap,
                "cylinder",
                [CAP_RADIUS, CAP_HALF_HEIGHT],
                name=f"button{i}_cap",
                rgba=list(COLORS[color]),
                mass=0.02,
                friction=[1.0, 0.01, 0.001],
            )
            spec.add_exclude(bodyname1=f"button{i}_housing", bodyname2=f"button{i}")
        for obj in self.distractors:
            obj.build(spec)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        super().bind(model, data)
        self._qpos = np.array(
            [model.jnt_qposadr[model.joint(f"button{i}_slide").id] for i in range(len(self.colors))]
        )
        self._caps = [model.geom(f"button{i}_cap").id for i in range(len(self.colors))]
        self.pressed = np.zeros(len(self.colors), dtype=bool)

    def depression(self, data: mujoco.MjData) -> np.ndarray:
        """How far each cap is pushed down (m), target first."""
        return -data.qpos[self._qpos]

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.pressed |= self.depression(data) >= PRESSED_FRACTION * TRAVEL

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return bool(self.pressed[0] and not self.pressed[1:].any())

    def metrics(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        return {
            "target_pressed": float(self.pressed[0]),
            "distractors_pressed": float(self.pressed[1:].sum()),
        }

    def oracle(self, model: mujoco.MjModel, data: mujoco.MjData) -> TaskOracle:
        top = data.geom_xpos[self._caps[0]] + np.array([0.0, 0.0, CAP_HALF_HEIGHT])
        bottom = top - np.array([0.0, 0.0, 0.9 * TRAVEL])  # most of the stroke, short of the hard stop
        return TaskOracle(
            interaction="press",
            contact_point=top,
            object_path=np.stack([top, bottom]),
            grasp_point=top.copy(),
            grasp_yaw=-np.pi / 2,  # any yaw works with closed fingers; keep the home orientation
            release_at_end=False,
            target_name=f"{self.colors[0]} button",
            target_body="button0",
        )
