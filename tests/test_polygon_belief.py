"""The belief's polygon models: the support chord against brute force, the noiseless MAP, the Move's box."""

from __future__ import annotations

import dataclasses
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from peg_search.control.fsm import PRESS_GAINS
from peg_search.control.impedance import PEG_DOWN_RPY
from peg_search.errors import InvalidParameterError
from peg_search.experiment.sweep import SweepConfig
from peg_search.experiment.trial import TrialConfig, run_trial, strategy_parameters
from peg_search.shapes import footprint
from peg_search.sim.config import SceneConfig
from peg_search.strategies import BeliefConfig, SearchContext
from peg_search.strategies.belief_model import TiltLine
from peg_search.strategies.belief_move import MoveTuning
from peg_search.strategies.footprint_model import ObservationTuning, footprint_model
from peg_search.strategies.polygon_footprint import PolygonFootprint
from peg_search.strategies.polygon_model import (
    BoxMoveObservation,
    FootprintBelief,
    PolygonPushObservation,
    boundary_points,
    box_distance,
    clipped_chord,
    partial_overlap,
    support_chord,
)
from peg_search.strategies.round_footprint import RoundFootprint
from peg_search.strategies.tilt_detector import PushTuning
from peg_search.validation import bound_of

SHAPES = {"square": (0.020, 0.020), "rect": (0.020, 0.030)}
CLEARANCE = 0.001


def _random_displacements(peg, hole, n, seed):
    rng = np.random.default_rng(seed)
    reach = np.add(peg.half_size_xy, hole.half_size_xy)
    v = rng.uniform(-reach, reach, (8 * n, 2))
    return v[partial_overlap(peg, hole, v)][:n]


@pytest.mark.parametrize("shape", ["square", "rect"])
def test_support_chord_matches_brute_force(shape):
    """Sampled face minus the hole, its hull, pushes in or out of it: the chord says the same."""
    peg = footprint(shape, SHAPES[shape])
    hole = peg.grown(CLEARANCE)
    step = 1e-4
    hx, hy = peg.half_size_xy
    gx, gy = np.meshgrid(np.arange(-hx, hx + step / 2, step), np.arange(-hy, hy + step / 2, step))
    face = np.stack([gx.ravel(), gy.ravel()], axis=1)
    pushes = boundary_points(peg.vertices_xy, 120)
    v = _random_displacements(peg, hole, 25, seed=4)
    n_hat, offset, length = support_chord(peg, hole, v)
    # The closed form for rectangles is the general clipping's answer.
    for mine, general in zip(
        (n_hat, offset, length), clipped_chord(peg.vertices_xy, hole.vertices_xy, v), strict=True
    ):
        np.testing.assert_allclose(mine, general, atol=1e-12)
    tilting = 0
    for vi, ni, ai in zip(v, n_hat, offset, strict=True):
        over_hole = np.all(np.abs(face - vi) < hole.half_size_xy, axis=1)
        hull = ConvexHull(face[~over_hole])
        beyond = pushes @ hull.equations[:, :2].T + hull.equations[:, 2]  # > 0 outside a facet
        outside = beyond.max(axis=1) > 1e-9
        s = pushes @ ni - ai
        clear = np.abs(s) > 2 * step
        np.testing.assert_array_equal(outside[clear], s[clear] > 0.0)
        # The facet each tilting push lies beyond is the chord, to the sampling's resolution.
        for j in np.flatnonzero(outside & clear):
            facet = hull.points[hull.simplices[int(np.argmax(beyond[j]))]]
            np.testing.assert_allclose(facet @ ni - ai, 0.0, atol=1.5 * step)
            tilting += 1
    assert tilting > 100


def _exact_push(peg, hole, v, config):
    """An exact o_t of v at the boundary point farthest past its chord (None if no push would confirm)."""
    n_hat, offset, _ = support_chord(peg, hole, v[None])
    points = boundary_points(peg.vertices_xy, config.n_angles)
    s = points @ n_hat[0] - offset[0]
    if s.max() < config.observation.tilt_margin + 3.0 * config.observation.tilt_width:
        return None, n_hat[0]
    line = TiltLine(math.atan2(n_hat[0, 1], n_hat[0, 0]), float(offset[0]), 0.0, 0.0, 0.01, 10)
    observation = PolygonPushObservation(
        np.zeros(2), points[int(np.argmax(s))], line, peg, hole,
        config.observation.tilt_margin, config.observation.tilt_width, config.lapse, config.observation.angle_floor, config.observation.offset_floor,
    )  # fmt: skip
    return observation, n_hat[0]


