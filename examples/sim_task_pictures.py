"""One picture per a0_tabletop task: the first frame with its ground-truth waypoints drawn.

The contact point is the ringed dot (numbered 0), the post-contact waypoints follow it (numbered
1..T-1) along the line, exactly the T = 5 normalized waypoints the scripted expert hands to the
planner and `lerobot-a0-record` stores as the first frame's ``observation.waypoints``.

    python examples/sim_task_pictures.py --output pictures --robot panda --seed 0 --size 448
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

COLORS = [(255, 60, 60), (255, 160, 40), (250, 230, 50), (80, 220, 90), (70, 170, 255)]


def draw_ground_truth(image: np.ndarray, waypoints_uv: np.ndarray):
    """A PIL image of ``image`` with the waypoints (T, 2) normalized (u, v) drawn on it, the contact
    point ringed."""
    from PIL import Image, ImageDraw

    from lerobot_a0.camera import uv_to_pixels
    from lerobot_a0.visualization import draw_waypoints

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    height, width = image.shape[:2]
    points = uv_to_pixels(waypoints_uv, width, height)
    scale = max(width / 224, 1.0)
    line_width = int(2 * scale)
    draw_waypoints(
        draw,
        points,
        COLORS,
        line_width=line_width,
        line_color=(255, 255, 255),
        contact_radius=6 * scale,
        radius=4 * scale,
        numbered=True,
    )
    x, y = points[0]
    ring = 9 * scale  # 3 * scale outside the contact dot
    draw.ellipse([x - ring, y - ring, x + ring, y + ring], outline=(255, 255, 255), width=line_width)
    return picture


def main() -> None:
    from PIL import Image, ImageDraw

    from lerobot_a0.data.contract import ENV_PIXELS
    from lerobot_a0.robots import available_robots
    from lerobot_a0.sim.config import CAMERA
    from lerobot_a0.sim.env import A0TabletopEnv
    from lerobot_a0.sim.experts import ground_truth_waypoints
    from lerobot_a0.sim.tasks import available_tasks

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--output", default="pictures")
    parser.add_argument("--robot", default="panda", choices=available_robots())
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=448, help="image side in pixels")
    args = parser.parse_args()

    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    tiles = []
    for task in available_tasks():
        env = A0TabletopEnv(
            task=task, robot=args.robot, observation_height=args.size, observation_width=args.size
        )
        observation, _ = env.reset(seed=args.seed)
        picture = draw_ground_truth(observation[ENV_PIXELS][CAMERA], ground_truth_waypoints(env))
        ImageDraw.Draw(picture).text((6, 6), env.task_description, fill=(255, 255, 255))
        path = output / f"{task}_{args.robot}_seed{args.seed}.png"
        picture.save(path)
        tiles.append(picture)
        print(f"{path}: {env.task_description!r}")
        env.close()
    grid = Image.new("RGB", (args.size * len(tiles), args.size))
    for i, tile in enumerate(tiles):
        grid.paste(tile, (i * args.size, 0))
    grid.save(output / f"all_tasks_{args.robot}_seed{args.seed}.png")
    print(output / f"all_tasks_{args.robot}_seed{args.seed}.png")


if __name__ == "__main__":
    main()
