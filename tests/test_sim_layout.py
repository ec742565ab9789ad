"""Scene layouts of the four tasks: every seed gives a scene, the same one every time, and seeds whose
first draw fitted keep the scene they had before draws that leave no room were redrawn (issue 11),
and before the instructions were drawn from `sim.wordings` (issue 21)."""

import numpy as np
import pytest
from gymnasium.utils import seeding

import lerobot_a0.sim.tasks as tasks
from lerobot_a0.robots import get_robot_spec
from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.tasks import LayoutError, make_task
from lerobot_a0.sim.tasks.base import sample_layout
from lerobot_a0.sim.tasks.open_drawer import CABINET_HALF_DEPTH, DRAWER_TRAVEL, FIN_HALF, PULL_FRACTION
from lerobot_a0.sim.wordings import all_instructions

TASKS = ["place_object", "open_drawer", "press_button", "wipe_board"]
# open_drawer seeds whose first draw left no room for the distractors (they raised before).
REDRAWN_SEEDS = [339, 1233, 1270, 2431, 3976, 4515, 4600]

# Target colour and object centres, recorded with the code before redrawing was added (the
# instructions then came from five templates per task; now from `sim.wordings`).
BEFORE = {
    ("place_object", 0): (
        "blue",
        [[0.614369, -0.223879], [0.616217, 0.019901], [0.435908, -0.03711]],
    ),
    ("place_object", 1000): (
        "yellow",
        [[0.419479, -0.148868], [0.654879, 0.081599], [0.540021, 0.07325]],
    ),
    ("open_drawer", 0): ("blue", [[0.582551, 0.129194], [0.349062, -0.180344]]),
    ("open_drawer", 1000): ("yellow", [[0.438207, 0.070678]]),
    ("press_button", 0): (
        "blue",
        [[0.632082, 0.051185], [0.340876, 0.171554], [0.513268, -0.096138]],
    ),
    ("press_button", 1000): ("yellow", [[0.509203, -0.148303], [0.430095, 0.121767]]),
    ("wipe_board", 0): (
        "blue",
        [[0.549531, 0.025593], [0.340876, 0.171554], [0.620475, -0.211887]],
    ),
    ("wipe_board", 1000): (
        "yellow",
        [[0.462924, -0.052429], [0.616391, 0.146579]],
    ),
}


@pytest.fixture(scope="module")
def panda():
    return get_robot_spec("panda")


def draw(task, seed, robot):
    """The task's scene for ``seed``, drawn from the generator the env seeds."""
    rng, _ = seeding.np_random(seed)
    return make_task(task, rng, robot)


def centers(episode) -> list[np.ndarray]:
    """Every placed element's (x, y), in a fixed order per task."""
    if episode.name == "place_object":
        placed = [episode.plate_xy] + [o.xy for o in episode.objects]
    elif episode.name == "open_drawer":
        placed = [episode.center]
    elif episode.name == "press_button":
        placed = list(episode.centers)
    else:
        placed = [episode.board_xy, episode.eraser_xy]
    return placed + [o.xy for o in getattr(episode, "distractors", [])]


def fingerprint(episode):
    return episode.instruction, np.round(centers(episode), 6).tolist()


@pytest.mark.parametrize("task", TASKS)
def test_every_seed_gives_a_scene(task, panda):
    for seed in range(5000):
        draw(task, seed, panda)  # raises if no layout fits


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_scene(task, panda):
    for seed in [0, 1, 1000, *REDRAWN_SEEDS[:3]]:
        first, second = draw(task, seed, panda), draw(task, seed, panda)
        assert fingerprint(first) == fingerprint(second)
        assert np.array_equal(np.asarray(centers(first)), np.asarray(centers(second)))


@pytest.mark.parametrize(("task", "seed"), list(BEFORE))
def test_seeds_that_fitted_keep_their_scene(task, seed, panda):
    color, expected = BEFORE[(task, seed)]
    episode = draw(task, seed, panda)
    facts = {"color": color, "shape": getattr(getattr(episode, "target", None), "shape", None)}
    assert episode.instruction in all_instructions(task, "train", **facts)
    np.testing.assert_allclose(centers(episode), expected, atol=1e-6)


def test_scene_does_not_depend_on_the_robot(panda):
    kinova = get_robot_spec("kinova_gen3")
    for task in TASKS:
        for seed in [*range(10), REDRAWN_SEEDS[0]]:
            assert fingerprint(draw(task, seed, panda)) == fingerprint(draw(task, seed, kinova))


@pytest.mark.parametrize("seed", REDRAWN_SEEDS)
def test_redrawn_drawer_scenes_keep_their_distractors_clear(seed, panda):
    episode = draw("open_drawer", seed, panda)
    handle = episode.center + (CABINET_HALF_DEPTH + FIN_HALF[0]) * episode.pull_direction
    pulled = handle + PULL_FRACTION * DRAWER_TRAVEL * episode.pull_direction
    placed = [(episode.center, 0.2), (handle, 0.08), (pulled, 0.1)]
    for obj in episode.distractors:
        for center, radius in placed:
            assert np.linalg.norm(obj.xy - center) >= radius + obj.footprint_radius + 0.03 - 1e-9
        placed.append((obj.xy, obj.footprint_radius))


def test_env_resets_on_a_seed_that_used_to_raise():
    env = A0TabletopEnv(task="open_drawer", robot="panda", obs_mode="state")
    env.reset(seed=339)
    assert env.task_description
    env.close()


def test_a_draw_without_room_is_a_layout_error():
    rng = np.random.default_rng(0)
    covering = [(np.array([0.5, 0.0]), 0.5)]  # an obstacle over the whole workspace
    with pytest.raises(LayoutError, match="Could not place 1 objects"):
        sample_layout(rng, [0.02], obstacles=covering, attempts=3)


def test_objects_that_cannot_fit_at_all_are_a_clear_error():
    with pytest.raises(ValueError, match="10 objects .* cannot fit without overlap"):
        sample_layout(np.random.default_rng(0), [0.1] * 10)


def test_a_task_that_never_fits_names_the_problem(panda, monkeypatch):
    draws = []

    class Crowded:  # every draw's obstacles cover the whole workspace
        def __init__(self, rng, robot):
            draws.append(1)
            sample_layout(rng, [0.02], obstacles=[(np.array([0.5, 0.0]), 0.5)], attempts=2)

    monkeypatch.setitem(tasks.TASKS, "crowded", Crowded)
    monkeypatch.setattr(tasks, "MAX_SCENE_DRAWS", 3)
    with pytest.raises(LayoutError, match="No crowded scene fits: 3 fresh draws.*Could not place 1 objects"):
        make_task("crowded", np.random.default_rng(0), panda)
    assert len(draws) == 3
