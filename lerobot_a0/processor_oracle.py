"""Processors of `a0_oracle`: LeRobot's default steps (identity normalisation throughout)."""

from __future__ import annotations

from lerobot.processor import make_default_pre_post_processors

from .configuration_oracle import A0OracleConfig


def make_a0_oracle_pre_post_processors(config: A0OracleConfig, dataset_stats=None):
    return make_default_pre_post_processors(config, dataset_stats)
