"""lerobot_a0.camera: pinhole round trips, the pixel-centre convention, MuJoCo calibration."""

import numpy as np
import pytest

from lerobot_a0 import camera

CAMERA_XML = """
<mujoco>
  <worldbody>
    <camera name="front" pos="1.2 -0.3 0.8" xyaxes="0.3 0.95 0 -0.5 0.15 0.85" fovy="50"/>
    <site name="target" pos="0.45 0.1 0.05" size="0.01"/>
  </worldbody>
</mujoco>
"""


def _look_at(position, target) -> np.ndarray:
    """Camera-to-world (OpenCV axes) of a camera at ``position`` looking at ``target``, world z up."""
    forward = np.subtract(target, position) / np.linalg.norm(np.subtract(target, position))
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    transform = np.eye(4)
    transform[:3, :3] = np.stack([right, np.cross(forward, right), forward], axis=1)
    transform[:3, 3] = position
    return transform


def test_project_then_deproject_returns_the_points():
    rng = np.random.default_rng(0)
    intrinsics = camera.pinhole_intrinsics(300.0, 310.0, 159.5, 119.5)
    camera_to_world = _look_at([1.0, 0.5, 0.8], [0.3, 0.0, 0.0])
    points = rng.uniform([0.1, -0.3, 0.0], [0.6, 0.3, 0.3], size=(50, 3))
    pixels, depth = camera.project(points, intrinsics, camera_to_world)
    assert (depth > 0).all()
    back = camera.deproject(pixels, depth, intrinsics, camera_to_world)
    np.testing.assert_allclose(back, points, atol=1e-12)
    in_camera = camera.deproject(pixels, depth, intrinsics)  # no pose: the camera frame
    np.testing.assert_allclose(in_camera[:, 2], depth, atol=1e-12)


def test_a_camera_per_point_projects_like_each_camera_alone():
    rng = np.random.default_rng(1)
    poses = np.stack([_look_at([1.0, y, 0.8], [0.3, 0.0, 0.0]) for y in np.linspace(-0.5, 0.5, 6)])
    intrinsics = np.stack([camera.pinhole_intrinsics(200.0 + 10 * i, 200.0, 100.0, 80.0) for i in range(6)])
    points = rng.uniform(-0.2, 0.2, size=(6, 3))
    pixels, depth = camera.project(points, intrinsics, poses)
    for i in range(6):
        alone, alone_depth = camera.project(points[i], intrinsics[i], poses[i])
        np.testing.assert_allclose(pixels[i], alone[0], atol=1e-9)
        np.testing.assert_allclose(depth[i], alone_depth[0], atol=1e-12)
    shared_k, _ = camera.project(points, intrinsics[0], poses)  # one K, a moving camera
    np.testing.assert_allclose(shared_k[0], pixels[0], atol=1e-9)


def test_points_behind_the_camera_have_negative_depth_and_no_warning():
    with np.errstate(all="raise"):
        _, depth = camera.project([[0.0, 0.0, -1.0], [0.0, 0.0, 0.0]], np.eye(3), np.eye(4))
    np.testing.assert_array_equal(depth, [-1.0, 0.0])


def test_uv_and_pixels_put_pixel_centres_at_integers():
    width, height = 64, 48
    pixels = np.array([[0.0, 0.0], [10.0, 20.0], [(width - 1) / 2, (height - 1) / 2], [width, height]])
    uv = camera.pixels_to_uv(pixels, width, height)
    np.testing.assert_allclose(uv[1], [10 / 64, 20 / 48])
    np.testing.assert_allclose(uv[3], [1.0, 1.0])  # the far image edge, half a pixel past the last centre
    np.testing.assert_allclose(camera.uv_to_pixels(uv, width, height), pixels)
    # The principal point of a MuJoCo camera is the image centre, between pixel centres for even sizes.
    intrinsics = camera.intrinsics_from_fovy(60.0, height, width)
    np.testing.assert_allclose(intrinsics[:2, 2], pixels[2])
    np.testing.assert_array_equal(camera.inside_image(pixels, width, height), [True, True, True, True])
    assert not camera.inside_image(np.array([[-0.1, 3.0], [3.0, height + 0.1]]), width, height).any()


