"""2-D -> 3-D lifting: deprojection accuracy, the pixel convention, holes in the depth map."""

import numpy as np
import pytest

from lerobot_a0.camera import pixels_to_uv, uv_to_pixels
from lerobot_a0.fixtures.planner_scenes import Box, render_box_scene
from lerobot_a0.planner import geometry as g


@pytest.fixture(scope="module")
def scene():
    return render_box_scene([Box((0.5, 0.05, 0.025), (0.02, 0.03, 0.025))], size=224)


def test_table_points_deproject_within_3mm_at_224px(scene):
    rng = np.random.default_rng(0)
    origin, _ = g.pixel_rays(np.zeros((1, 2)), scene.intrinsics, scene.extrinsics)
    errors = []
    for uv in rng.uniform(0.02, 0.98, size=(300, 2)):
        pixel = uv_to_pixels(uv, 224, 224)
        _, direction = g.pixel_rays(pixel[None], scene.intrinsics, scene.extrinsics)
        truth = g.ray_at_height(origin, direction[0], 0.0)  # where the ray meets the table top
        if truth is None or np.abs(truth[:2] - [0.5, 0.0]).max() > 0.55:
            continue  # beyond the table
        if np.linalg.norm(truth[:2] - [0.5, 0.05]) < 0.08:
            continue  # the box is in the way
        lifted = g.lift_pixels(pixel[None], scene.depth, scene.intrinsics, scene.extrinsics)[0]
        errors.append(np.linalg.norm(lifted - truth))
    assert len(errors) > 150
    assert max(errors) <= 0.003, max(errors)


def test_project_and_lift_round_trip_on_the_box_top(scene):
    points = np.array([[0.5, 0.05, 0.05], [0.49, 0.07, 0.05], [0.51, 0.03, 0.05]])
    pixels = g.project(points, scene.intrinsics, scene.extrinsics)
    lifted = g.lift_pixels(pixels, scene.depth, scene.intrinsics, scene.extrinsics)
    np.testing.assert_allclose(lifted, points, atol=1e-3)


def test_waypoint_uv_maps_to_the_pixel_with_its_centre_there():
    depth = np.full((40, 60), 2.0)
    depth[20, 10] = 1.0  # pixel (x=10, y=20)
    uv = np.array([10 / 60, 20 / 40])
    pixel = uv_to_pixels(uv, 60, 40)
    np.testing.assert_allclose(pixel, [10, 20])
    assert g.depth_at(depth, pixel) == 1.0
    np.testing.assert_allclose(pixels_to_uv(pixel, 60, 40), uv)


def test_bilinear_depth_on_a_plane_but_not_across_an_edge():
    ys, xs = np.mgrid[0:10, 0:10]
    plane = 1.0 + 0.001 * xs + 0.002 * ys
    assert g.depth_at(plane, (3.25, 4.5)) == pytest.approx(1.0 + 0.001 * 3.25 + 0.002 * 4.5)
    step = np.where(xs < 5, 1.0, 1.5)
    assert g.depth_at(step, (4.4, 2.0)) == 1.0  # nearest, not a point floating between the two surfaces
    assert g.depth_at(step, (4.6, 2.0)) == 1.5


@pytest.mark.parametrize("bad", [0.0, np.nan, np.inf, 50.0])
def test_a_hole_at_the_pixel_uses_the_median_of_its_valid_neighbours(bad):
    depth = np.full((20, 20), 1.2)
    depth[8:11, 8:11] = bad
    depth[7, 9] = 1.3
    assert g.depth_at(depth, (9.0, 9.0)) == pytest.approx(1.2)


def test_no_valid_depth_names_the_pixel_and_the_fix():
    depth = np.zeros((20, 20))
    with pytest.raises(
        g.DepthLookupError, match=r"no valid depth within 4 px of pixel \(9\.0, 9\.0\).*aligned with the RGB"
    ):
        g.depth_at(depth, (9.0, 9.0))
    with pytest.raises(g.DepthLookupError, match=r"pixel \(25\.0, 3\.0\) is outside the 20x20 depth image"):
        g.depth_at(np.ones((20, 20)), (25.0, 3.0))


def test_calibration_is_checked():
    with pytest.raises(ValueError, match="3x3 matrix or its 9 row-major values"):
        g.as_intrinsics(np.ones(8))
    with pytest.raises(ValueError, match="not a pinhole matrix"):
        g.as_intrinsics(np.zeros(9))
    bad = np.eye(4)
    bad[:3, :3] *= 2
    with pytest.raises(ValueError, match="not a rigid camera-to-world transform"):
        g.as_extrinsics(bad.ravel())


def test_point_on_a_ray_at_a_height():
    origin = np.array([1.0, 0.0, 1.0])
    direction = np.array([-1.0, 0.0, -1.0]) / np.sqrt(2)
    np.testing.assert_allclose(g.ray_at_height(origin, direction, 0.25), [0.25, 0.0, 0.25])
    assert g.ray_at_height(origin, direction, 2.0) is None  # behind the camera
    assert g.ray_at_height(origin, np.array([1.0, 0.0, 0.0]), 0.0) is None  # parallel to the plane
