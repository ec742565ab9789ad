"""Why a Meta-World A0 episode failed: the reason from A0's first waypoints against the expert's."""

import numpy as np

from lerobot_a0.benchmarks.metaworld.failures import failure_kinds, failure_reason, reason_kind

EXPERT = np.array([[0.5, 0.5], [0.55, 0.5], [0.6, 0.5], [0.65, 0.5], [0.7, 0.5]])


def test_a_contact_or_path_far_from_the_experts_is_the_models_failure():
    contact_off = EXPERT + np.array([[0.1, 0.0]] + [[0.0, 0.0]] * 4)
    assert failure_reason(contact_off, EXPERT, 224) == "contact off: 22 px from the expert's"
    path_off = EXPERT + np.array([[0.0, 0.0]] + [[0.0, 0.1]] * 4)
    assert failure_reason(path_off, EXPERT, 224).startswith("path off: 22 px from the expert's on average")


def test_near_waypoints_name_the_oracles_verdict_and_a_planner_failure_comes_first():
    near = EXPERT + 0.01
    assert failure_reason(near, EXPERT, 224, oracle_success=True) == (
        "not solved, the oracle solves this seed: waypoints near the expert's (contact 3 px, path 3 px)"
    )
    assert failure_reason(near, EXPERT, 224, oracle_success=False).startswith(
        "not solved, the oracle fails this seed too:"
    )
    assert failure_reason(near, EXPERT, 224).startswith("not solved: waypoints near")
    held = failure_reason(near, EXPERT, 224, planner_failure="no valid depth within 4 px of pixel (1, 2)")
    assert held == "no plan: no valid depth within 4 px of pixel (1, 2)"


def test_failure_kinds_count_reasons_without_their_numbers():
    reasons = {
        "push-v3": {
            "3000": "contact off: 22 px from the expert's",
            "3001": "contact off: 9 px from the expert's",
        },
        "reach-v3": {"3000": failure_reason(EXPERT + 0.01, EXPERT, 224, oracle_success=False)},
    }
    assert failure_kinds(reasons) == {"contact off": 2, "not solved, the oracle fails this seed too": 1}
    assert reason_kind("no plan: no valid depth: here") == "no plan"
