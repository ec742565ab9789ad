"""The dry run: predicted waypoints and the planned gripper path drawn on the camera image."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_a0.camera import project, uv_to_pixels
from lerobot_a0.visualization import draw_waypoints

WAYPOINT_COLORS = [(255, 40, 40), (255, 160, 0), (255, 230, 0), (120, 220, 0), (0, 200, 255)]
PATH_COLOR = (40, 255, 120)


def draw_plan(
    rgb: np.ndarray,
    waypoints_uv: np.ndarray,
    tcp_path: np.ndarray,
    intrinsics: np.ndarray,
    camera_to_base: np.ndarray,
) -> np.ndarray:
    """RGB image with the planned TCP path (green line, start dot) and the waypoints (numbered dots:
    0 = contact point, red)."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(np.ascontiguousarray(rgb))
    draw = ImageDraw.Draw(image)
    height, width = rgb.shape[:2]
    scale = max(1, round(max(height, width) / 320))
    pixels, depth = project(tcp_path, intrinsics, camera_to_base)
    visible = [(float(x), float(y)) for x, y in pixels[depth > 0]]
    if len(visible) > 1:
        draw.line(visible, fill=PATH_COLOR, width=scale)
    if visible:
        (x, y), r = visible[0], 2 * scale
        draw.ellipse((x - r, y - r, x + r, y + r), fill=PATH_COLOR)
    draw_waypoints(
        draw,
        uv_to_pixels(waypoints_uv, width, height),
        WAYPOINT_COLORS,
        line_width=0,
        contact_radius=4 * scale,
        radius=3 * scale,
        numbered=True,
    )
    return np.array(image)


def save_png(image: np.ndarray, path: Path) -> Path:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)
    return path


def ask_to_execute(preview: Path, read=input) -> bool:
    """Ask on stdin; only an explicit yes moves the arm (EOF, an empty line or anything else: no)."""
    try:
        answer = read(f"Planned motion drawn in {preview}. Execute it on the robot? [y/N] ")
    except EOFError:
        return False
    return answer.strip().lower() in ("y", "yes")