@pytest.mark.parametrize("shape", ["square", "rect"])
def test_noiseless_map_is_within_a_tenth_of_a_millimetre(shape):
    """One exact o_t: the mode within 0.1 mm along the chord's normal, and across it unless the chord is an edge's.

    A chord parallel to an edge (the hole offset along one axis by less than half the clearance)
    says nothing about the other coordinate, which b_0 already holds within half the clearance.
    """
    peg = footprint(shape, SHAPES[shape])
    hole = peg.grown(CLEARANCE)
    config = BeliefConfig()
    checked = 0
    for v in _random_displacements(peg, hole, 12, seed=5):
        observation, n_hat = _exact_push(peg, hole, v, config)
        if observation is None:
            continue
        belief = FootprintBelief.over(
            np.zeros(2), peg, hole, config.grid_step, config.observation.refine_step
        )
        belief.update(observation)
        error = belief.mode() - v
        assert abs(error @ n_hat) < 1e-4
        if np.abs(n_hat).min() > 1e-6:
            assert np.linalg.norm(error) < 1e-4
        else:
            assert np.abs(error).max() < 0.5 * CLEARANCE + 1e-4
        checked += 1
    assert checked >= 8


def test_a_move_without_a_drop_removes_the_box_around_its_path():
    """The L-infinity distance to a path is the sampled one's; hypotheses under the path lose weight."""
    rng = np.random.default_rng(6)
    path = np.cumsum(rng.normal(0.0, 0.002, (6, 2)), axis=0)
    near = path[rng.integers(0, 6, 100)] + rng.uniform(-0.0004, 0.0004, (100, 2))
    points = np.concatenate([rng.uniform(-0.01, 0.01, (200, 2)), near])
    t = np.linspace(0.0, 1.0, 2001)[:, None, None]
    dense = (path[:-1][None] + t * np.diff(path, axis=0)[None]).reshape(-1, 2)
    brute = np.abs(points[:, None, :] - dense[None]).max(axis=2).min(axis=1)
    np.testing.assert_allclose(box_distance(points, path), brute, atol=2e-6)
    observation = BoxMoveObservation(path, 0.0003, 5e-5, 0.05)
    expected = np.log(1.0 - 0.95 / (1.0 + np.exp(-(0.0003 - brute) / 5e-5)))
    np.testing.assert_allclose(observation.log_likelihood(points), expected, atol=0.05)
    assert (expected < math.log(0.1)).sum() > 20 and (expected > -1e-6).sum() > 100  # both kinds are there


def _shaped(shape, size, dr_mm, theta_deg):
    scene = SceneConfig(peg_shape=shape, peg_size=size)
    return run_trial(TrialConfig(method="belief", dr=dr_mm * 1e-3, theta=math.radians(theta_deg), scene=scene,
                                 time_limit=25.0))  # fmt: skip


@pytest.mark.parametrize("dr_mm", [6.67, 10.0, 15.0])
def test_belief_inserts_a_square_peg_end_to_end(dr_mm):
    """A 3 x 4 grid of the 20 mm square peg over its 21 mm hole: every trial pushes, moves and inserts."""
    for theta_deg in (-137.0, -45.0, 60.0, 170.0):
        result = _shaped("square", SHAPES["square"], dr_mm, theta_deg)
        label = f"dr={dr_mm} theta={theta_deg}: {result.reason}"
        states = [s for _, s in result.log.timeline]
        assert result.metrics.success and states[-2:] == ["Insert", "Finish"], label
        assert {"Probe", "Move"} <= set(states), label
        assert result.metrics.search_time_s < 12.0, label


def test_belief_inserts_a_rectangular_peg():
    """20 x 30 mm: the hole lies off both axes, so the first tilt is about a corner's diagonal."""
    result = _shaped("rect", SHAPES["rect"], 11.0, 35.0)
    assert result.metrics.success, result.reason


def test_a_default_belief_sweep_keeps_the_stored_hash():
    """The fields belief gained for polygons (``later_fields``) leave a default sweep's hash as stored."""
    store = Path(__file__).parents[1] / "docs" / "belief-results" / "results.sqlite"
    with sqlite3.connect(store) as connection:
        stored = {row[0] for row in connection.execute("select distinct params_hash from trials")}
    sweep = SweepConfig(methods=("belief",), strategies={"belief": BeliefConfig()})
    assert stored == {sweep.experiment_hash()}
    changed = SweepConfig(methods=("belief",), strategies={"belief": BeliefConfig(yaw_std=0.0)})
    assert changed.experiment_hash() != sweep.experiment_hash()
    # retilt_confidence moved into a record (MoveTuning): at its default it stays out too, and away
    # from it, it enters under its own name.
    retilt = BeliefConfig(move=MoveTuning(retilt_confidence=0.2))
    assert strategy_parameters(retilt)["retilt_confidence"] == 0.2
    assert "retilt_confidence" not in strategy_parameters(BeliefConfig())


