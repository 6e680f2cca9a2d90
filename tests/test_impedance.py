"""The impedance law: its Euler-rate map, its free-space behaviour, and its input checks."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from peg_search.errors import InvalidParameterError
from peg_search.impedance import PEG_DOWN_RPY, Command, ImpedanceGains, euler_rate_matrix, rpy_of, wrap_angle
from peg_search.rig import Rig


def test_euler_rate_matrix_by_finite_differences():
    rng = np.random.default_rng(11)
    for _ in range(10):
        rpy = rng.uniform([-3, -1.2, -3], [3, 1.2, 3])
        rate = rng.normal(size=3)
        dt = 1e-7
        r0 = pin.rpy.rpyToMatrix(*rpy)
        r1 = pin.rpy.rpyToMatrix(*(rpy + dt * rate))
        omega = pin.log3(r1 @ r0.T) / dt  # world-frame angular velocity
        np.testing.assert_allclose(euler_rate_matrix(rpy) @ rate, omega, atol=1e-5)


def test_wrap_and_rpy_round_trip():
    assert wrap_angle(np.array([math.pi + 0.1]))[0] == pytest.approx(-math.pi + 0.1)
    rpy = np.array([0.3, -0.2, 2.0])
    np.testing.assert_allclose(rpy_of(pin.rpy.rpyToMatrix(*rpy)), rpy, atol=1e-12)


def test_free_space_step_settles_without_overshoot():
    """A 5 cm step of x_d: within 0.5 mm after 2 s, overshoot < 20 %, orientation within 0.1 deg."""
    rig = Rig.build()
    start = np.array([0.55, 0.05, 0.30])
    rig.start_above(start, height=0.0)
    goal = start + np.array([0.05, 0.0, 0.0])
    command = Command(goal, PEG_DOWN_RPY)
    sim = rig.sim
    law = lambda obs: rig.controller.torque(obs.q, obs.dq, command)  # noqa: E731
    along, tilt = [], []
    _, r0 = sim.peg_pose()
    for _ in range(2000):
        sim.step(law)
        p, r = sim.peg_pose()
        along.append((p - start)[0])
        tilt.append(np.degrees(np.linalg.norm(pin.log3(r @ r0.T))))
    sim.check()
    p, _ = sim.peg_pose()
    assert np.linalg.norm(p - goal) < 0.5e-3
    overshoot = (max(along) - 0.05) / 0.05
    assert overshoot < 0.20
    assert max(tilt) < 0.1


def test_gains_and_commands_are_validated_and_frozen():
    with pytest.raises(InvalidParameterError, match="stiffness_translation"):
        ImpedanceGains(stiffness_translation=(1.0, -1.0, 1.0))
    with pytest.raises(InvalidParameterError, match="position_d_in_world"):
        Command(np.array([0.0, np.nan, 0.0]), PEG_DOWN_RPY)
    command = Command(np.zeros(3), PEG_DOWN_RPY)
    with pytest.raises(ValueError, match="read-only"):
        command.position_d_in_world[0] = 1.0


def test_torque_is_saturated_at_the_joint_limits():
    rig = Rig.build()
    rig.start_above(np.array([0.6, 0.0, 0.25]), height=0.0)
    absurd = ImpedanceGains(stiffness_translation=(1e9, 1e9, 1e9), max_position_error=1.0)
    command = Command(np.array([0.9, 0.3, 0.6]), PEG_DOWN_RPY, absurd)
    obs = rig.sim.observe()
    tau = rig.controller.torque(obs.q, obs.dq, command)
    assert np.all(np.abs(tau) <= rig.sim.torque_limit)
    assert np.sum(np.isclose(np.abs(tau), rig.sim.torque_limit)) >= 3
