"""The belief search's last resort: a sweep of its own support (peg_search.strategies.sweep)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from peg_search.control.fsm import PRESS_GAINS
from peg_search.control.impedance import PEG_DOWN_RPY
from peg_search.control.sensing import Observation
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.trial import TrialConfig, TrialResult, run_trial
from peg_search.sim.config import WorldConditions
from peg_search.strategies import BeliefConfig, BeliefSearch, SearchContext
from peg_search.strategies.belief_model import GridBelief
from peg_search.strategies.sweep import PITCH_FRACTION, SweepPath, credible_radius

CLEARANCE = 0.001
SPEED = 0.016
START = np.array([0.6, 0.0])


def _belief() -> GridBelief:
    return GridBelief(START.copy(), 0.0005, 0.0205, 0.0003, 0.00002)


def _samples(path: SweepPath, dt: float = 0.002) -> np.ndarray:
    return np.array([path.at(t)[0] for t in np.arange(0.0, path.duration + dt, dt)])


def _farthest_gap(path: SweepPath, points: np.ndarray) -> float:
    """The largest distance from a point to the sampled path [m]."""
    samples = _samples(path)
    gaps = [float(np.min(np.linalg.norm(samples - p, axis=1))) for p in points]
    return max(gaps)


def test_the_sweep_passes_within_half_its_pitch_of_every_hypothesis():
    """From wherever the peg is, the sweep covers the whole prior support, continuously, at its speed."""
    belief = _belief()
    peg = START + np.array([0.004, -0.003])
    path = SweepPath(peg, START, belief.points_xy_in_world, None, CLEARANCE, SPEED)
    samples = _samples(path)
    assert np.allclose(samples[0], peg)
    steps = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    assert steps.max() <= SPEED * 0.002 * 1.01, "the path jumps or runs faster than its speed"
    subset = belief.points_xy_in_world[:: max(1, len(belief.points_xy_in_world) // 400)]
    assert _farthest_gap(path, subset) <= 0.5 * PITCH_FRACTION * CLEARANCE + 2e-5
    support = float(np.linalg.norm(belief.points_xy_in_world - START, axis=1).max())
    expected = math.pi * support**2 / (PITCH_FRACTION * CLEARANCE * SPEED)
    assert path.duration == pytest.approx(expected, rel=0.05)
    assert np.allclose(path.at(path.duration + 1.0)[1], 0.0), "at rest at its end"


def test_a_concentrated_belief_is_swept_about_its_mode_first():
    """b concentrated away from the start: the path covers b's core before it returns to the start."""
    belief = _belief()
    hole = START + np.array([-0.009, 0.006])
    distance = np.linalg.norm(belief.points_xy_in_world - hole, axis=1)
    weights = np.exp(-0.5 * (distance / 0.0008) ** 2)
    weights /= weights.sum()
    core = credible_radius(
        belief.points_xy_in_world, weights, belief.points_xy_in_world[np.argmax(weights)], 0.9
    )
    assert 0.001 < core < 0.003
    path = SweepPath(START, START, belief.points_xy_in_world, weights, CLEARANCE, SPEED)
    blind = SweepPath(START, START, belief.points_xy_in_world, None, CLEARANCE, SPEED)
    samples = _samples(path)
    first = int(np.argmax(np.linalg.norm(samples - hole, axis=1) <= 0.0003))
    assert first * 0.002 < 6.0, "the core is reached within a few seconds"
    blind_first = int(np.argmax(np.linalg.norm(_samples(blind) - hole, axis=1) <= 0.0003))
    assert first < blind_first / 5
    assert path.duration < blind.duration + 10.0, "the core costs a few seconds more at most"


def test_a_diffuse_belief_is_swept_in_the_prior_order():
    """A belief whose core is wider than a quarter of the support adds no core spiral."""
    belief = _belief()
    uniform = np.full(len(belief.points_xy_in_world), 1.0 / len(belief.points_xy_in_world))
    path = SweepPath(START, START, belief.points_xy_in_world, uniform, CLEARANCE, SPEED)
    blind = SweepPath(START, START, belief.points_xy_in_world, None, CLEARANCE, SPEED)
    assert path.duration == pytest.approx(blind.duration)


