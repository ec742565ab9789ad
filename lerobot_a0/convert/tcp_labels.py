"""Waypoint labels from the gripper's own track: when the contact happens, which point it is, where
it goes, and each frame's T waypoints with the mask of the points that remain.

Two contact rules, chosen per episode (``auto``) or for all (``grasp`` / ``lowest``):

* ``grasp``: the gripper closes (its closure rises ``close_threshold`` above where the episode
  started) after the TCP has travelled ``min_travel``; the post-contact path lasts until it opens
  again. The contact point is the grasped part's visible top: ``grasp_depth`` metres back from the
  TCP along the approach axis (the TCP sits between the pads, inside the part).
* ``lowest`` (pressing, pushing, wiping with a closed gripper): the contact is the first frame the
  TCP comes within ``band`` of the lowest height it reaches, and lasts while it stays there; the
  contact point is the TCP.

A gripper that closes before the arm has moved (it presses with closed fingers) is no grasp, so
``auto`` uses ``grasp`` when a grasp happens and ``lowest`` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..camera import inside_image, pixels_to_uv, project
from ..data.contract import DEFAULT_NUM_WAYPOINTS
from ._common import DEFAULT_STRIDE

CONTACT_RULES = ("auto", "grasp", "lowest")
PATH_SAMPLINGS = ("corners", "stride", "even")
MIN_DEPTH_M = 0.01  # points closer than 1 cm to the camera plane count as behind it


@dataclass(frozen=True)
class ContactSettings:
    rule: str = "auto"
    close_threshold: float = 0.1  # closure rise (0 open .. 1 closed) that counts as closing
    min_travel: float = 0.03  # m the TCP moves before a closing counts as a grasp
    grasp_depth: float = 0.025  # m from the grasped part's top down to the TCP
    band: float = 0.005  # m above the lowest TCP height that counts as touching (rule "lowest")
    sampling: str = "corners"
    stride: int = DEFAULT_STRIDE
    num_waypoints: int = DEFAULT_NUM_WAYPOINTS
    # Where fewer than T points remain ahead, the last one repeats: the part rests there, a true label
    # (the data contract's padding, as the simulator's recorder writes it). True masks the repeats.
    mask_padding: bool = False

    def __post_init__(self):
        if self.rule not in CONTACT_RULES:
            raise ValueError(f"contact rule must be one of {CONTACT_RULES}, got {self.rule!r}")
        if self.sampling not in PATH_SAMPLINGS:
            raise ValueError(f"sampling must be one of {PATH_SAMPLINGS}, got {self.sampling!r}")
        if self.stride < 1 or self.num_waypoints < 1:
            raise ValueError("stride and num_waypoints must be >= 1")


@dataclass(frozen=True)
class Contact:
    rule: str  # "grasp" or "lowest": the rule that found it
    start: int  # first frame in contact
    end: int  # first frame after the contact (release, or the TCP rising); <= number of frames


def contact_and_release(closure: np.ndarray, threshold: float) -> tuple[int, int] | None:
    """(first frame with closure >= threshold, first later frame below it, or the length); None if
    it never gets there."""
    closed = np.asarray(closure, dtype=np.float64).reshape(-1) >= threshold
    if not closed.any():
        return None
    contact = int(np.argmax(closed))
    reopened = np.flatnonzero(~closed[contact:])
    return contact, contact + int(reopened[0]) if reopened.size else len(closed)


def grasp_contact(tcp: np.ndarray, closure: np.ndarray, settings: ContactSettings) -> Contact | None:
    """The grasp of one episode (TCP poses (N, 4, 4), closure (N,)), or None without one."""
    moments = contact_and_release(np.asarray(closure) - closure[0], settings.close_threshold)
    if moments is None:
        return None
    start, end = moments
    travelled = np.linalg.norm(tcp[: start + 1, :3, 3] - tcp[0, :3, 3], axis=1).max()
    return Contact("grasp", start, end) if travelled >= settings.min_travel else None


def lowest_contact(tcp: np.ndarray, band: float) -> Contact:
    height = tcp[:, 2, 3]
    touching = height <= height.min() + band
    start = int(np.argmax(touching))
    left = np.flatnonzero(~touching[start:])
    return Contact("lowest", start, start + int(left[0]) if left.size else len(height))


def find_contact(tcp: np.ndarray, closure: np.ndarray, settings: ContactSettings) -> Contact:
    """The episode's contact by ``settings.rule``; a ValueError that names the fix when a grasp is
    required and none happens."""
    if settings.rule == "lowest":
        return lowest_contact(tcp, settings.band)
    grasp = grasp_contact(tcp, closure, settings)
    if grasp is not None:
        return grasp
    if settings.rule == "grasp":
        raise ValueError(
            f"the gripper never closes on anything (closure rises at most {np.ptp(closure):.2f}, "
            f"--close-threshold {settings.close_threshold}, after {settings.min_travel} m of travel): no "
            "grasp. For pressing or pushing use --contact lowest (or auto)."
        )
    return lowest_contact(tcp, settings.band)


def contact_track(tcp: np.ndarray, contact: Contact, grasp_depth: float) -> np.ndarray:
    """(N, 3) base-frame points the label follows: the contact point carried along by the TCP."""
    if contact.rule != "grasp":
        return tcp[:, :3, 3].copy()
    return tcp[:, :3, 3] - grasp_depth * tcp[:, :3, 2]


def path_frames(points: np.ndarray, contact: Contact, settings: ContactSettings) -> np.ndarray:
    """The T - 1 frames of the post-contact waypoints, in (start, end - 1], the last at the end:
    the path's corners (``corners``: where it turns most, as a polyline simplification picks them),
    every ``stride`` frames (``stride``, the paper's), or evenly spaced along its length (``even``)."""
    last = max(contact.end - 1, contact.start)
    count = settings.num_waypoints - 1
    if settings.sampling == "stride":
        return np.minimum(contact.start + settings.stride * np.arange(1, count + 1), last)
    segment = points[contact.start : last + 1]
    if settings.sampling == "corners":
        return contact.start + corner_frames(segment, count)
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(segment, axis=0), axis=1))])
    if length[-1] <= 0:
        return np.full(count, last)
    targets = length[-1] * np.arange(1, count + 1) / count
    return contact.start + np.minimum(np.searchsorted(length, targets), last - contact.start)


