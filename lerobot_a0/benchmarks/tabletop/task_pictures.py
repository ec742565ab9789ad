"""One picture per task: the scene as the policy sees it, optionally annotated.

    python -m lerobot_a0.benchmarks.tabletop.task_pictures --output pictures/ --robot panda --seed 0 --oracle

``--oracle`` draws the raw ground truth of `A0TabletopEnv.task_oracle` (contact point as a ring,
object path as a polyline) using `A0TabletopEnv.project_points`; other annotators (e.g. the
experts' 2-D waypoints) plug in through ``render_task_pictures(annotate=...)``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from lerobot_a0.data.contract import ENV_PIXELS
from lerobot_a0.sim.config import CAMERA
from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.tasks import available_tasks
from lerobot_a0.visualization import draw_waypoints

Annotator = Callable[[A0TabletopEnv, Image.Image], Image.Image]


def draw_oracle(env: A0TabletopEnv, image: Image.Image) -> Image.Image:
    """Contact point (ring) and object path (polyline, dot per point) of the episode's oracle."""
    oracle = env.task_oracle()
    scale = np.array(image.size) / np.array(env.image_size[::-1])  # pictures may be upscaled
    path = env.project_points(oracle.object_path) * scale
    contact = env.project_points(oracle.contact_point[None])[0] * scale
    draw = ImageDraw.Draw(image)
    dot = 1.5 * scale[0]  # the path starts at the contact point: its dot sits inside the ring
    line_width = max(1, int(scale[0]))
    draw_waypoints(
        draw, path, (255, 230, 0), line_width=line_width, contact_radius=dot, radius=dot, outline=None
    )
    r = 4 * scale[0]
    draw.ellipse(
        [contact[0] - r, contact[1] - r, contact[0] + r, contact[1] + r],
        outline=(255, 0, 60),
        width=line_width,
    )
    return image


def render_task_pictures(
    output: Path,
    robot: str = "panda",
    seed: int = 0,
    size: int = 448,
    annotate: Annotator | None = None,
    tasks: list[str] | None = None,
) -> list[Path]:
    """Write ``<task>.png`` for every task (seeded scene at reset, rendered at ``size`` px) and
    return the paths. The caption line (instruction) is printed, not drawn."""
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    paths = []
    for task in tasks or available_tasks():
        env = A0TabletopEnv(
            task=task, robot=robot, observation_height=size, observation_width=size, obs_mode="rgb"
        )
        try:
            obs, _ = env.reset(seed=seed)
            image = Image.fromarray(obs[ENV_PIXELS][CAMERA])
            if annotate is not None:
                image = annotate(env, image)
            path = output / f"{task}.png"
            image.save(path)
            print(f"{path}: {env.task_description}")
            paths.append(path)
        finally:
            env.close()
    return paths


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--output", type=Path, required=True, help="folder for the PNG files")
    parser.add_argument("--robot", default="panda", choices=["panda", "kinova_gen3"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=448, help="picture width and height in pixels")
    parser.add_argument(
        "--oracle", action="store_true", help="draw the oracle's contact point and object path"
    )
    args = parser.parse_args(argv)
    render_task_pictures(args.output, args.robot, args.seed, args.size, draw_oracle if args.oracle else None)


if __name__ == "__main__":
    main()
