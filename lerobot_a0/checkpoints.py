"""Loading an A0 checkpoint: the policy and its preprocessor, ready to predict, in one place for the
evaluation, the benchmarks and the deployment."""

from __future__ import annotations

from pathlib import Path


class NotACheckpointError(FileNotFoundError):
    """The folder holds no A0 checkpoint (it has no ``config.json``)."""


def load_checkpoint(path: str | Path, device: str = "cpu", **config_overrides):
    """(policy, preprocessor) from a ``pretrained_model`` folder, on ``device``, in eval mode.

    ``config_overrides`` replace fields of the saved config before the policy is built, e.g.
    ``planner="action_execution", planner_kwargs={"robot": "panda"}`` (what ``--policy.planner``
    does for ``lerobot-eval``). Raises `NotACheckpointError` for a folder without ``config.json``
    and ``TypeError`` for an override that names no config field."""
    # LeRobot's policy stack loads only when a checkpoint does: `--help` and the metrics stay light.
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_a0.configuration_a0 import A0Config
    from lerobot_a0.modeling_a0 import A0Policy

    path = Path(path)
    if not (path / "config.json").is_file():
        raise NotACheckpointError(
            f"{path} is not an A0 checkpoint (no config.json); pass a pretrained_model folder such as "
            "outputs/train/<run>/checkpoints/last/pretrained_model."
        )
    config = A0Config.from_pretrained(str(path))
    for name, value in {**config_overrides, "device": device}.items():
        if not hasattr(config, name):
            raise TypeError(f"A0Config has no field {name!r} to override.")
        setattr(config, name, value)
    policy = A0Policy.from_pretrained(str(path), config=config)
    policy.to(device).eval()
    overrides = {"device_processor": {"device": device}}
    if (path / "policy_preprocessor.json").is_file():
        preprocessor, _ = make_pre_post_processors(
            policy.config, pretrained_path=str(path), preprocessor_overrides=overrides
        )
    else:  # a bare save_pretrained(): A0 normalizes nothing, so fresh processors are equivalent
        preprocessor, _ = make_pre_post_processors(policy.config)
    return policy, preprocessor
