"""Crop / rotation augmentation: frames and waypoints move together, both frames alike, and a
transform that would lose a supervised waypoint is skipped."""

import pytest
import torch

from lerobot_a0.configuration_a0 import A0Config
from lerobot_a0.fixtures.policies import random_batch, tiny_policy
from lerobot_a0.model.augmentation import CropRotateAugmentation

HEIGHT, WIDTH = 48, 64


def blob_frames(centers_px: list[tuple[float, float]], sigma: float = 2.5) -> torch.Tensor:
    """(B, 2, 3, H, W): a bright Gaussian blob per sample (pixel centres at integers), the same in
    both frames."""
    ys, xs = torch.meshgrid(torch.arange(HEIGHT).float(), torch.arange(WIDTH).float(), indexing="ij")
    blobs = [torch.exp(-((xs - x) ** 2 + (ys - y) ** 2) / (2 * sigma**2)) for x, y in centers_px]
    return torch.stack(blobs)[:, None, None].expand(-1, 2, 3, -1, -1).clone()


def centroids_px(frames: torch.Tensor) -> torch.Tensor:
    ys, xs = torch.meshgrid(torch.arange(HEIGHT).float(), torch.arange(WIDTH).float(), indexing="ij")
    weights = frames[:, :, 0]  # (B, 2, H, W)
    total = weights.sum(dim=(-2, -1))
    return torch.stack(
        [(weights * xs).sum(dim=(-2, -1)) / total, (weights * ys).sum(dim=(-2, -1)) / total], dim=-1
    )


def waypoints_at(centers_px) -> torch.Tensor:
    uv = torch.tensor(centers_px) / torch.tensor([WIDTH, HEIGHT])
    return uv[:, None].expand(-1, 5, -1).clone()  # (B, 5, 2), every waypoint on the blob


@pytest.mark.parametrize("transform", ["crop", "rotation"])
def test_waypoints_follow_the_image_content(transform):
    centers = [(30.0, 22.0), (36.5, 25.0), (28.0, 20.5), (33.0, 26.0)] * 4
    augment = CropRotateAugmentation(
        crop_prob=float(transform == "crop"),
        crop_scale=0.7,
        rotation_prob=float(transform == "rotation"),
        fill=0.0,
    )
    frames, waypoints = blob_frames(centers), waypoints_at(centers)
    out_frames, out_waypoints = augment(
        frames, waypoints, torch.ones(16, 5), generator=torch.Generator().manual_seed(0)
    )
    assert out_frames.shape == frames.shape and out_waypoints.shape == waypoints.shape
    assert ((out_waypoints - waypoints).abs().amax(dim=(1, 2)) > 1e-3).all()  # every sample really moved
    moved_px = out_waypoints[:, 0] * torch.tensor([WIDTH, HEIGHT])
    centroid = centroids_px(out_frames)
    torch.testing.assert_close(centroid[:, 0], moved_px, atol=0.15, rtol=0)  # label on the content
    torch.testing.assert_close(centroid[:, 1], centroid[:, 0])  # both frames transformed alike
    assert torch.equal(frames, blob_frames(centers))  # the inputs are not modified in place


def test_a_transform_that_would_lose_a_supervised_waypoint_is_skipped():
    augment = CropRotateAugmentation(crop_prob=1.0, crop_scale=0.6, rotation_prob=1.0, fill=0.0)
    frames = torch.rand(2, 2, 3, HEIGHT, WIDTH, generator=torch.Generator().manual_seed(1))
    waypoints = torch.tensor([[0.0, 0.0], [0.99, 0.99]]).repeat(2, 3, 1)[:, :5]  # opposite corners
    supervised = torch.ones(2, 5)
    out_frames, out_waypoints = augment(
        frames, waypoints, supervised, generator=torch.Generator().manual_seed(0)
    )
    assert torch.equal(out_frames, frames) and torch.equal(out_waypoints, waypoints)
    # Unsupervised (padded) waypoints do not block it: only the contact point at the centre counts.
    waypoints[:, 0] = 0.5
    single_point = torch.tensor([[1.0, 0, 0, 0, 0]] * 2)
    out_frames, _ = augment(frames, waypoints, single_point, generator=torch.Generator().manual_seed(0))
    assert not torch.equal(out_frames, frames)


def test_zero_probabilities_leave_everything_unchanged():
    augment = CropRotateAugmentation(crop_prob=0.0, rotation_prob=0.0)
    assert not augment.enabled
    frames, waypoints = torch.rand(3, 2, 3, HEIGHT, WIDTH), torch.rand(3, 5, 2)
    out_frames, out_waypoints = augment(frames, waypoints, torch.ones(3, 5))
    assert torch.equal(out_frames, frames) and torch.equal(out_waypoints, waypoints)


class RecordingAugmentation:
    def __init__(self, inner: CropRotateAugmentation):
        self.inner, self.calls = inner, []

    @property
    def enabled(self) -> bool:
        return self.inner.enabled

    def __call__(self, frames, waypoints, mask):
        self.calls.append(tuple(frames.shape))
        return self.inner(frames, waypoints, mask)


def test_policy_augments_in_training_only():
    policy = tiny_policy(augment_crop_prob=1.0, augment_rotation_prob=1.0)
    policy.augmentation = RecordingAugmentation(policy.augmentation)
    batch = random_batch(3, frames=2)
    batch["observation.waypoints"] = torch.full((3, 5, 2), 0.5)  # central: never blocks a transform
    policy.train()
    loss, _ = policy.forward(batch)
    assert torch.isfinite(loss) and policy.augmentation.calls == [(3, 2, 3, 64, 64)]
    policy.eval()
    policy.forward(batch)
    assert len(policy.augmentation.calls) == 1


def test_invalid_augmentation_settings_are_named():
    with pytest.raises(ValueError) as err:
        A0Config(device="cpu", augment_crop_prob=1.5, augment_crop_scale=0.0, augment_max_rotation_degrees=-5)
    message = str(err.value)
    assert "augment_crop_prob must be in [0, 1], got 1.5" in message
    assert "augment_crop_scale must be in (0, 1] (a share of the frame), got 0.0" in message
    assert "augment_max_rotation_degrees must be in [0, 180], got -5" in message
