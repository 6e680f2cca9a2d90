"""The belief search: its models against geometry and simulation, its updates, end-to-end trials."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from peg_search.control.calibration import tared as _tared
from peg_search.control.dynamics import ControllerModel
from peg_search.control.fsm import PRESS_GAINS, FsmConfig
from peg_search.control.impedance import PEG_DOWN_RPY, Command
from peg_search.control.sensing import Observation, SensingConditions, SensorNoise
from peg_search.errors import InvalidParameterError
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.trial import TrialConfig, TrialRunner, run_trial
from peg_search.sim.config import SceneConfig, WorldConditions
from peg_search.strategies import BeliefConfig, BeliefSearch, SearchContext
from peg_search.strategies.belief_model import (
    GridBelief,
    MoveObservation,
    PushObservation,
    TiltLine,
    chord_offset,
    tilt_probability,
)
from peg_search.strategies.belief_move import MoveTuning
from peg_search.strategies.footprint_model import ObservationTuning

R_PEG, R_HOLE = 0.010, 0.0105


def _push(centre, angle, line, config=None):
    config = config or BeliefConfig()
    return PushObservation(
        np.asarray(centre, float), angle, line, R_PEG, R_HOLE, config.observation.tilt_margin, config.observation.tilt_width,
        config.lapse, config.observation.angle_floor, config.observation.offset_floor, 0.0,
    )  # fmt: skip


def test_tilt_rule_is_the_support_region_test():
    """Sharp limit: a rim push tilts iff the rim point lies over the hole (outside the support hull)."""
    rng = np.random.default_rng(1)
    radius = rng.uniform(R_HOLE - R_PEG + 1e-4, R_HOLE + R_PEG - 1e-4, 2000)
    direction = rng.uniform(-math.pi, math.pi, 2000)
    v = radius[:, None] * np.stack([np.cos(direction), np.sin(direction)], axis=1)
    for angle in (0.0, 1.0, -2.5):
        p = tilt_probability(v, angle, R_PEG, R_HOLE, margin=0.0, width=1e-9, lapse=0.0)
        rim = R_PEG * np.array([math.cos(angle), math.sin(angle)])
        over_hole = np.linalg.norm(rim - v, axis=1) < R_HOLE
        clear = np.abs(np.linalg.norm(rim - v, axis=1) - R_HOLE) > 1e-6
        np.testing.assert_array_equal(p[clear] > 0.5, over_hole[clear])


@pytest.mark.parametrize("d", [0.0067, 0.010, 0.015, 0.020])
def test_chord_offset_is_where_the_circles_cross(d):
    a = float(chord_offset(np.array(d), R_PEG, R_HOLE))
    half = math.sqrt(R_PEG**2 - a * a)
    for y in (half, -half):  # the chord's ends lie on both circles
        assert math.hypot(a, y) == pytest.approx(R_PEG, abs=1e-12)
        assert math.hypot(a - d, y) == pytest.approx(R_HOLE, abs=1e-12)
    line = TiltLine(0.7, a, 0.0, 0.0, 0.01, 10)
    np.testing.assert_allclose(line.displacement(R_PEG, R_HOLE), d * np.array([math.cos(0.7), math.sin(0.7)]))


def test_noiseless_map_is_within_a_tenth_of_a_millimetre():
    """An exact o_t of a random v gives a mode within 0.1 mm of it (grid plus local refinement)."""
    rng = np.random.default_rng(3)
    config = BeliefConfig()
    for _ in range(5):
        d, direction = rng.uniform(0.0067, 0.015), rng.uniform(-math.pi, math.pi)
        v = d * np.array([math.cos(direction), math.sin(direction)])
        belief = GridBelief(
            np.zeros(2), R_HOLE - R_PEG, R_HOLE + R_PEG, config.grid_step, config.observation.refine_step
        )
        line = TiltLine(direction, float(chord_offset(np.array(d), R_PEG, R_HOLE)), 0.0, 0.0, 0.01, 10)
        belief.update(_push(np.zeros(2), direction, line, config))
        assert np.linalg.norm(belief.mode() - v) < 1e-4
        assert belief.mass_within(belief.mode(), 0.0003) > config.move_confidence


def test_no_tilt_and_a_missed_move_remove_their_hypotheses():
    config = BeliefConfig()
    belief = GridBelief(
        np.zeros(2), R_HOLE - R_PEG, R_HOLE + R_PEG, config.grid_step, config.observation.refine_step
    )
    belief.update(_push(np.zeros(2), 0.0, None, config))
    w = belief.weights()
    d = np.linalg.norm(belief.points_xy_in_world, axis=1)
    past_chord = R_PEG * belief.points_xy_in_world[:, 0] / d - chord_offset(d, R_PEG, R_HOLE)
    ahead = past_chord > 0.004  # the rim point at +x lies 4 mm past these hypotheses' chords
    assert ahead.any() and w[ahead].max() < 0.05 * w.max()  # the lapse rate keeps a little
    target = np.array([-0.010, 0.0])
    before = belief.log_posterior(np.array([target, [0.0, 0.010], [-0.005, 0.0008]]))
    belief.update(MoveObservation(np.array([[0.0, 0.0], target]), 0.0003, 5e-5, 0.05))
    after = belief.log_posterior(np.array([target, [0.0, 0.010], [-0.005, 0.0008]]))
    # under the path: down by the miss rate; 10 mm off it: unchanged; 0.8 mm off: nearly unchanged
    on_path = math.log(1.0 - 0.95 / (1.0 + math.exp(-0.0003 / 5e-5)))  # about log(0.05)
    np.testing.assert_allclose(after - before, [on_path, 0.0, 0.0], atol=1e-4)


def test_config_is_validated():
    assert BeliefConfig().push_time == pytest.approx(0.95)  # a push without a tilt, against tilt's 1.6 s
    with pytest.raises(InvalidParameterError, match="ramp_time"):
        BeliefConfig(ramp_time=0.0)
    with pytest.raises(InvalidParameterError, match="drop_fraction"):
        ObservationTuning(drop_fraction=1.5)


def _first_push(
    first_observation, dr: float, theta: float, angle: float
) -> tuple[PushObservation, np.ndarray]:
    """The first push of a trial at rim angle ``angle``, and the true v at its reference."""
    config = TrialConfig(method="belief", dr=dr, theta=theta,
                         strategy=BeliefConfig(n_angles=1, first_angle=angle, max_probes=1))  # fmt: skip
    observation, v = first_observation(config)
    assert isinstance(observation, PushObservation)
    return observation, v


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_simulated_tilt_line_lies_where_the_model_predicts(seed, first_observation):
    """For random v, MuJoCo's tilt line is the model's chord within the likelihood's stated sigmas."""
    rng = np.random.default_rng(seed)
    dr, theta = rng.uniform(0.0067, 0.015), rng.uniform(-math.pi, math.pi)
    observation, v = _first_push(first_observation, dr, theta, theta + rng.uniform(-0.3, 0.3))
    assert observation.line is not None, "a push towards the hole tilts"
    d = float(np.linalg.norm(v))
    sigma_angle, sigma_offset = observation.sigmas()
    angle_error = math.remainder(math.atan2(v[1], v[0]) - observation.line.normal_angle, math.tau)
    offset_error = (
        float(chord_offset(np.array(d), R_PEG, R_HOLE))
        + BeliefConfig().observation.offset_bias
        - observation.line.offset
    )
    assert abs(angle_error) < 3.0 * sigma_angle, (math.degrees(angle_error), math.degrees(sigma_angle))
    assert abs(offset_error) < 3.0 * sigma_offset, (offset_error, sigma_offset)
    # and the belief's likelihood of the true v is near its best
    config = BeliefConfig()
    exact = PushObservation(observation.peg_centre_xy_in_world, observation.angle, observation.line,
                            R_PEG, R_HOLE, config.observation.tilt_margin, config.observation.tilt_width, config.lapse,
                            config.observation.angle_floor, config.observation.offset_floor, config.observation.offset_bias)  # fmt: skip
    assert exact.log_likelihood((observation.peg_centre_xy_in_world + v)[None])[0] > -0.5 * 9.0 * 2


