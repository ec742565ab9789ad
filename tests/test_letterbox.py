"""The shared resize/pad convention and its exact inverse for waypoints."""

import pytest
import torch

from lerobot_a0.letterbox import Letterbox


@pytest.mark.parametrize("height, width", [(48, 64), (64, 48), (64, 64), (180, 320), (37, 91)])
def test_points_round_trip_exactly(height, width):
    box = Letterbox(height, width, 64)
    points = torch.rand(8, 5, 2, dtype=torch.float64)
    assert torch.allclose(box.from_square(box.to_square(points)), points, atol=1e-12)
    assert torch.allclose(box.to_square(box.from_square(points)), points, atol=1e-12)


def test_square_frame_of_the_model_size_is_the_identity():
    box = Letterbox(64, 64, 64)
    images = torch.rand(2, 3, 64, 64)
    assert torch.equal(box.images(images), images)
    points = torch.rand(4, 2)
    assert torch.allclose(box.to_square(points), points, atol=1e-6)


def test_wide_frame_is_padded_top_and_bottom_equally():
    box = Letterbox(32, 64, 64)  # resized to 32 x 64 -> 32 px of padding split 16 / 16 rows
    assert box.resized_hw == (32, 64)
    assert box.offset_xy == (0, 16)
    out = box.images(torch.ones(1, 3, 32, 64))
    assert out.shape == (1, 3, 64, 64)
    assert torch.all(out[..., :16, :] == 0.5) and torch.all(out[..., 48:, :] == 0.5)
    assert torch.all(out[..., 16:48, :] == 1.0)
    # The centre of the original frame stays the centre of the square; its top edge moves down.
    centre = box.to_square(torch.tensor([[0.5, 0.5]]))
    assert torch.allclose(centre, torch.tensor([[0.5, 0.5]]), atol=1e-6)
    top_left_pixel = box.to_square(torch.tensor([[0.0, 0.0]]))
    assert torch.allclose(top_left_pixel * 64, torch.tensor([[0.0, 16.0]]), atol=1e-6)


@pytest.mark.parametrize("height, width", [(48, 96), (96, 48), (120, 80)])
def test_a_marked_pixel_lands_where_its_point_maps(height, width):
    """Images and points follow the same map: a bright blob at (x, y) in the original frame peaks
    at the square-frame position `to_square` predicts (within the resampling's half pixel)."""
    box = Letterbox(height, width, 64)
    x, y = 0.7 * width, 0.3 * height
    ys, xs = torch.meshgrid(torch.arange(height), torch.arange(width), indexing="ij")
    blob = torch.exp(-((xs - x) ** 2 + (ys - y) ** 2) / (2 * 3.0**2))
    out = box.images(blob.expand(1, 3, height, width).contiguous())[0, 0]
    weights = torch.where(out == 0.5, torch.zeros_like(out), out)
    grid_y, grid_x = torch.meshgrid(torch.arange(64.0), torch.arange(64.0), indexing="ij")
    measured = torch.stack([(weights * grid_x).sum(), (weights * grid_y).sum()]) / weights.sum()
    predicted = box.to_square(torch.tensor([[x / width, y / height]]))[0] * 64
    assert torch.allclose(measured, predicted, atol=0.5), (measured, predicted)


def test_wrong_frame_size_is_named():
    with pytest.raises(ValueError, match=r"Letterbox for 48x64 frames got \(64, 64\)"):
        Letterbox(48, 64, 64).images(torch.zeros(1, 3, 64, 64))
