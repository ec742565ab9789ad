"""Height levels of post-contact waypoints: the rule-based chooser and the 3-D points they give."""

import numpy as np
import pytest

from lerobot_a0.planner.heights import (
    FixedHeightChooser,
    HeightChooser,
    HeightLevel,
    HeightQuery,
    RuleBasedHeightChooser,
    make_height_chooser,
    resolve_heights,
)

A, C, T = HeightLevel.ABOVE_TARGET, HeightLevel.AT_CONTACT_LEVEL, HeightLevel.AT_TARGET_LEVEL


def _query(instruction, interaction="grasp", count=4):
    return HeightQuery(
        instruction=instruction,
        interaction=interaction,
        contact=np.array([0.5, 0.0, 0.05]),
        support_height=0.0,
        surface_points=np.zeros((count, 3)),
    )


@pytest.mark.parametrize(
    ("instruction", "interaction", "expected"),
    [
        ("put the red cube on the plate", "grasp", [A, A, A, T]),
        ("place the mug onto the plate", "grasp", [A, A, A, T]),
        ("open the drawer", "grasp", [C, C, C, C]),
        ("pull the top drawer open", "grasp", [C, C, C, C]),
        ("wipe the marks off the whiteboard", "grasp", [T, T, T, T]),
        ("press the green button", "press", [C, C, C, C]),
    ],
)
def test_rule_based_levels(instruction, interaction, expected):
    assert RuleBasedHeightChooser().choose(_query(instruction, interaction)) == expected


def test_no_post_contact_waypoints_no_levels():
    assert RuleBasedHeightChooser().choose(_query("put it there", count=0)) == []


def test_levels_become_points_on_the_rays():
    camera = np.array([1.0, 0.0, 1.0])
    surfaces = np.array([[0.4, 0.0, 0.0], [0.3, 0.0, 0.02], [0.2, 0.0, 0.02]])  # table, then a 2 cm plate
    directions = (surfaces - camera) / np.linalg.norm(surfaces - camera, axis=1, keepdims=True)
    query = HeightQuery(
        "put it on the plate",
        "grasp",
        contact=np.array([0.5, 0.0, 0.04]),
        support_height=0.0,
        surface_points=surfaces,
    )
    points = resolve_heights([C, A, T], camera, directions, query, clearance=0.1)
    np.testing.assert_allclose(points[:, 2], [0.04, 0.02 + 0.04 + 0.1, 0.02 + 0.04])
    for point, direction in zip(points, directions, strict=True):  # still seen at the waypoint's pixel
        along = (point - camera) / np.linalg.norm(point - camera)
        np.testing.assert_allclose(along, direction, atol=1e-9)


def test_choosers_are_pluggable():
    class AlwaysAbove(HeightChooser):
        def choose(self, query):
            return [A] * len(query.surface_points)

    chooser = AlwaysAbove()
    assert make_height_chooser(chooser) is chooser
    assert isinstance(make_height_chooser(None), RuleBasedHeightChooser)
    assert make_height_chooser("at_target_level").choose(_query("anything", count=2)) == [T, T]
    assert FixedHeightChooser("above_target").choose(_query("x", count=1)) == [A]
    with pytest.raises(ValueError, match="Unknown height chooser 'vlm'"):
        make_height_chooser("vlm")
    with pytest.raises(ValueError, match="2 height levels for 3 post-contact waypoints"):
        resolve_heights([A, A], np.zeros(3), np.ones((3, 3)), _query("x", count=3))