def test_a_push_on_the_support_side_does_not_tilt(first_observation):
    observation, v = _first_push(first_observation, 0.010, math.radians(40.0), math.radians(40.0 + 180.0))
    assert observation.line is None
    p = tilt_probability(v[None], observation.angle, R_PEG, R_HOLE, BeliefConfig().observation.tilt_margin,
                         BeliefConfig().observation.tilt_width, 0.0)  # fmt: skip
    assert p[0] < 1e-6


def _assert_searched(result, label):
    assert result.metrics.success, label
    states = [s for _, s in result.log.timeline]
    assert states[0] == "Approach" and states[-2:] == ["Insert", "Finish"], label
    assert {"Probe", "Move"} <= set(states), label


@pytest.mark.parametrize("dr_mm", [6.67, 10.0, 15.0])
def test_belief_search_end_to_end(dr_mm):
    """Every trial of the grid succeeds with epsilon < 1.5 deg and T_s < 12 s (the mean: docs/belief.md)."""
    for theta_deg in (-137.0, -45.0, 60.0, 170.0):
        result = run_trial(TrialConfig(method="belief", dr=dr_mm * 1e-3, theta=math.radians(theta_deg)))
        label = f"dr={dr_mm} theta={theta_deg}: {result.reason}"
        _assert_searched(result, label)
        assert result.metrics.direction_error_deg < 1.5, label
        assert result.metrics.search_time_s < 12.0, label