def corner_frames(path: np.ndarray, count: int, straight: float = 1e-3) -> np.ndarray:
    """``count`` indices into ``path`` (M, 3), the last one M - 1: greedily the point farthest from the
    polyline through those chosen so far (Ramer-Douglas-Peucker by count); once every point lies
    within ``straight`` metres of it, the longest piece is halved instead. Sorted, repeats allowed."""
    chosen = [0, len(path) - 1]
    while len(chosen) < count + 1 and len(path) > 2:
        best, best_distance = None, straight
        for a, b in zip(chosen[:-1], chosen[1:], strict=True):
            if b - a < 2:
                continue
            distance = _distances_to_segment(path[a + 1 : b], path[a], path[b])
            if distance.max() > best_distance:
                best, best_distance = a + 1 + int(distance.argmax()), distance.max()
        if best is None:  # straight: split the piece with the most frames
            a, b = max(zip(chosen[:-1], chosen[1:], strict=True), key=lambda pair: pair[1] - pair[0])
            if b - a < 2:
                break
            best = (a + b) // 2
        chosen = sorted([*chosen, best])
    frames = np.array(chosen[1:])
    return np.concatenate([frames, np.full(count - len(frames), len(path) - 1)]).astype(np.int64)


def _distances_to_segment(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    direction = end - start
    length = direction @ direction
    along = np.zeros(len(points)) if length == 0 else np.clip((points - start) @ direction / length, 0, 1)
    return np.linalg.norm(points - (start + along[:, None] * direction), axis=1)


@dataclass
class FrameLabels:
    """Every frame's waypoints (N, T, 2) normalised, its mask (N, T) and why points are masked."""

    waypoints: np.ndarray
    mask: np.ndarray
    outside: np.ndarray  # (N, T) bool: the point leaves the image or lies behind the camera
    contact: Contact


def frame_labels(
    tcp: np.ndarray,
    closure: np.ndarray,
    intrinsics: np.ndarray,
    camera_to_base: np.ndarray,
    image_size: tuple[int, int],
    settings: ContactSettings,
    project=project,
) -> FrameLabels:
    """Labels of one episode: frame t points at the contact point where it is at t (before the
    contact, where the contact will be; after it, where it was left), then at the post-contact
    waypoints still ahead, padded with the last one (masked with ``mask_padding``); a point outside the
    image is masked. ``project`` maps base-frame points, K and the camera pose(s) to pixels and
    depths (a lens model's, say)."""
    width, height = image_size
    contact = find_contact(tcp, closure, settings)
    points = contact_track(tcp, contact, settings.grasp_depth)
    ahead = path_frames(points, contact, settings)
    current = np.clip(np.arange(len(tcp)), contact.start, max(contact.end - 1, contact.start))
    indices = np.empty((len(tcp), settings.num_waypoints), dtype=np.int64)
    supervised = np.zeros(indices.shape, dtype=bool)
    for t, now in enumerate(current):
        remaining = [now, *np.unique(ahead[ahead > now])]
        indices[t] = (remaining + [remaining[-1]] * settings.num_waypoints)[: settings.num_waypoints]
        supervised[t, : len(remaining) if settings.mask_padding else None] = True
    pixels, depth = project(points, intrinsics, camera_to_base)
    inside = (depth > MIN_DEPTH_M) & inside_image(pixels, width, height)
    safe = np.where(np.isfinite(pixels), pixels, 0.0)
    uv = pixels_to_uv(safe[indices].reshape(-1, 2), width, height, clip=True, dtype=np.float32)
    uv = uv.reshape(*indices.shape, 2)
    outside = supervised & ~inside[indices]
    mask = (supervised & inside[indices]).astype(np.float32)
    return FrameLabels(uv, mask, outside, contact)