def test_belief_has_few_knobs_and_every_constant_enters_the_hash():
    """20 fields: 17 quantities and three records of constants, each constant in the hash by its name."""
    fields = dataclasses.fields(BeliefConfig)
    assert len(fields) <= 20
    records = {f.name for f in fields if isinstance(f.default_factory, type)}
    assert records == set(BeliefConfig.flat_fields) == {"push", "observation", "move"}
    flat = strategy_parameters(BeliefConfig())
    assert not records & set(flat)
    inner = {
        f.name for record in (PushTuning, ObservationTuning, MoveTuning) for f in dataclasses.fields(record)
    }
    assert inner - {"retilt_confidence"} <= set(flat) and len(inner) == 39
    base = SweepConfig(methods=("belief",), strategies={"belief": BeliefConfig()}).experiment_hash()
    for changed in (
        BeliefConfig(push=PushTuning(seat_time=0.2)),
        BeliefConfig(observation=ObservationTuning(miss=0.1)),
        BeliefConfig(move=MoveTuning(lead=0.002)),
    ):
        assert SweepConfig(methods=("belief",), strategies={"belief": changed}).experiment_hash() != base
    with pytest.raises(InvalidParameterError, match="miss"):
        ObservationTuning(miss=1.0)
    assert bound_of(BeliefConfig, "seat_time") is not None and bound_of(BeliefConfig, "seat_time").unit == "s"


@pytest.mark.parametrize(("dr_mm", "theta_deg"), [(8.0, 30.0), (13.0, 65.0), (11.0, 0.0)])
def test_simulated_tilt_line_lies_where_the_polygon_model_predicts(dr_mm, theta_deg, first_observation):
    """The first push (at the corner towards the hole) tilts; MuJoCo's line is the chord within 3 sigma.

    Two L-shaped supports (a diagonal chord) and one strip (the hole's edge as the chord).
    """
    config = BeliefConfig(max_probes=1)
    trial = TrialConfig(method="belief", dr=dr_mm * 1e-3, theta=math.radians(theta_deg), strategy=config,
                        scene=SceneConfig(peg_shape="square", peg_size=SHAPES["square"]))  # fmt: skip
    observation, v = first_observation(trial)
    assert isinstance(observation, PolygonPushObservation) and observation.line is not None
    n_hat, offset, length = support_chord(observation.peg_footprint, observation.hole_footprint, v[None])
    line = observation.line
    sigma_angle = math.hypot(line.angle_std, config.observation.angle_floor, config.yaw_std)
    sigma_offset = math.hypot(
        line.offset_std, config.observation.offset_floor, 0.5 * config.yaw_std * float(length[0])
    )
    angle_error = math.remainder(line.normal_angle - math.atan2(n_hat[0, 1], n_hat[0, 0]), math.tau)
    assert abs(angle_error) < 3.0 * sigma_angle
    assert abs(line.offset - float(offset[0])) < 3.0 * sigma_offset


def test_one_footprint_model_serves_every_shape():
    """The strategy's shape-specific part comes from the footprints: the round peg's model without
    them or with round ones, the polygons' with a square; each answers the same calls."""
    position = np.array([0.6, 0.0, 0.2])
    start = position[:2]
    round_peg, square = footprint("round", (0.020, 0.020)), footprint("square", SHAPES["square"])
    cases = [
        (None, None, RoundFootprint),
        (round_peg, round_peg.grown(CLEARANCE), RoundFootprint),
        (square, square.grown(CLEARANCE), PolygonFootprint),
    ]
    for peg, hole, kind in cases:
        context = SearchContext(position, 0.010, 0.0105, position, PEG_DOWN_RPY, 5.0, PRESS_GAINS, peg, hole)
        model = footprint_model(context, BeliefConfig())
        assert type(model) is kind
        assert model.flush_seat is model.boosts is (kind is RoundFootprint)
        belief = model.prior(start)
        push = model.next_push(belief, start, start, tilted_here=False)
        assert push is not None and np.linalg.norm(push.point_in_world[:2]) == pytest.approx(0.010, rel=0.5)
        observation = model.push_observation(start, push, None, 0.0)
        assert not observation.tilted
        belief.update(observation)
        belief.update(model.move_observation(np.array([start, start + np.array([0.001, 0.0])])))
        assert model.drop_target(belief).shape == (2,) and belief.plausible(
            BeliefConfig().observation.rule_out
        )
        assert not model.retilt(1.0, tilted_here=False)