@pytest.mark.parametrize(("dr_mm", "theta_deg"), [(7.0, 20.0), (11.0, -100.0), (14.0, 150.0)])
def test_belief_search_with_a_tight_hole(dr_mm, theta_deg):
    """0.3 mm diametral clearance: the nominal radii and the drop radius follow the scene."""
    config = TrialConfig(method="belief", dr=dr_mm * 1e-3, theta=math.radians(theta_deg),
                         scene=SceneConfig(clearance=0.0003))  # fmt: skip
    result = run_trial(config)
    _assert_searched(result, f"{dr_mm} {theta_deg}: {result.reason}")


@pytest.mark.parametrize(
    ("dr_mm", "theta_deg", "seed"), [(8.0, -30.0, 1), (12.0, 120.0, 2), (15.0, -160.0, 3)]
)
def test_belief_search_with_sensor_noise(dr_mm, theta_deg, seed):
    config = TrialConfig(method="belief", dr=dr_mm * 1e-3, theta=math.radians(theta_deg),
                         noise=SensorNoise(q_std=2e-5, tau_ext_std=0.2), seed=seed)  # fmt: skip
    result = run_trial(config)
    _assert_searched(result, f"{dr_mm} {theta_deg} seed {seed}: {result.reason}")


def test_a_move_without_a_drop_is_counted_and_the_search_goes_on():
    """A model wrong by 1 mm sends the first Moves beside the hole; the misses move b, and it inserts."""
    wrong = BeliefConfig(
        observation=ObservationTuning(offset_bias=0.001, offset_floor=3e-5), move=MoveTuning(stop_sigmas=0.0)
    )
    runner = TrialRunner(TrialConfig(method="belief", dr=0.010, theta=math.radians(60.0), strategy=wrong))
    while not runner.tick():
        pass
    result = runner.result()
    assert result.metrics.success, result.reason
    strategy = runner.strategy
    assert isinstance(strategy, BeliefSearch) and strategy.belief is not None
    misses = [o for o in strategy.belief.observations if isinstance(o, MoveObservation)]
    assert misses, "the first Move should have missed"
    states = [s for _, s in result.log.timeline]
    assert states.count("Move") >= 2 and states[-2:] == ["Insert", "Finish"]


@pytest.mark.parametrize("method", ["belief", "tilt"])
def test_heavy_torque_noise_does_not_fake_contact_in_the_air(method):
    """tau_ext noise 0.5 N m: contact needs the averaged force above its noise and the height change."""
    config = TrialConfig(
        method=method, dr=0.010, theta=math.radians(60.0), noise=SensorNoise(tau_ext_std=0.5), seed=4
    )
    result = run_trial(config)
    assert result.metrics.success, result.reason
    approach_end = result.log.timeline[1][0]
    assert approach_end > 3.0, "contact came before the peg could reach the plate"


