"""The free-air calibration every method shares, and where a tau_ext offset acts (issue 26, item 2):
a reading-only and a both-paths offset are each calibrated away, told apart by whether they move
the arm, and the calibration is exactly nothing in the ideal world."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from peg_search.cli import main
from peg_search.cli.flags import trial_config
from peg_search.control import calibration
from peg_search.control.sensing import SensingConditions
from peg_search.errors import InvalidParameterError
from peg_search.experiment.conditions import PRESETS, Conditions
from peg_search.experiment.trial import TrialConfig, TrialRunner

#: (method, dr [m], theta [deg]) of a quick trial each.
BELIEF = ("belief", 0.012, 40.0)
TILT = ("tilt", 0.0066, -137.0)
#: The offset of the tests [N m].
BIAS = 1.5
#: Displacements (dr [m], theta [deg]) the tilt search lost at 1.5 N m on both paths while the
#: calibration took the felt offset off as a Cartesian wrench at the free-air posture (overshoots,
#: direction errors 41-169 deg; 33/120 on the study's subgrid), and finds with it cancelled in
#: joint space.
TILT_LOST_TO_A_CARTESIAN_TARE = ((0.010, 45.0), (0.00667, -180.0), (0.015, 90.0))


def _bias(path: str, case: tuple[str, float, float]) -> float:
    return BIAS


def _run(method: str, dr: float, theta_deg: float, sensing: SensingConditions, time_limit: float = 30.0):
    config = TrialConfig(
        method=method,
        dr=dr,
        theta=math.radians(theta_deg),
        time_limit=time_limit,
        conditions=Conditions(sensing=sensing),
    )
    runner = TrialRunner(config)
    while not runner.tick():
        pass
    return runner, runner.result()


def _calibration_disabled(monkeypatch) -> None:
    """Fault injection: the calibration is made but never applied (as before it existed)."""
    monkeypatch.setattr(calibration.FreeAirCalibration, "active", property(lambda self: False))


def test_the_calibration_is_exactly_zero_in_the_ideal_world():
    runner, _ = _run(*TILT, SensingConditions(), time_limit=2.5)  # past the free-air window
    made = runner.fsm.calibration
    assert made is not None and not made.active
    assert np.array_equal(made.tau_offset, np.zeros(7))
    assert np.array_equal(made.wrench_read_in_world, np.zeros(6))
    assert np.array_equal(made.wrench_real_in_world, np.zeros(6))


@pytest.mark.parametrize("path", ["both", "reading"])
def test_the_calibration_tells_an_offset_that_moves_the_arm_from_one_that_does_not(path):
    """Both paths read the same offset; only on both does the arm feel it, and the displacement
    against the impedance gives it back as a real wrench (within 0.2 N, 0.1 N m)."""
    runner, _ = _run(*TILT, SensingConditions(tau_bias=BIAS, tau_bias_path=path), time_limit=2.5)
    made = runner.fsm.calibration
    assert made is not None and made.active
    signs = SensingConditions().bias_signs(0)
    np.testing.assert_allclose(made.tau_offset, BIAS * signs, atol=1e-9)
    read, real = made.wrench_read_in_world, made.wrench_real_in_world
    assert np.linalg.norm(read[:3]) > 3.0  # the offset seen as several newtons at {P}
    expected = read if path == "both" else np.zeros(6)
    np.testing.assert_allclose(real[:3], expected[:3], atol=0.2)
    np.testing.assert_allclose(real[3:], expected[3:], atol=0.1)
    # the joint torque felt, cancelled by the joint feed-forward: the whole offset on both paths
    # (the springs' share snapped to 1), none on the reading alone
    felt = BIAS * signs if path == "both" else np.zeros(7)
    np.testing.assert_allclose(made.tau_real, felt, atol=1e-9)


def test_the_share_is_clipped_and_snapped_to_none_or_all_near_them():
    tolerance = calibration.FREE_AIR_SHARE_TOLERANCE
    for measured, share in (
        (-0.3, 0.0),
        (0.5 * tolerance, 0.0),
        (0.5, 0.5),
        (1.0 - 0.5 * tolerance, 1.0),
        (1.2, 1.0),
    ):
        assert calibration.snapped_share(measured) == share, measured


def test_the_calibration_cancels_the_felt_torque_in_joint_space():
    """Every command after the calibration carries the joint feed-forward -tau_real, added to one
    the command already had; its Cartesian feed-forward is left as the strategy set it."""
    runner, _ = _run(*TILT, SensingConditions(tau_bias=BIAS), time_limit=2.5)
    made = runner.fsm.calibration
    assert made is not None and made.active
    command = runner.fsm.update(runner.sim.observe())
    np.testing.assert_array_equal(command.torque_ff, -made.tau_real)
    assert not np.any(command.wrench_ff_in_world)  # the descent's, untouched
    base = np.arange(7.0)
    with_ff = made.compensated(dataclasses.replace(command, torque_ff=base))
    np.testing.assert_array_equal(with_ff.torque_ff, base - made.tau_real)


@pytest.mark.parametrize(("dr", "theta_deg"), TILT_LOST_TO_A_CARTESIAN_TARE)
def test_the_tilt_search_holds_at_1_5_nm_on_both_paths(dr, theta_deg):
    """The tilt search at the rotational stiffness of 1 N m/rad reads a tilt from 0.005 N m
    about {P}: a Cartesian tare frozen at the free-air posture left 0.05 N m of the offset once
    the posture moved, and these trials overshot along a wrong direction."""
    _, result = _run("tilt", dr, theta_deg, SensingConditions(tau_bias=BIAS, tau_bias_path="both"))
    assert result.outcome == "success", result.reason
    assert result.metrics.direction_error_deg < 5.0


@pytest.mark.parametrize(
    ("path", "case"),
    [("reading", BELIEF), ("both", TILT), ("both", BELIEF), ("reading", TILT)],
    ids=["reading-belief", "both-tilt", "both-belief", "reading-tilt"],
)
def test_an_offset_on_either_path_is_calibrated_away(path, case):
    _, result = _run(*case, SensingConditions(tau_bias=_bias(path, case), tau_bias_path=path))
    assert result.outcome == "success", result.reason


@pytest.mark.parametrize(
    ("path", "case"), [("reading", BELIEF), ("both", TILT)], ids=["reading-belief", "both-tilt"]
)
def test_without_the_calibration_those_offsets_break_the_search(path, case, monkeypatch):
    """The same trials with the calibration's corrections switched off fail: the test can fail.
    (Belief's own tare then takes a reading-only offset off its commands, a wrench nothing
    cancels; the tilt search's pushes are thrown by a real wrench nobody took off.)"""
    _calibration_disabled(monkeypatch)
    _, result = _run(*case, SensingConditions(tau_bias=_bias(path, case), tau_bias_path=path))
    assert result.outcome != "success", result.reason


def test_the_path_is_a_checked_field_left_out_of_stored_parameters_without_an_offset():
    with pytest.raises(InvalidParameterError) as info:
        SensingConditions(tau_bias_path="sideways")
    assert info.value.name == "tau_bias_path"
    assert Conditions(sensing=SensingConditions(tau_bias_path="reading")).ideal
    stored = Conditions(sensing=SensingConditions(tau_bias=0.5)).to_dict()
    assert stored["sensing"]["tau_bias_path"] == "both"
    # an offset stored before the field acted on the reading alone, and reads back so
    del stored["sensing"]["tau_bias_path"]
    assert Conditions.from_dict(stored).sensing.tau_bias_path == "reading"
    realistic = PRESETS["realistic"].conditions.sensing
    assert realistic.tau_bias > 0.0 and realistic.tau_bias_path == "both"


def test_the_flag_sets_the_path_and_is_refused_without_an_offset(capsys):
    config = trial_config(condition_options={"--tau-bias": 1.0, "--tau-bias-path": "reading"})
    assert config.conditions.sensing.tau_bias_path == "reading"
    assert trial_config(condition_options={"--tau-bias": 1.0}).conditions.sensing.tau_bias_path == "both"
    for args, needle in (
        (["--tau-bias", "1", "--tau-bias-path", "sideways"], "one of both, reading"),
        (["--tau-bias-path", "reading"], "--tau-bias > 0"),
    ):
        assert main(["trial", *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ") and "--tau-bias-path" in err[0], err
        assert needle in err[0], err[0]
