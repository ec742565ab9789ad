"""Ground-truth waypoints from 3-D paths: corner-keeping selection, padding, wipe strokes."""

import numpy as np
import pytest

from lerobot_a0.camera import pixels_to_uv
from lerobot_a0.sim.experts import (
    on_surface_part,
    path_waypoints,
    select_path_points,
    wipe_strokes,
)


def test_the_corners_of_a_lift_carry_lower_path_are_kept():
    top = np.array([0.5, 0.0, 0.05])
    path = np.array([top, top + [0, 0, 0.12], [0.45, -0.05, 0.17], [0.4, -0.1, 0.17], [0.4, -0.1, 0.06]])
    waypoints = path_waypoints(top, path[1:], 5)
    np.testing.assert_allclose(waypoints[0], top)
    # Four post-contact points from a four-segment path: the lifted, carried and lowered corners.
    np.testing.assert_allclose(waypoints[1:], path[1:])


def test_a_long_path_keeps_its_most_salient_corners_and_its_end():
    line = np.linspace([0, 0, 0], [1, 0, 0], 21)
    bump = line.copy()
    bump[10, 1] = 0.3  # one sharp detour in the middle
    chosen = select_path_points(bump, 3)
    assert len(chosen) == 3
    np.testing.assert_allclose(chosen[-1], bump[-1])
    assert any(np.allclose(c, bump[10]) for c in chosen)


def test_straight_and_static_paths_are_spread_or_padded():
    straight = np.array([[0, 0, 0], [0.2, 0, 0]], dtype=float)
    np.testing.assert_allclose(select_path_points(straight, 4)[:, 0], [0.05, 0.1, 0.15, 0.2])
    static = np.zeros((3, 3))
    np.testing.assert_allclose(select_path_points(static, 4), np.zeros((4, 3)))
    # A short stroke (a button press): fewer points than asked, padded with the last.
    press = np.array([[0, 0, 0.04], [0, 0, 0.029]])
    waypoints = path_waypoints(press[0], press[1:], 5)
    assert waypoints.shape == (5, 3)
    np.testing.assert_allclose(waypoints[-1], press[-1])


def test_a_path_that_revisits_a_point_keeps_every_visit():
    back_and_forth = np.array(
        [[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0.1, 0, 0], [0.1, 0.1, 0]], dtype=float
    )
    np.testing.assert_allclose(select_path_points(back_and_forth, 4), back_and_forth[1:])


def test_wipe_strokes_sweep_every_mark_with_the_tool():
    rng = np.random.default_rng(0)
    for _ in range(50):
        marks = rng.uniform(-1, 1, size=(int(rng.integers(6, 11)), 2)) * [0.045, 0.065] + [0.5, 0.0]
        axis = rng.normal(size=2)
        axis /= np.linalg.norm(axis)
        reach = (0.035, 0.022)
        tool = rng.uniform(-0.2, 0.2, size=2) + [0.5, 0.0]
        strokes = wipe_strokes(marks, axis, reach, 0.042, tool)
        assert strokes.shape == (4, 3) and np.all(strokes[:, 2] == 0.042)
        # The tool's axis has no visible sign: both signs give the same strokes, starting at the
        # sweep's corner nearest the tool.
        np.testing.assert_allclose(wipe_strokes(marks, -axis, reach, 0.042, tool), strokes, atol=1e-12)
        corners = np.array([strokes[0, :2], strokes[1, :2], strokes[2, :2], strokes[3, :2]])
        assert np.argmin(np.linalg.norm(corners - tool, axis=1)) == 0 or np.allclose(corners[0], corners[2])
        covered = np.zeros(len(marks), dtype=bool)
        across = np.array([-axis[1], axis[0]])
        for a, b in ((strokes[0, :2], strokes[1, :2]), (strokes[2, :2], strokes[3, :2])):
            for s in np.linspace(0, 1, 200):  # the tool's footprint slides from a to b
                center = a + s * (b - a)
                local = marks - center
                covered |= (np.abs(local @ axis) <= reach[0]) & (np.abs(local @ across) <= reach[1])
        # The marks lie in a 9 x 13 cm patch; two swaths of a 7 cm tool cover nearly all of them.
        assert covered.mean() >= 0.75


def test_on_surface_part_and_normalisation():
    path = np.array([[0, 0, 0.1], [0, 0, 0.042], [0.1, 0, 0.042], [0.1, 0, 0.1]])
    np.testing.assert_allclose(on_surface_part(path, 0.042), path[1:3])
    uv = pixels_to_uv(
        np.array([[0.0, 0.0], [224.0, 112.0], [-3.0, 300.0]]), 224, 224, clip=True, dtype=np.float32
    )
    np.testing.assert_allclose(uv, [[0, 0], [1, 0.5], [0, 1]])
    assert uv.dtype == np.float32


def test_bad_counts_are_refused():
    with pytest.raises(ValueError, match="count must be >= 1"):
        select_path_points(np.zeros((2, 3)), 0)
