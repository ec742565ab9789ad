"""The package's layers import one way: lower layers never reach up into the ones built on them.

Checked statically with `ast` on every module, imports inside functions included, so a lazy
import cannot hide a cycle. Robot descriptions and camera maths sit at the bottom (the planner,
the simulator and real-robot drivers share them); the planner works from observations, not from
the simulator; the model predicts waypoints and knows nothing of planning, simulation or datasets'
original formats; the data contract and the policy's configuration know nothing of the network.
The camera maths, the letterbox and the atomic writes import only one another; the benchmarks sit
on top, and nothing below them imports them. The test fixtures (`lerobot_a0.fixtures`) sit above
every layer, and only the quickstart, whose demo trains on the synthetic dataset, imports them.
"""

from pathlib import Path

import pytest
from import_graph import PACKAGE, PACKAGE_ROOT, imported_names, module_name, package_modules, within

BENCHMARKS = "lerobot_a0.benchmarks"  # the top floor: closed loop, dataset producers, metrics
FORBIDDEN = {
    "lerobot_a0.robots": (
        "lerobot_a0.sim",
        "lerobot_a0.planner",
        "lerobot_a0.model",
        "lerobot_a0.convert",
        BENCHMARKS,
    ),
    "lerobot_a0.camera": (
        "lerobot_a0.sim",
        "lerobot_a0.planner",
        "lerobot_a0.model",
        "lerobot_a0.convert",
        BENCHMARKS,
    ),
    # The data contract: keys, labels and the writer, below every layer that reads datasets.
    "lerobot_a0.data": (
        "lerobot_a0.model",
        "lerobot_a0.modeling_a0",
        "lerobot_a0.configuration_a0",
        "lerobot_a0.planner",
        "lerobot_a0.sim",
        "lerobot_a0.convert",
        BENCHMARKS,
    ),
    # The policy's settings, read by the network it configures: never the other way round.
    "lerobot_a0.configuration_a0": ("lerobot_a0.model", "lerobot_a0.modeling_a0"),
    "lerobot_a0.planner": ("lerobot_a0.sim", "lerobot_a0.metaworld", BENCHMARKS),
    "lerobot_a0.model": (
        "lerobot_a0.planner",
        "lerobot_a0.sim",
        "lerobot_a0.metaworld",
        "lerobot_a0.convert",
        BENCHMARKS,
    ),
    # The simulator (env, scene, tasks, experts): the benchmarks are built on it.
    "lerobot_a0.sim": ("lerobot_a0.metaworld", BENCHMARKS),
    # LeRobot's Meta-World env as A0 reads it: the simulator's renderer and labels, not the network.
    "lerobot_a0.metaworld": ("lerobot_a0.model", "lerobot_a0.modeling_a0", "lerobot_a0.convert", BENCHMARKS),
    # Dataset converters: the data contract and the frame geometry, not the network.
    "lerobot_a0.convert": ("lerobot_a0.model", BENCHMARKS),
    # Read by real-robot drivers: only the camera maths and robot descriptions below it.
    "lerobot_a0.calibration": (
        "lerobot_a0.sim",
        "lerobot_a0.planner",
        "lerobot_a0.model",
        "lerobot_a0.convert",
        BENCHMARKS,
    ),
    # The deployment loop: planner, model, calibration, camera, robots, data; no simulator, and no
    # driver (it takes any LeRobot robot), nor the command-line tools.
    "lerobot_a0.deploy": (
        "lerobot_a0.sim",
        "lerobot_a0.convert",
        "lerobot_a0.hardware",
        "lerobot_a0.importing",
        "lerobot_a0.quickstart",
        "lerobot_a0.evaluate",
        BENCHMARKS,
    ),
    # Real-robot drivers: robots, camera and calibration only.
    "lerobot_a0.hardware": (
        "lerobot_a0.sim",
        "lerobot_a0.planner",
        "lerobot_a0.model",
        "lerobot_a0.convert",
        "lerobot_a0.data",
        "lerobot_a0.deploy",
        "lerobot_a0.modeling_a0",
        "lerobot_a0.configuration_a0",
        BENCHMARKS,
    ),
}
# The bottom floor: pure geometry and file helpers that any layer may use. They import only one
# another, so that a frame's geometry never loads the model, the simulator or LeRobot's stack.
BOTTOM = ("lerobot_a0.camera", "lerobot_a0.letterbox", "lerobot_a0.files")
FIXTURES = "lerobot_a0.fixtures"
FIXTURES_USERS = {"lerobot_a0.quickstart": {"lerobot_a0.fixtures.synthetic_dataset"}}


MODULES = package_modules()


def test_the_package_has_the_layers_the_rules_name():
    names = {module_name(path) for path in MODULES}
    for layer in [*FORBIDDEN, BENCHMARKS, *BOTTOM, FIXTURES, *FIXTURES_USERS]:
        assert layer in names, f"{layer} is gone: update the rules in {Path(__file__).name}"


@pytest.mark.parametrize("path", MODULES, ids=lambda path: module_name(path))
def test_imports_point_one_way(path):
    module = module_name(path)
    forbidden = [
        target for layer, targets in FORBIDDEN.items() if within(module, layer) for target in targets
    ]
    wrong = sorted(name for name in imported_names(path) for target in forbidden if within(name, target))
    assert not wrong, f"{module} must not import {wrong}"


@pytest.mark.parametrize("module", BOTTOM)
def test_the_bottom_modules_import_only_one_another(module):
    path = next(path for path in MODULES if module_name(path) == module)
    wrong = sorted(
        name
        for name in imported_names(path)
        if within(name, PACKAGE) and not any(within(name, bottom) for bottom in BOTTOM)
    )
    assert not wrong, f"{module} sits at the bottom of the package and must not import {wrong}"


@pytest.mark.parametrize("path", MODULES, ids=lambda path: module_name(path))
def test_only_the_quickstart_imports_the_fixtures(path):
    module = module_name(path)
    if within(module, FIXTURES):
        return
    allowed = FIXTURES_USERS.get(module, set())
    wrong = sorted(
        name
        for name in imported_names(path)
        if within(name, FIXTURES) and not any(within(name, ok) for ok in allowed)
    )
    assert not wrong, f"{module} must not import the test fixtures {wrong}"


def test_relative_imports_resolve_to_absolute_names():
    init = PACKAGE_ROOT / "sim" / "tasks" / "__init__.py"
    base = PACKAGE_ROOT / "sim" / "tasks" / "base.py"
    assert "lerobot_a0.sim.tasks.base.TabletopTask" in imported_names(init)
    assert "lerobot_a0.sim.scene.SCENE_CONTYPE" in imported_names(base)