def _context() -> SearchContext:
    return SearchContext(np.array([0.6, 0.0, 0.2]), R_PEG, R_HOLE, np.array([0.6, 0.0, 0.2]), PEG_DOWN_RPY,
                         5.0, PRESS_GAINS)  # fmt: skip


def test_an_emptied_belief_fails_with_its_reason():
    """Without the sweep, observations that rule out every hypothesis end the search in Fail, with that reason."""
    config = BeliefConfig(
        observation=ObservationTuning(outlier=0.0, angle_floor=1e-3, offset_floor=1e-5), sweep_speed=0.0
    )
    strategy = BeliefSearch(config)
    strategy.start(_context())
    assert strategy.belief is not None and strategy.belief.plausible(config.observation.rule_out)
    # Two sharp tilt lines that no one hole explains: one towards +x, one towards -x.
    a = float(chord_offset(np.array(0.010), R_PEG, R_HOLE))
    first = dataclasses.replace(
        _push([0.6, 0.0], 0.0, TiltLine(0.0, a, 0.0, 0.0, 0.01, 10), config), outlier=0.0
    )
    strategy.belief.update(first)
    assert strategy.belief.plausible(config.observation.rule_out)
    second = dataclasses.replace(first, angle=math.pi, line=TiltLine(math.pi, a, 0.0, 0.0, 0.01, 10))
    strategy._observe(second, 1.0)
    assert not strategy.belief.plausible(config.observation.rule_out)
    kin = type("K", (), {})()  # step needs no kinematics once the belief is empty
    action = strategy.step(1.02, Observation(1.02, np.zeros(7), np.zeros(7), np.zeros(7)), kin)  # type: ignore[arg-type]
    assert action.failure is not None and "belief empty" in action.failure


def test_a_retry_keeps_the_belief():
    """With --retries, a failed approach resets, re-approaches and searches on with what it learned."""
    config = TrialConfig(method="belief", dr=0.010, theta=math.radians(60.0),
                         strategy=BeliefConfig(max_probes=1, sweep_speed=0.0), fsm=FsmConfig(retries=2))  # fmt: skip
    runner = TrialRunner(config)
    while not runner.tick():
        pass
    result = runner.result()
    states = [s for _, s in result.log.timeline]
    assert result.metrics.success, result.reason
    assert "Reset" in states
    strategy = runner.strategy
    assert isinstance(strategy, BeliefSearch) and strategy.attempts >= 2
    pushes = [o for o in strategy.belief.observations if isinstance(o, PushObservation)]  # type: ignore[union-attr]
    assert len({round(o.angle, 6) for o in pushes}) == len(pushes), "each approach pushed somewhere new"


def test_the_tare_takes_the_free_air_wrench_off_about_the_peg_frame():
    """About {P} the tared command's feed-forward is the commanded wrench less the free-air one."""
    rng = np.random.default_rng(0)
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    rotation *= np.linalg.det(rotation)
    point = np.array([0.01, -0.004, 0.0])
    wrench, free = rng.normal(size=6), rng.normal(size=6)
    command = Command(np.zeros(3), PEG_DOWN_RPY, wrench_ff_in_world=wrench, point_ff_in_peg=point)
    tared = _tared(command, free, rotation).wrench_ff_in_world
    offset = rotation @ point

    def about_peg(w):
        return np.concatenate([w[:3], w[3:] + np.cross(offset, w[:3])])

    np.testing.assert_allclose(about_peg(tared), about_peg(wrench) - free, atol=1e-12)


@pytest.mark.parametrize(
    ("label", "conditions", "max_epsilon_deg"),
    [
        ("hole tilted 1 deg", Conditions(world=WorldConditions(hole_tilt=math.radians(1.0))), 1.5),
        ("joint friction 0.3x", Conditions(world=WorldConditions(joint_friction=0.3)), 1.5),
        (
            # The wrong model's gravity shifts the peg by about a millimetre on its way down, so
            # the start's displacement, which epsilon is measured from, is off by a few degrees.
            "observer with 5 % model error",
            Conditions(
                sensing=SensingConditions(tau_ext_source="observer"), model=ControllerModel(mass_error=0.05)
            ),
            6.0,
        ),
    ],
)
def test_belief_search_off_the_ideal_world(label, conditions, max_epsilon_deg):
    """The flush seat, the plate's orientation, the 60 N push and the tare (docs/belief.md), each
    where the search without it failed: a tilted plate, joint friction, a wrong model."""
    config = TrialConfig(method="belief", dr=0.008, theta=math.radians(40.0), conditions=conditions)
    result = run_trial(config)
    _assert_searched(result, f"{label}: {result.reason}")
    assert result.metrics.direction_error_deg < max_epsilon_deg, label


