import numpy as np
import pytest

from lerobot_a0.camera import pixels_to_uv, uv_to_pixels
from lerobot_a0.data import (
    WAYPOINTS,
    WAYPOINTS_MASK,
    camera_names,
    single_point_label,
    track_waypoint_labels,
    validate_waypoints,
    waypoint_features,
    waypoints_from_track,
)


def test_features_follow_the_contract():
    features = waypoint_features({"front": (180, 320)}, 5, state_dim=8, action_dim=8, camera_calibration=True)
    assert features["observation.images.front"]["shape"] == (180, 320, 3)
    assert features[WAYPOINTS]["shape"] == (5, 2) and features[WAYPOINTS]["dtype"] == "float32"
    assert features[WAYPOINTS_MASK]["shape"] == (5,)
    assert features["observation.camera_intrinsics"]["shape"] == (9,)
    assert features["observation.camera_extrinsics"]["shape"] == (16,)
    assert camera_names(features) == ["front"]
    assert "action" not in waypoint_features({"front": (8, 8)})


def test_waypoints_take_stride_and_pad_with_last_point():
    track = np.array([[float(10 * i), float(i)] for i in range(10)])  # x = 10 i, y = i
    waypoints = waypoints_from_track(track, start=3, width=100, height=20, stride=2)
    expected_px = np.array([[30, 3], [50, 5], [70, 7], [90, 9], [90, 9]], dtype=np.float32)
    np.testing.assert_allclose(waypoints, expected_px / [100, 20], rtol=1e-6)
    labels, masks = track_waypoint_labels(track, 100, 20, stride=4)
    assert labels.shape == (10, 5, 2) and masks.shape == (10, 5) and masks.min() == 1.0
    np.testing.assert_allclose(labels[-1], np.repeat([[0.9, 0.45]], 5, axis=0), rtol=1e-6)


def test_normalisation_round_trip():
    points = np.array([[0.0, 0.0], [319.0, 179.0], [12.5, 99.25]])
    np.testing.assert_allclose(
        uv_to_pixels(pixels_to_uv(points, 320, 180, dtype=np.float32), 320, 180), points, atol=1e-4
    )


def test_single_point_label_supervises_only_the_contact_point():
    waypoints, mask = single_point_label(np.array([50.0, 25.0]), 100, 100)
    np.testing.assert_array_equal(mask, [1, 0, 0, 0, 0])
    np.testing.assert_allclose(waypoints[0], [0.5, 0.25])


@pytest.mark.parametrize(
    ("waypoints", "mask", "message"),
    [
        (np.full((5, 2), np.nan), np.ones(5), "contains NaN"),
        (np.full((5, 2), 0.5), np.ones(4), "must have shape (5,)"),
        (np.full((5, 2), 1.5), np.ones(5), "must be normalised"),
        (np.full((5, 2), 0.5), np.array([0, 1, 1, 1, 1]), "contact point (waypoint 0) must be supervised"),
        (np.full((5, 3), 0.5), np.ones(5), "must have shape (T, 2)"),
    ],
)
def test_bad_labels_are_rejected_with_the_reason(waypoints, mask, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        validate_waypoints(waypoints, mask)


def test_masked_points_may_lie_anywhere():
    waypoints = np.array([[0.5, 0.5]] + [[2.0, 2.0]] * 4)
    validate_waypoints(waypoints, np.array([1, 0, 0, 0, 0]))
