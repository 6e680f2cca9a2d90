"""Shared fixtures: one compiled default scene per session, a rig that presses the peg, a made-up result."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from peg_search.control.fsm import PRESS_GAINS
from peg_search.control.impedance import PEG_DOWN_RPY, Command, ImpedanceGains
from peg_search.experiment.metrics import Metrics
from peg_search.experiment.rig import Rig
from peg_search.experiment.trial import TrialConfig, TrialLog, TrialResult, TrialRunner, state_names
from peg_search.sim.config import SceneConfig
from peg_search.sim.model import Scene, load_scene
from peg_search.strategies import BeliefSearch


@pytest.fixture(scope="session")
def scene() -> Scene:
    return load_scene()


class Driver:
    """Runs the impedance law under a settable command (tests only)."""

    def __init__(self, rig: Rig) -> None:
        self.rig = rig

    def law(self, q, dq, out):
        self.rig.controller.write_torque(q, dq, out)

    def run(self, command: Command, seconds: float, each: Callable[[], None] | None = None) -> None:
        self.rig.controller.set_command(command)
        steps = round(seconds / self.rig.sim.timestep)
        for _ in range(steps):
            self.rig.sim.advance(self.law)
            if each is not None:
                each()
        self.rig.sim.check()

    def press(self, xy: np.ndarray, force: float = 5.0, gains: ImpedanceGains = PRESS_GAINS, **kw) -> Command:
        z = self.rig.scene.config.hole_position[2]
        return Command(
            np.array([xy[0], xy[1], z]), PEG_DOWN_RPY, gains, wrench_ff_in_world=[0, 0, -force, 0, 0, 0], **kw
        )


@pytest.fixture
def pressed() -> Callable[..., tuple[Driver, np.ndarray]]:
    """A rig with the peg pressed at 5 N on the plate, its centre ``dr`` from the hole's."""

    def make(
        dr: float = 0.010, theta: float = 0.0, config: SceneConfig | None = None
    ) -> tuple[Driver, np.ndarray]:
        rig = Rig.build(config)
        hole = np.array(rig.scene.config.hole_position)
        e = dr * np.array([math.cos(theta), math.sin(theta), 0.0])
        centre = hole - e
        rig.start_above(centre, height=0.0005)
        driver = Driver(rig)
        driver.run(driver.press(centre[:2]), 0.8)
        return driver, centre

    return make


@pytest.fixture
def first_observation() -> Callable[[TrialConfig], tuple[Any, np.ndarray]]:
    """Runs a belief trial until its belief holds one observation: (that observation, the true v at it)."""

    def run(config: TrialConfig) -> tuple[Any, np.ndarray]:
        runner = TrialRunner(config)
        strategy = runner.strategy
        assert isinstance(strategy, BeliefSearch)
        while not (strategy.belief is not None and strategy.belief.observations):
            assert not runner.done, runner.fsm.reason
            runner.tick()
        observation = strategy.belief.observations[0]
        hole = np.array(config.scene.hole_position[:2])
        return observation, hole - observation.peg_centre_xy_in_world

    return run


#: The example strategy plugin, an installable package of its own.
RASTER_PLUGIN = Path(__file__).resolve().parents[1] / "examples" / "raster_strategy"


def install_raster_plugin() -> None:
    """Install the example plugin into this environment (if missing) and make this process see it."""
    import importlib
    import importlib.metadata
    import site
    import subprocess
    import sys
    import sysconfig

    from peg_search.strategies import STRATEGIES

    try:
        importlib.metadata.distribution("peg-search-raster")
    except importlib.metadata.PackageNotFoundError:
        subprocess.run(
            [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "-e", str(RASTER_PLUGIN)],
            check=True,
            capture_output=True,
        )
        importlib.invalidate_caches()
        site.addsitedir(sysconfig.get_paths()["purelib"])  # run the new .pth of the editable install
    STRATEGIES.refresh()


@pytest.fixture(scope="session")
def raster_plugin() -> None:
    """The example plugin, installed and registered."""
    install_raster_plugin()


def _fake_result(estimate: bool = True, n: int = 4) -> TrialResult:
    """A trial's result made up without a simulation (arbitrary, distinct values)."""
    rng = np.random.default_rng(7)
    log = TrialLog(
        t=np.arange(n) * 0.01, q=rng.normal(size=(n, 7)), dq=rng.normal(size=(n, 7)),
        tau_ext=rng.normal(size=(n, 7)), tau=rng.normal(size=(n, 7)),
        position_peg_in_world=rng.normal(size=(n, 3)), rpy_peg_in_world=rng.normal(size=(n, 3)),
        state=np.arange(n, dtype=np.int16) % len(state_names()), position_d_in_world=rng.normal(size=(n, 3)),
        wrench_ff_in_world=rng.normal(size=(n, 6)), point_ff_in_peg=rng.normal(size=(n, 3)),
        timeline=[(0.0, "Approach"), (0.01, "Tilt"), (0.02, "Insert"), (0.03, "Finish")],
    )  # fmt: skip
    return TrialResult(
        method="tilt", dr_mm=6.6, theta_deg=-137.0, outcome="success", reason="inserted",
        metrics=Metrics(True, 0.01, 0.123456789, 0.03, 0.5 if estimate else None),
        e_true_mm=np.array([-4.826, -4.501]), e_estimate_mm=np.array([-4.7, -4.6]) if estimate else None,
        sim_time_s=0.04, wall_time_s=1.25, log=log,
    )  # fmt: skip


@pytest.fixture
def fake_result() -> Callable[..., TrialResult]:
    """Makes a trial's result without a simulation: ``fake_result(estimate=True)``."""
    return _fake_result
