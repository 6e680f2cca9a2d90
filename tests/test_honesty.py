"""The sensing boundary: the FSM and the strategies decide from proprioception alone.

By construction: their modules import nothing that can reach the simulator, and their inputs are
the observation type. By behaviour: replaying a trial's recorded observations into a fresh FSM and
strategy, with no simulator anywhere, gives exactly the commands the trial used.
"""

from __future__ import annotations

import ast
import inspect
import math
from pathlib import Path

import numpy as np
import pytest

import peg_search
from peg_search.control import fsm as fsm_module
from peg_search.control.fsm import InsertionFsm
from peg_search.experiment.trial import TrialConfig, TrialRunner
from peg_search.sim.config import SceneConfig
from peg_search.strategies import make_strategy
from peg_search.strategies.base import SearchStrategy

PACKAGE = Path(peg_search.__file__).parent
#: Modules the decision code may import: numbers, and the package's proprioceptive layers.
ALLOWED = {
    "__future__", "abc", "collections", "collections.abc", "dataclasses", "enum", "functools", "math", "typing", "numpy", "pinocchio",
    "peg_search.validation", "peg_search.control.dynamics", "peg_search.frames", "peg_search.errors", "peg_search.control.impedance",
    "peg_search.control.sensing", "peg_search.strategies", "peg_search.strategies.base", "peg_search.shapes",
    "importlib.metadata", "warnings",  # the registry's plugin loading
}  # fmt: skip


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_decision_code_cannot_import_the_simulator():
    files = [PACKAGE / "control" / "fsm.py", *sorted((PACKAGE / "strategies").glob("*.py"))]
    for path in files:
        own = {f"peg_search.strategies.{p.stem}" for p in (PACKAGE / "strategies").glob("*.py")}
        bad = {m for m in _imports(path) if m not in ALLOWED | own}
        assert not bad, f"{path.name} imports {bad}"
    # and the layers they use do not write simulator state either
    for name in (
        "control/dynamics.py",
        "control/impedance.py",
        "control/sensing.py",
        "frames.py",
        "shapes.py",
        "validation.py",
    ):
        imports = _imports(PACKAGE / name)
        assert not imports & {
            "mujoco",
            "peg_search.sim.simulator",
            "peg_search.sim.model",
            "peg_search.experiment.trial",
        }, name


def test_strategy_and_fsm_inputs_are_observations():
    params = inspect.signature(SearchStrategy.step).parameters
    assert list(params) == ["self", "time", "observation", "kinematics"]
    assert list(inspect.signature(InsertionFsm.update).parameters) == ["self", "observation"]
    assert "sim" not in inspect.signature(InsertionFsm.__init__).parameters
    assert fsm_module.__doc__ and "proprioceptive" in fsm_module.__doc__


@pytest.mark.parametrize(("method", "shape"), [("tilt", "round"), ("belief", "round"), ("belief", "square")])
def test_replaying_the_observations_reproduces_every_command(method, shape):
    scene = SceneConfig() if shape == "round" else SceneConfig(peg_shape=shape, peg_size=(0.02, 0.02))
    config = TrialConfig(method=method, dr=0.012, theta=math.radians(-60.0), scene=scene)
    runner = TrialRunner(config)
    recorded = []
    original = runner.fsm.update

    def spy(observation):
        command = original(observation)
        recorded.append((observation, command))
        return command

    runner.fsm.update = spy  # type: ignore[method-assign]
    while not runner.tick():
        pass
    assert runner.outcome is not None and runner.outcome.value == "success"
    replica = InsertionFsm(
        make_strategy(config.method, config.strategy),
        runner.rig.dynamics,
        runner.fsm.p_hole_estimate,
        runner.fsm.peg_radius,
        runner.fsm.hole_radius,
        config.scene.hole_depth,
        runner.fsm.position_start,
        config.fsm,
        runner.fsm.peg_footprint,
        runner.fsm.hole_footprint,
    )
    for observation, command in recorded:
        again = replica.update(observation)
        for field in (
            "position_d_in_world",
            "rpy_d",
            "twist_d_in_world",
            "wrench_ff_in_world",
            "point_ff_in_peg",
        ):
            np.testing.assert_array_equal(getattr(again, field), getattr(command, field))
        assert again.gains == command.gains
    assert replica.timeline == runner.fsm.timeline