def test_scaled_intrinsics_keep_pixel_centres_aligned():
    intrinsics = camera.pinhole_intrinsics(150.0, 150.0, 159.5, 89.5)
    small = camera.scale_intrinsics(intrinsics, (180, 320), (36, 64))
    np.testing.assert_allclose(small, camera.pinhole_intrinsics(30.0, 30.0, 31.5, 17.5))
    # A point at the left edge of the big image (x = -0.5) is at the left edge of the small one too.
    point = np.array([[(-0.5 - 159.5) / 150.0, 0.0, 1.0]])
    pixels, _ = camera.project(point, small, np.eye(4))
    np.testing.assert_allclose(pixels[0, 0], -0.5)


def test_calibration_checks():
    assert camera.is_pinhole(camera.pinhole_intrinsics(1.0, 1.0, 0.0, 0.0))
    assert not camera.is_pinhole(np.zeros((3, 3)))
    assert not camera.is_pinhole(np.full((3, 3), np.nan))
    assert camera.is_rigid(np.stack([np.eye(4), _look_at([1.0, 0, 1.0], [0, 0, 0])]))
    stretched = np.eye(4)
    stretched[:3, :3] *= 2
    assert not camera.is_rigid(stretched)


def test_opengl_axes_flip_y_and_z_and_keep_the_position():
    gl = np.eye(4)
    gl[:3, 3] = [1.0, 2.0, 3.0]
    cv = camera.opengl_to_opencv(gl)
    np.testing.assert_array_equal(cv[:3, :3], np.diag([1.0, -1.0, -1.0]))
    np.testing.assert_array_equal(cv[:3, 3], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(gl[:3, :3], np.eye(3))  # the input is left alone


@pytest.mark.parametrize("width, height", [(224, 224), (128, 96)])
def test_mujoco_calibration_projects_like_mujocos_own_camera(width, height):
    """Our (K, camera-to-world) against the frustum MuJoCo's visualiser renders a fixed camera with."""
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(CAMERA_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    intrinsics, camera_to_world = camera.mujoco_camera_calibration(model, data, "front", width, height)
    target = data.site_xpos[model.site("target").id].copy()  # the known point, placed by mj_forward
    pixel, depth = camera.project(target, intrinsics, camera_to_world)

    view = mujoco.MjvCamera()
    view.type = mujoco.mjtCamera.mjCAMERA_FIXED
    view.fixedcamid = model.camera("front").id
    scene = mujoco.MjvScene(model, maxgeom=10)
    mujoco.mjv_updateScene(model, data, mujoco.MjvOption(), None, view, mujoco.mjtCatBit.mjCAT_ALL, scene)
    gl = mujoco.mjv_averageCamera(scene.camera[0], scene.camera[1])  # the two eyes -> the mono camera
    forward, up = np.array(gl.forward), np.array(gl.up)
    relative = target - np.array(gl.pos)
    along, x_up = relative @ forward, relative @ up
    x_right = relative @ np.cross(forward, up)
    # The near plane spans [bottom, top] vertically and the viewport's aspect ratio horizontally;
    # pixel centres sit half a pixel in from the image edges.
    half_height = (gl.frustum_top - gl.frustum_bottom) / 2
    half_width = half_height * width / height
    at_near = gl.frustum_near / along
    column = (x_right * at_near - gl.frustum_center + half_width) / (2 * half_width) * width - 0.5
    row = (gl.frustum_top - x_up * at_near) / (2 * half_height) * height - 0.5
    np.testing.assert_allclose(pixel[0], [column, row], atol=1e-3)  # MjvGLCamera holds float32
    np.testing.assert_allclose(depth[0], along, atol=1e-6)
    np.testing.assert_allclose(camera_to_world[:3, 3], data.cam_xpos[model.camera("front").id])


def test_a_look_at_camera_sees_its_target_at_the_image_centre_with_a_level_horizon():
    mujoco = pytest.importorskip("mujoco")
    position, target = (0.9, -0.6, 0.78), (0.45, 0.0, 0.04)
    xyaxes = " ".join(f"{v:.10g}" for v in camera.look_at_xyaxes(position, target))
    model = mujoco.MjModel.from_xml_string(
        f'<mujoco><worldbody><camera name="c" pos="{" ".join(map(str, position))}" xyaxes="{xyaxes}" '
        'fovy="48"/></worldbody></mujoco>'
    )
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    intrinsics, camera_to_world = camera.mujoco_camera_calibration(model, data, "c", 128, 96)
    pixel, depth = camera.project(target, intrinsics, camera_to_world)
    np.testing.assert_allclose(pixel[0], [63.5, 47.5], atol=1e-6)
    np.testing.assert_allclose(depth[0], np.linalg.norm(np.subtract(target, position)), atol=1e-9)
    assert abs(camera_to_world[2, 0]) < 1e-9  # image x (the camera's right) stays horizontal
