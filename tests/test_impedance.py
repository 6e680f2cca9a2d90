"""The impedance law: its Euler-rate map, its free-space behaviour, and its input checks."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from peg_search.control.impedance import (
    PEG_DOWN_RPY,
    Command,
    ImpedanceGains,
    euler_rate_matrix,
    rpy_of,
    wrap_angle,
)
from peg_search.errors import InvalidParameterError
from peg_search.experiment.rig import Rig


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
    rig.controller.set_command(command)
    law = rig.controller.write_torque
    along, tilt = [], []
    _, r0 = sim.peg_pose()
    for _ in range(2000):
        sim.advance(law)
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


def _reference_torque(controller, q, dq, command):
    """The law exactly as the docstring writes it, with plain linear algebra."""
    from peg_search.control.dynamics import skew

    kin = controller.dynamics.peg_kinematics(q, dq)
    g = command.gains
    r = kin.rotation_peg_to_world
    rpy = rpy_of(r)
    e = command.position_d_in_world - kin.position_peg_in_world
    if np.linalg.norm(e) > g.max_position_error:
        e = e * g.max_position_error / np.linalg.norm(e)
    e_rpy = wrap_angle(command.rpy_d - rpy)
    a_inv_t = np.linalg.inv(euler_rate_matrix(rpy)).T
    v_err = command.twist_d_in_world - kin.twist_peg_in_world
    d_rot = r @ np.diag(g.damping_rotation_in_tool) @ r.T
    wrench = np.concatenate(
        [np.diag(g.stiffness_translation) @ e + np.diag(g.damping_translation) @ v_err[:3],
         a_inv_t @ np.diag(g.stiffness_rotation) @ e_rpy + d_rot @ v_err[3:]]
    )  # fmt: skip
    j = kin.jacobian_peg_in_world
    offset = r @ command.point_ff_in_peg
    j_a = j.copy()
    j_a[:3] -= skew(offset) @ j[3:]
    q0 = controller.q_null if command.q_null is None else command.q_null
    null = np.eye(7) - np.linalg.pinv(j) @ j
    tau = (
        controller.dynamics.nonlinear_torque(q, dq)
        + j_a.T @ command.wrench_ff_in_world
        + j.T @ wrench
        + null @ (g.null_stiffness * (q0 - q) - g.null_damping * dq)
    )
    if command.torque_ff is not None:
        tau = tau + command.torque_ff
    return np.clip(tau, -controller.torque_limit, controller.torque_limit)


def test_fast_law_equals_the_equation_at_random_states():
    rig = Rig.build()
    rng = np.random.default_rng(5)
    q_home = np.array(rig.scene.robot.q_home)
    for k in range(30):
        q = q_home + rng.normal(0, 0.3, 7)
        dq = rng.normal(0, 0.5, 7)
        gains = ImpedanceGains(
            stiffness_translation=tuple(rng.uniform(0, 3000, 3)),
            stiffness_rotation=tuple(rng.uniform(0, 1000, 3)),
            damping_translation=tuple(rng.uniform(0, 200, 3)),
            damping_rotation_in_tool=tuple(rng.uniform(0, 30, 3)),
            null_stiffness=float(rng.uniform(0, 10)),
            max_position_error=float(rng.uniform(0.001, 0.1)),
        )
        command = Command(
            rng.normal([0.6, 0, 0.25], 0.02),
            PEG_DOWN_RPY + rng.normal(0, 0.1, 3),
            gains,
            twist_d_in_world=rng.normal(0, 0.05, 6),
            wrench_ff_in_world=rng.normal(0, 5, 6),
            point_ff_in_peg=rng.normal(0, 0.01, 3),
            torque_ff=rng.normal(0, 2, 7) if k % 2 else None,  # the joint feed-forward, or none
        )
        fast = rig.controller.torque(q, dq, command)
        np.testing.assert_allclose(
            fast, _reference_torque(rig.controller, q, dq, command), atol=1e-9, rtol=1e-9
        )