def test_a_search_never_started_has_no_estimate():
    """An aligned start (the peg drops into the hole in Approach) never starts the search: the
    trial still asks for the estimate, which is then None, not an error."""
    assert BeliefSearch().estimate() is None
    config = TrialConfig(method="belief", dr=0.0, theta=0.0, time_limit=8.0)
    result = run_trial(config)
    assert result.outcome in ("success", "fail"), result.reason
    assert "Error" not in result.reason, result.reason


def test_a_rotation_about_no_line_is_weighed_as_either(monkeypatch):
    """A push whose tilt never defines a line (offset deviation above ``max_offset_std`` at its end)
    and never grew to ``grown_tilt`` is weighed as o_s and o_t (``unfounded_weight``); the same
    push with a line fitted to a tenth of a millimetre, or one that grew to degrees (a noisy fit of
    a real tilt), is o_t alone."""
    config = BeliefConfig()
    a = float(chord_offset(np.array(0.010), R_PEG, R_HOLE))
    weights = []
    cases = [
        (2.0 * config.observation.max_offset_std, 0.3),
        (0.1 * config.observation.max_offset_std, 0.3),
        (2.0 * config.observation.max_offset_std, 3.0),
    ]
    for offset_std, peak_deg in cases:
        strategy = BeliefSearch(config)
        strategy.start(_context())
        push = strategy._push
        assert push is not None and push.angle == config.first_angle
        push.tilted, push.position_reference = True, np.array([0.6, 0.0, 0.2])
        push.peak = math.radians(peak_deg)
        line = TiltLine(0.0, a, 0.01, offset_std, 0.005, 10)
        monkeypatch.setattr(push, "fit", lambda line=line: line)
        strategy._end_push(push, 1.0, np.array([R_PEG, 0.0, 0.0]))
        observation = strategy.belief.observations[-1]  # type: ignore[union-attr]
        assert isinstance(observation, PushObservation) and observation.tilted
        weights.append(observation.flat_weight)
    assert weights == [config.observation.unfounded_weight, 0.0, 0.0]


def test_a_push_weighed_as_either_spares_the_supported_hypotheses():
    """With w = 0.5: a hole whose chord is the line keeps about half of o_t's likelihood, a hole
    away from the pushed rim (the point supported) half of o_s's, and a hole under the rim whose
    chord lies elsewhere is ruled down as by o_t."""
    a = float(chord_offset(np.array(0.010), R_PEG, R_HOLE))
    line = TiltLine(0.0, a, 0.01, 2e-3, 0.005, 10)
    sharp = _push([0.0, 0.0], 0.0, line)
    both = dataclasses.replace(sharp, flat_weight=0.5)
    flat = dataclasses.replace(sharp, line=None)
    holes = np.array([[0.010, 0.0], [-0.010, 0.0], [0.007, 0.007]])  # on the line, behind, elsewhere
    tilt_ll, both_ll, flat_ll = (o.log_likelihood(holes) for o in (sharp, both, flat))
    np.testing.assert_allclose(np.exp(both_ll), 0.5 * np.exp(tilt_ll) + 0.5 * np.exp(flat_ll), rtol=1e-12)
    assert both_ll[1] == pytest.approx(math.log(0.5) + flat_ll[1], abs=1e-3)  # behind: supported
    assert both_ll[0] > both_ll[2] + 2.0  # the line's hole is favoured over one it contradicts


