"""place_object: put the named object on the plate (distractor objects around it)."""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_a0.robots import RobotSpec

from .base import (
    COLORS,
    TabletopTask,
    TaskOracle,
    add_geom,
    body_geoms,
    in_contact,
    random_object,
    sample_layout,
    wrap_half_pi,
)

PLATE_RADIUS = 0.075
PLATE_HALF_HEIGHT = 0.005
LIFT_HEIGHT = 0.12  # how far above its start the object is carried
RELEASE_CLEARANCE = 0.005  # the object is let go this far above the plate
RESTING_SPEED = 0.05  # m/s


class PlaceObject(TabletopTask):
    name = "place_object"

    def __init__(self, rng: np.random.Generator, robot: RobotSpec, num_distractors: tuple[int, int] = (1, 2)):
        super().__init__(rng, robot)
        colors = list(rng.permutation(list(COLORS)))
        count = 1 + int(rng.integers(num_distractors[0], num_distractors[1] + 1))
        self.objects = [
            random_object(rng, "target" if i == 0 else f"object{i}", colors[i]) for i in range(count)
        ]
        plate_and_objects = sample_layout(
            rng, [PLATE_RADIUS + 0.01] + [o.footprint_radius for o in self.objects], gap=0.03
        )
        self.plate_xy = plate_and_objects[0]
        for obj, center in zip(self.objects, plate_and_objects[1:], strict=True):
            obj.xy = center
        self.plate_rgba = [0.92, 0.92, 0.88, 1.0] if rng.random() < 0.5 else [0.75, 0.85, 0.95, 1.0]
        self.target = self.objects[0]
        self.word(rng, color=self.target.color, shape=self.target.shape)

    def build(self, spec: mujoco.MjSpec) -> None:
        plate = spec.worldbody.add_body(name="plate", pos=[*self.plate_xy, 0.0])
        add_geom(
            plate,
            "cylinder",
            [PLATE_RADIUS, PLATE_HALF_HEIGHT],
            [0, 0, PLATE_HALF_HEIGHT],
            name="plate_geom",
            rgba=self.plate_rgba,
        )
        # A rim that reads as a plate in the image; visual only so objects slide on freely.
        add_geom(
            plate,
            "cylinder",
            [PLATE_RADIUS * 0.8, 0.0004],
            [0, 0, 2 * PLATE_HALF_HEIGHT + 0.0004],
            rgba=[0.8 * c for c in self.plate_rgba[:3]] + [1.0],
            contype=0,
            conaffinity=0,
        )
        for obj in self.objects:
            obj.build(spec)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        super().bind(model, data)
        self._target_body = model.body(self.target.body).id
        self._target_geoms = body_geoms(model, [self.target.body])
        self._plate_geoms = {model.geom("plate_geom").id}
        self._target_dof = model.jnt_dofadr[model.joint(f"{self.target.body}_free").id]

    @property
    def plate_top(self) -> float:
        return 2 * PLATE_HALF_HEIGHT

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        position = data.xpos[self._target_body]
        on_plate = np.linalg.norm(position[:2] - self.plate_xy) <= PLATE_RADIUS
        resting = np.linalg.norm(data.qvel[self._target_dof : self._target_dof + 3]) < RESTING_SPEED
        touches_plate = in_contact(data, self._target_geoms, self._plate_geoms)
        released = not in_contact(data, self._target_geoms, self._gripper_geoms)
        return bool(on_plate and resting and touches_plate and released)

    def metrics(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        return {"distance_to_plate": float(np.linalg.norm(data.xpos[self._target_body][:2] - self.plate_xy))}

    def oracle(self, model: mujoco.MjModel, data: mujoco.MjData) -> TaskOracle:
        center = data.xpos[self._target_body].copy()
        rotation = data.xmat[self._target_body].reshape(3, 3)
        top = center + np.array([0.0, 0.0, self.target.half_height])
        lifted = top + np.array([0.0, 0.0, LIFT_HEIGHT])
        placed = np.array([*self.plate_xy, self.plate_top + 2 * self.target.half_height + RELEASE_CLEARANCE])
        above_plate = np.array([*self.plate_xy, lifted[2]])
        path = np.stack([top, lifted, (lifted + above_plate) / 2, above_plate, placed])
        yaw = np.pi / 2  # the home orientation: fingers closing along world y
        if self.target.shape == "block":
            # Close across a pair of faces; of the four, take the one nearest the home orientation.
            face = np.arctan2(rotation[1, 0], rotation[0, 0])
            yaw += (face - yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4
        return TaskOracle(
            interaction="grasp",
            contact_point=top,
            object_path=path,
            grasp_point=center,
            grasp_yaw=wrap_half_pi(yaw),
            release_at_end=True,
            target_name=self.target.name,
            target_body=self.target.body,
        )