FRICTION = Conditions(world=WorldConditions(joint_friction=1.0))


def _friction_trial(**strategy: object) -> TrialResult:
    """dr 10 mm, theta 45 deg at the identified joint friction, where 60 N pushes tilt nothing."""
    config = BeliefConfig(**strategy)  # type: ignore[arg-type]
    return run_trial(
        TrialConfig(method="belief", dr=0.010, theta=math.radians(45.0), conditions=FRICTION, strategy=config)
    )


def test_pushes_that_fail_hand_over_to_the_sweep_which_finds_the_hole():
    """Once the pushes are spent the peg sweeps b's support and drops; without the sweep it fails there."""
    result = _friction_trial(escalate=False)
    states = [state for _, state in result.log.timeline]
    assert result.metrics.success, result.reason
    assert "Sweep" in states and states.index("Sweep") > states.index("Probe")
    without = _friction_trial(escalate=False, sweep_speed=0.0)
    assert not without.metrics.success
    assert "no drop after" in without.reason


def test_pushes_that_tilt_nothing_are_tried_again_harder():
    """12 pushes at 60 N that tilt nothing: the search starts over at the boost force and inserts, no sweep."""
    result = _friction_trial(sweep_speed=0.0)
    states = [state for _, state in result.log.timeline]
    assert result.metrics.success, result.reason
    assert "Move" in states and "Sweep" not in states


def test_a_sweep_without_a_drop_fails_with_both_reasons():
    """A sweep that ends without a drop fails naming what the pushes found and the sweep."""
    strategy = BeliefSearch(BeliefConfig(sweep_speed=0.1, escalate=False))
    position = np.array([0.6, 0.0, 0.2])
    strategy.start(SearchContext(position, 0.010, 0.0105, position, PEG_DOWN_RPY, 5.0, PRESS_GAINS))
    strategy._give_up("no drop after 12 pushes on this approach", 0.0)
    assert strategy._sweep is not None
    end = strategy._sweep.path.duration + 1.0
    action = strategy.step(end, Observation(end, np.zeros(7), np.zeros(7), np.zeros(7)), None)  # type: ignore[arg-type]
    assert action.phase == "Sweep"
    assert action.failure is not None
    assert "no drop after 12 pushes" in action.failure and "sweep of b's support" in action.failure


def test_an_escalated_push_is_never_boosted_below_its_force():
    """Past the boost force (an escalated push), a held tilt keeps the push's own force."""
    config = BeliefConfig(force=160.0)
    late = config.ramp_time + config.hold_time + 2.0 * config.ramp_time
    assert config.rim_force(late, boosted=True) == pytest.approx(160.0)
    assert BeliefConfig().rim_force(late, boosted=True) == pytest.approx(BeliefConfig().boost_force)


def test_the_force_is_raised_up_to_its_limit_and_reset_for_a_new_approach():
    """Each round of pushes that tilt nothing raises the force by boost/force, to 200 N; a new approach starts at 60 N."""
    strategy = BeliefSearch(BeliefConfig(sweep_speed=0.0))
    position = np.array([0.6, 0.0, 0.2])
    context = SearchContext(position, 0.010, 0.0105, position, PEG_DOWN_RPY, 5.0, PRESS_GAINS)
    strategy.start(context)
    forces = []
    for _ in range(5):
        strategy._give_up("no drop after 12 pushes on this approach", 0.0)
        forces.append(strategy.config.force)
    assert forces[:3] == pytest.approx([100.0, 100.0 * 100.0 / 60.0, 200.0])
    assert forces[3:] == [200.0, 200.0]
    assert strategy._failure is not None, "at the limit the search gives up (no sweep here)"
    strategy.start(context)
    assert strategy.config.force == 60.0 and strategy._failure is None