def test_the_peg_goes_back_to_the_start_when_pushes_from_there_are_likelier_to_tilt():
    """A Move that ended far out leaves b's hypotheses out of every push's reach: the next action
    is a straight Move back to the search start, not a push; from the start it pushes again."""
    strategy = BeliefSearch()
    context = _context()
    strategy.start(context)
    start = context.position_start_in_world[:2]
    belief = strategy.belief
    assert belief is not None
    # A broad tilt towards +x from the start: b is a wedge about 10 mm out, a push there at 0 deg
    # would tilt; from 4 cm out no push reaches it, and no Move through b's mode is likely to drop.
    a = float(chord_offset(np.array(0.010), R_PEG, R_HOLE))
    belief.update(_push(start, 0.0, TiltLine(0.0, a, 0.3, 5e-4, 0.01, 10)))
    far = start + np.array([0.040, 0.0])
    assert strategy._drop_probability() < strategy.config.move_confidence
    strategy._push, strategy._peg_centre = None, far.copy()
    strategy._decide(2.0)
    assert strategy._drop_probability() < strategy.config.move_confidence
    assert strategy._push is None and strategy._settle_until is not None
    np.testing.assert_array_equal(strategy._target, start)
    kin = type("K", (), {"position_peg_in_world": np.array([*far, 0.2])})()
    strategy._begin_move(2.1, kin)  # type: ignore[arg-type]
    move = strategy._move
    assert move is not None and move.stop == pytest.approx(0.040)
    np.testing.assert_allclose(move.direction, [-1.0, 0.0], atol=1e-12)
    strategy._move, strategy._settle_until, strategy._peg_centre = None, None, start.copy()
    strategy._decide(3.0)
    assert strategy._push is not None and strategy._target is None


def test_belief_search_under_the_realistic_preset_on_the_downhill_side():
    """``--preset realistic`` with the hole uphill of the peg (theta 180 deg): the first push, on the
    downhill side, turns the face by a fraction of a degree about no line. Before the rules above
    (and going back to the start) it read as a tilt, the Moves went 2 cm the wrong way, and 12 pushes from there found
    nothing; now it inserts."""
    from peg_search.experiment.conditions import preset

    realistic = preset("realistic")
    config = TrialConfig(method="belief", dr=0.00667, theta=math.pi, conditions=realistic.conditions,
                         noise=realistic.noise)  # fmt: skip
    result = run_trial(config)
    _assert_searched(result, result.reason)


@pytest.mark.parametrize(
    ("normal_deg", "inside_mm", "tilted"),
    [(0.0, 0.9, False), (0.0, 1.5, True), (50.0, 0.9, True), (50.0, 0.5, False)],
)
def test_a_line_square_to_the_pushed_radius_near_the_rim_is_a_pivot(
    monkeypatch, normal_deg, inside_mm, tilted
):
    """Pushed at 0 deg: a line square to the radius within s_0 (1.2 mm) of the rim point is the peg
    pivoting about the point (o_s); one turned 50 deg away is a chord unless within s_0 / 2."""
    strategy = BeliefSearch()
    strategy.start(_context())
    push = strategy._push
    assert push is not None and push.angle == 0.0
    push.tilted, push.position_reference = True, np.array([0.6, 0.0, 0.2])
    normal = math.radians(normal_deg)
    line = TiltLine(normal, R_PEG * math.cos(normal) - inside_mm * 1e-3, 0.005, 5e-5, 0.01, 10)
    monkeypatch.setattr(push, "fit", lambda: line)
    strategy._end_push(push, 1.0, np.array([R_PEG, 0.0, 0.0]))
    observation = strategy.belief.observations[-1]  # type: ignore[union-attr]
    assert isinstance(observation, PushObservation) and observation.tilted is tilted


def test_a_tilt_held_for_its_fit_is_pushed_harder():
    """Past the hold (the extra hold of a tilted push) the rim force ramps from 60 N to boost_force."""
    c = BeliefConfig()
    end = c.ramp_time + c.hold_time
    assert c.rim_force(0.5 * c.ramp_time, True) == pytest.approx(0.5 * c.force)
    assert c.rim_force(end, True) == pytest.approx(c.force)
    assert c.rim_force(end + 0.5 * c.ramp_time, True) == pytest.approx(0.5 * (c.force + c.boost_force))
    assert c.rim_force(end + c.push.extra_hold_time, True) == pytest.approx(c.boost_force)
    assert c.rim_force(end + c.push.extra_hold_time, False) == pytest.approx(c.force)  # polygons


