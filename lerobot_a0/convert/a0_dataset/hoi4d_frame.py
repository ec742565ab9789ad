"""The A0-Dataset's ``hoi4d-frame`` subset: single HOI4D frames labelled with 5 points, one-frame episodes.

``hoi4d_frame_metadata.json`` ({train, val, test}: [{id, index, img, action, object, kpst_part,
instruction}]), ``HOI4D_points_rectification.csv`` (which label source the authors accepted:
molmo / manual / base), ``HOI4D_points/<split>/<index>/<img:05d>/points2d.npy`` and
``HOI4D_points_molmo/<split>/<id>_points2d_{molmo,manual}.npy`` (4 pixel points, completed to 5
with the midpoint of the last two as the authors do).
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ...data.contract import DEFAULT_NUM_WAYPOINTS
from ...data.writer import Episode, EpisodeError
from .._common import failed_episode
from .labels import LabelledEpisode, Subset, SubsetContext, read_json

HOI4D_FRAME_METADATA = "hoi4d_frame_metadata.json"
HOI4D_FRAME_CSV = "HOI4D_points_rectification.csv"
HOI4D_FRAME_SPLITS = {"train": ("train", "val"), "test": ("test",), "all": ("train", "val", "test")}


def hoi4d_frame_instruction(entry: dict, row: dict) -> str:
    """The instruction of one HOI4D frame sample, rectified exactly as the authors' loader does."""
    action = {"pickup": "pick up", "putdown": "put down"}.get(entry["action"], entry["action"])
    instruction = f"{action} the {entry['object'].lower()}"
    part = entry.get("kpst_part") or ""
    cabinet_body = entry["object"] == "Storage Furniture" and "Body of the Cabinet" in part
    if entry["action"] in ("open", "close") and cabinet_body:
        if "Drawer" in part:
            instruction = f"{entry['action']} the drawer of the cabinet body in the storage furniture."
        elif "Door" in part:
            instruction = f"{entry['action']} the door of the cabinet body in the storage furniture."
    if entry.get("instruction"):
        instruction = entry["instruction"]
    if row.get("instruction"):
        instruction = row["instruction"]
    return instruction


def complete_four_points(points: np.ndarray) -> np.ndarray:
    """4 points -> 5 by inserting the midpoint of the last two before the last (the authors' rule)."""
    return np.insert(points, 3, (points[2] + points[3]) / 2.0, axis=0)


def _points(folder: Path, split: str, entry: dict, source: str, sample_id: int) -> np.ndarray:
    folders = list(dict.fromkeys((split, "train", "val", "test")))
    if source == "base":
        video = "_".join(str(entry["index"]).split(" "))
        relative = Path(video) / f"{int(entry['img']):05d}" / "points2d.npy"
        candidates = [folder / "HOI4D_points" / s / relative for s in folders]
    else:
        name = f"{sample_id}_points2d_{source}.npy"
        candidates = [folder / "HOI4D_points_molmo" / s / name for s in folders]
    path = next((p for p in candidates if p.is_file()), None)
    if path is None:
        raise EpisodeError(
            f"missing {source} points of sample {sample_id}: none of {[str(p) for p in candidates[:2]]}..."
        )
    try:
        points = np.load(path)
    except (ValueError, OSError, EOFError) as err:
        raise EpisodeError(f"points file {path} is corrupt or truncated ({err}); download it again") from err
    if source == "base" and points.ndim == 3:
        points = points[0]
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(points) == 4:
        points = complete_four_points(points)
    if len(points) != DEFAULT_NUM_WAYPOINTS:
        raise EpisodeError(
            f"points file {path} holds {len(points)} points; expected 4 (or {DEFAULT_NUM_WAYPOINTS})"
        )
    if not np.isfinite(points).all():
        raise EpisodeError(f"points file {path} contains NaN: {points.tolist()}")
    return points


def read(ctx: SubsetContext) -> Iterator[LabelledEpisode | Episode]:
    metadata_path, csv_path = ctx.folder / HOI4D_FRAME_METADATA, ctx.folder / HOI4D_FRAME_CSV
    try:
        metadata = read_json(metadata_path)
    except EpisodeError as err:
        raise ValueError(str(err)) from err
    wanted = HOI4D_FRAME_SPLITS[ctx.args.split]
    splits = ("train", "val", "test")
    entries = {int(e["id"]): (split, e) for split in splits for e in metadata.get(split, [])}
    with open(csv_path, encoding="utf-8-sig", newline="") as file:
        for row in csv.DictReader(file):
            accepted = [source for source in ("base", "manual", "molmo") if row.get(source) == "1"]
            if not accepted:
                ctx.skips.add("samples", f"not accepted in {HOI4D_FRAME_CSV} (molmo, manual and base all 0)")
                continue
            sample_id = int(row["id"])
            source_id = f"hoi4d-frame/{sample_id}"
            if sample_id not in entries:
                yield failed_episode(
                    source_id,
                    EpisodeError(
                        f"sample {sample_id} is accepted in {HOI4D_FRAME_CSV} but missing from "
                        f"{HOI4D_FRAME_METADATA}"
                    ),
                )
                continue
            split, entry = entries[sample_id]
            if split not in wanted:
                continue
            try:
                # Later columns win in the authors' loader: base over manual over molmo.
                points = _points(ctx.folder, split, entry, accepted[0], sample_id)
                video = "_".join(str(entry["index"]).split(" "))
                frame = ctx.hoi4d_release / video / "align_rgb" / f"{int(entry['img']):05d}.jpg"
                instruction = hoi4d_frame_instruction(entry, row)
            except (KeyError, TypeError, ValueError) as err:
                yield failed_episode(
                    source_id,
                    EpisodeError(f"sample {sample_id} in {HOI4D_FRAME_METADATA} is malformed ({err!r})"),
                )
                continue
            except EpisodeError as err:
                yield failed_episode(source_id, err)
                continue
            yield LabelledEpisode(source_id, [instruction], [frame], points[None])


HOI4D_FRAME = Subset(
    "hoi4d_frame",
    15,
    "pixels",
    read,
    None,
    None,
    needs_hoi4d_release=True,
    required_files=(HOI4D_FRAME_METADATA, HOI4D_FRAME_CSV),
)
