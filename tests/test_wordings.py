"""The tasks' wordings (issue 21): many per task, a held-out split no training scene is worded with,
and wordings that never move a scene."""

import numpy as np
import pytest

from lerobot_a0.sim.config import A0TabletopEnvConfig
from lerobot_a0.sim.env import A0TabletopEnv
from lerobot_a0.sim.tasks.base import COLORS
from lerobot_a0.sim.wordings import TASK_WORDINGS, all_instructions, instruction

TASKS = ["place_object", "open_drawer", "press_button", "wipe_board"]


def _facts(task):
    shapes = ["block", "cylinder"] if task == "place_object" else [None]
    return [{"color": color, "shape": shape} for color in COLORS for shape in shapes]


@pytest.mark.parametrize("task", TASKS)
def test_heldout_wordings_never_appear_in_training(task):
    for facts in _facts(task):
        train, heldout = all_instructions(task, "train", **facts), all_instructions(task, "heldout", **facts)
        assert len(train) >= 30 and len(heldout) >= 5
        assert not train & heldout
        # every wording names the target's colour, the one word that tells it from the distractors
        assert all(facts["color"] in text for text in train | heldout)


@pytest.mark.parametrize("task", TASKS)
def test_instruction_draws_from_its_split(task):
    rng = np.random.default_rng(0)
    facts = _facts(task)[0]
    drawn = {instruction(task, rng, "train", **facts) for _ in range(300)}
    assert drawn <= all_instructions(task, "train", **facts)
    assert len(drawn) >= len(TASK_WORDINGS[task].templates["train"])  # many wordings, not a handful
    heldout = {instruction(task, rng, "heldout", **facts) for _ in range(100)}
    assert heldout <= all_instructions(task, "heldout", **facts)


@pytest.mark.parametrize("task", TASKS)
def test_training_scenes_are_worded_from_the_training_split(task):
    env = A0TabletopEnv(task=task, obs_mode="state")
    heldout_env = A0TabletopEnv(task=task, obs_mode="state", wordings="heldout")
    try:
        for seed in range(100000, 100020):
            env.reset(seed=seed)
            heldout_env.reset(seed=seed)
            facts = env.unwrapped.episode._wording_facts
            assert env.task_description in all_instructions(task, "train", **facts)
            assert heldout_env.task_description in all_instructions(task, "heldout", **facts)
            # same scene: the wording never moves an object
            np.testing.assert_array_equal(env.unwrapped.data.qpos, heldout_env.unwrapped.data.qpos)
    finally:
        env.close()
        heldout_env.close()


def test_rewording_is_deterministic_per_scene():
    first, second = A0TabletopEnv(obs_mode="state"), A0TabletopEnv(obs_mode="state")
    first.reset(seed=7)
    second.reset(seed=7)
    assert first.task_description == second.task_description
    first.unwrapped.episode.reword("heldout")
    second.unwrapped.episode.reword("heldout")
    assert first.task_description == second.task_description


def test_unknown_wordings_are_refused_with_the_choices():
    with pytest.raises(ValueError, match=r"Unknown wordings 'test'; choose one of \['train', 'heldout'\]"):
        A0TabletopEnv(wordings="test")
    with pytest.raises(ValueError, match=r"--env.wordings"):
        A0TabletopEnvConfig(wordings="novel")
    assert A0TabletopEnvConfig(wordings="heldout").gym_kwargs["wordings"] == "heldout"
    assert "wordings" not in A0TabletopEnvConfig().gym_kwargs


# What the planner must read from every wording of a task: its interaction, and the height rule of
# its post-contact waypoints (the keyword rules standing in for the paper's VLM prompt).
EXPECTED_PLAN = {
    "place_object": ("grasp", "above_target"),
    "open_drawer": ("grasp", "at_contact_level"),
    "press_button": ("press", "at_contact_level"),
    "wipe_board": ("grasp", "at_target_level"),
}


@pytest.mark.parametrize("task", TASKS)
def test_the_planner_reads_every_wording_of_a_task_alike(task):
    from lerobot_a0.planner.execution import ActionExecutionPlanner
    from lerobot_a0.planner.heights import HeightQuery, RuleBasedHeightChooser

    planner, chooser = ActionExecutionPlanner(robot="panda"), RuleBasedHeightChooser()
    interaction, level = EXPECTED_PLAN[task]
    for facts in _facts(task)[:2]:
        for split in ("train", "heldout"):
            for text in all_instructions(task, split, **facts):
                assert planner.interaction_for(text) == interaction, text
                query = HeightQuery(text, interaction, np.zeros(3), 0.0, np.zeros((4, 3)))
                assert chooser.choose(query)[0].value == level, text