def test_belief_search_under_the_realistic_preset_at_the_far_edge(monkeypatch):
    """dr 15 mm, the hole uphill: the push towards the hole tilted the face by 0.5 deg only (the
    joints' friction and the model error against 60 N at 2.5 mm past the chord), its line fitted
    3.7 mm out, past the rim, so it read as a pivot; twelve pushes found nothing. With the 100 N of
    the extra hold the tilts grow to 1.3-1.6 deg, the second one's line is kept, and the Move
    inserts (docs/belief.md). That was the preset before issue 26 (no sensor offset, no free-air
    calibration: belief's tare alone); with the calibration the unboosted search inserts too."""
    from peg_search.control import calibration
    from peg_search.experiment.conditions import preset

    realistic = preset("realistic")
    config = TrialConfig(method="belief", dr=0.015, theta=math.radians(-143.389830508475),
                         conditions=realistic.conditions, noise=realistic.noise)  # fmt: skip
    result = run_trial(config)
    _assert_searched(result, result.reason)
    # Without the sweep of b's support, which would take any search that fails here.
    unboosted = dataclasses.replace(
        config, strategy=BeliefConfig(boost_force=BeliefConfig().force, sweep_speed=0.0)
    )
    assert run_trial(unboosted).metrics.success
    before = dataclasses.replace(
        unboosted,
        conditions=dataclasses.replace(
            config.conditions, sensing=dataclasses.replace(config.conditions.sensing, tau_bias=0.0)
        ),
    )
    monkeypatch.setattr(calibration.FreeAirCalibration, "active", property(lambda self: False))
    assert not run_trial(before).metrics.success


def test_a_small_tilt_with_a_good_line_is_not_pushed_harder(monkeypatch):
    """A soft contact (solref 0.005 s) gives under the push: a small tilt about a well-fitted line.
    Pushed at 100 N it sank past the pivot rule's margin and emptied the belief at dr 15 mm; only
    poorly fitted small tilts are boosted, and the trial inserts."""
    seen: list[tuple[bool, float]] = []
    end_push = BeliefSearch._end_push

    def record(self, push, time, rim):
        if push.tilted and push.boosted is not None:
            seen.append((push.boosted, push.fit().offset_std))
        end_push(self, push, time, rim)

    monkeypatch.setattr(BeliefSearch, "_end_push", record)
    soft = Conditions(world=WorldConditions(contact_timeconst=0.005))
    result = run_trial(TrialConfig(method="belief", dr=0.015, theta=math.pi, conditions=soft))
    _assert_searched(result, result.reason)
    target = BeliefConfig().push.fit_offset_target
    assert (False, pytest.approx(0.0, abs=target)) in seen  # the first push's give, held at 60 N
    assert all(boosted == (offset_std > target) for boosted, offset_std in seen), seen


def test_a_seat_that_goes_on_ends_by_its_longest_time(monkeypatch):
    """Under 2 ms of delay, without the law's prediction over it, the compliant seat never comes to
    rest; it must still end after seat_max_time (it used to restart its own clock, and a trial sat
    146 s in one seat)."""
    ended: list[float] = []
    end_push = BeliefSearch._end_push

    def record(self, push, time, rim):
        ended.append(time)
        end_push(self, push, time, rim)

    monkeypatch.setattr(BeliefSearch, "_end_push", record)
    late = Conditions(sensing=SensingConditions(delay=0.002), model=ControllerModel(delay_prediction=False))
    runner = TrialRunner(
        TrialConfig(method="belief", dr=0.015, theta=math.pi, conditions=late, time_limit=20.0)
    )
    while not runner.tick():
        pass
    c = BeliefConfig()
    longest = (
        c.push.seat_max_time
        + c.ramp_time
        + c.hold_time
        + c.push.extra_hold_time
        + c.push.release_time
        + c.push.settle_time
    )
    assert len(ended) >= 3
    assert max(np.diff(ended)) <= longest + 0.05
