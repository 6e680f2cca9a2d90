"""The free-air calibration of tau_ext, before contact, that the FSM makes for every method.

In free air nothing touches the arm, so whatever its tau_ext reading shows there is not contact:
an offset of the reading, a real torque the controller did not command (a link-side torque
sensor's offset, on which the joint-torque loop closes), or the model's error (a wrong mass seen
by the observer as an external torque, and felt by the arm as a gravity compensation that is off).
The two differ in what they do: a real wrench F displaces the arm against its impedance until the
spring holds it, by :math:`K^{-1}F`; an offset of the reading alone moves nothing. The calibration
reads both over the Approach's free-air window (:data:`peg_search.control.fsm.FREE_AIR_HEIGHT`),
then takes the reading's mean off every later reading (the FSM's contact tests and the strategy
see calibrated readings) and cancels the real part of it by a joint feed-forward on every command
(the law, told of the joint torque the arm feels, cancels it at every posture), as a
torque-controlled arm's controller zeroes its torque sensors' offsets in free air before a task. The :class:`~peg_search.control.sensing.Observation`
type stays (q, dq, tau_ext).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from peg_search.control.dynamics import PegKinematics
from peg_search.control.impedance import Command, euler_rate_matrix, rpy_of, wrap_angle
from peg_search.control.sensing import Observation

__all__ = [
    "FREE_AIR_SHARE_TOLERANCE",
    "FREE_AIR_SIGNIFICANCE",
    "FREE_AIR_TICKS",
    "FreeAirCalibration",
    "FreeAirCalibrator",
    "significant_mean",
    "snapped_share",
    "spring_wrench_in_world",
    "tared",
]

#: The calibration reads the last this many ticks of the free-air window (1 s at 50 Hz, after
#: the approach's start-up) [-].
FREE_AIR_TICKS = 50
#: A component of a free-air mean within this many standard errors of zero is taken as zero [-].
FREE_AIR_SIGNIFICANCE = 3.0
#: A share of the reading the springs bear out within this of 1 is taken as 1 (all of it felt),
#: within this of 0 as 0 (none of it) [-] (:meth:`FreeAirCalibrator.result`).
FREE_AIR_SHARE_TOLERANCE = 0.1


def significant_mean(samples: list[np.ndarray]) -> np.ndarray | None:
    """The mean of ``samples``, zero where within a few standard errors of zero; None if empty.

    A component within :data:`FREE_AIR_SIGNIFICANCE` standard errors of zero is noise, not an
    offset.
    """
    if not samples:
        return None
    values = np.array(samples)
    mean = values.mean(axis=0)
    if len(values) > 1:
        error = values.std(axis=0, ddof=1) / np.sqrt(len(values))
        mean[np.abs(mean) <= FREE_AIR_SIGNIFICANCE * error] = 0.0
    return mean


def snapped_share(share: float) -> float:
    """The share of the reading the arm feels, clipped to [0, 1] and snapped to 0 or 1 near them.

    Within :data:`FREE_AIR_SHARE_TOLERANCE` of 1 it is 1, of 0 it is 0; between, as measured.
    """
    share = min(max(float(share), 0.0), 1.0)
    if share >= 1.0 - FREE_AIR_SHARE_TOLERANCE:
        return 1.0
    return 0.0 if share <= FREE_AIR_SHARE_TOLERANCE else share


def spring_wrench_in_world(command: Command, kinematics: PegKinematics) -> np.ndarray:
    """The wrench the impedance law's springs exert at {P} towards ``command``'s pose [N, N m], (6,).

    .. math::

        f = K_t\\,\\mathrm{clip}(x_d - x), \\qquad m = T(\\varphi)^{-T} K_r\\,(\\varphi_d - \\varphi)

    as :class:`~peg_search.control.impedance.ImpedanceController` computes them (the position
    error clipped to ``max_position_error``, the angle error wrapped), in {W}.
    """
    gains = command.gains
    error = command.position_d_in_world - kinematics.position_peg_in_world
    length = float(np.linalg.norm(error))
    if length > gains.max_position_error > 0.0:
        error = error * (gains.max_position_error / length)
    rpy = rpy_of(kinematics.rotation_peg_to_world)
    angle_error = wrap_angle(command.rpy_d - rpy)
    moment = np.linalg.solve(euler_rate_matrix(rpy).T, np.asarray(gains.stiffness_rotation) * angle_error)
    return np.concatenate([np.asarray(gains.stiffness_translation) * error, moment])


def tared(command: Command, wrench_in_world: np.ndarray, rotation_peg_to_world: np.ndarray) -> Command:
    r"""``command`` with a wrench at {P} taken off its feed-forward (the free-air tare).

    With the wrench :math:`(f_0, m_0)` at {P} and the feed-forward (f, m) acting at {a}, offset
    :math:`r_a = R\,{}^P a` from {P}:

    .. math::

        f' = f - f_0, \qquad m' = m - m_0 + r_a \times f_0,

    so that about {P} the arm feels :math:`(f - f_0,\; m + r_a \times f - m_0)`, the commanded wrench
    less the one to take off (tare as a force sensor is zeroed before contact).
    """
    force_0, moment_0 = wrench_in_world[:3], wrench_in_world[3:]
    offset = rotation_peg_to_world @ command.point_ff_in_peg
    wrench = command.wrench_ff_in_world
    wrench_tared = np.concatenate([wrench[:3] - force_0, wrench[3:] - moment_0 + np.cross(offset, force_0)])
    return dataclasses.replace(command, wrench_ff_in_world=wrench_tared)


class FreeAirCalibration(NamedTuple):
    """What the free-air window showed, and how later readings and commands are corrected.

    Attributes:
        tau_offset: The reading's free-air mean, each joint's within three standard errors of zero
            set to zero [N m], (7,): taken off every later tau_ext. Exactly zero with ideal
            sensing (tau_ext is exactly zero in free air), which leaves every trial as it was.
        wrench_read_in_world: The reading's free-air mean as a wrench at {P} [N, N m], (6,), in {W}
            (components within three standard errors of zero set to zero).
        wrench_real_in_world: The part of it that the arm feels [N, N m], (6,): the reading's
            wrench scaled by the share of it the springs bear out (:meth:`FreeAirCalibrator.result`).
            Zero where the reading is.
        tau_real: The joint torque the arm feels [N m], (7,): ``tau_offset`` scaled by the same
            share; cancelled on every later command by the joint feed-forward
            :math:`\\tau_{ff} = -\\hat\\tau_{real}` (:meth:`compensated`). A Cartesian feed-forward
            would cancel only its part :math:`J^T \\hat F_{real}` at the free-air posture: the
            wrench a constant joint torque makes at {P} changes with the posture, and its part in
            the null space of J is no wrench at all (a 1.5 N m offset left 0.05 N m about {P} once the
            posture had moved: about 3 deg of tilt at the tilt search's 1 N m/rad, ten times
            its threshold).
    """

    tau_offset: np.ndarray
    wrench_read_in_world: np.ndarray
    wrench_real_in_world: np.ndarray
    tau_real: np.ndarray

    @property
    def active(self) -> bool:
        """Whether the reading showed anything in free air (else nothing is corrected)."""
        return bool(np.any(self.tau_offset != 0.0))

    @property
    def wrench_offset_in_world(self) -> np.ndarray:
        """The reading's offset alone, the part that moved nothing [N, N m], (6,)."""
        return self.wrench_read_in_world - self.wrench_real_in_world

    def calibrated(self, observation: Observation) -> Observation:
        """``observation`` with the free-air offset taken off its tau_ext (read-only arrays)."""
        tau_ext = observation.tau_ext - self.tau_offset
        tau_ext.setflags(write=False)
        return observation._replace(tau_ext=tau_ext)

    def compensated(self, command: Command) -> Command:
        """``command`` with the real free-air joint torque cancelled by its joint feed-forward.

        .. math:: \\tau_{ff}' = \\tau_{ff} - \\hat\\tau_{real}
        """
        torque_ff = -self.tau_real if command.torque_ff is None else command.torque_ff - self.tau_real
        return dataclasses.replace(command, torque_ff=torque_ff)


class FreeAirCalibrator:
    """Collects the free-air window's samples, one per FSM tick, and makes the calibration.

    The real wrench is read from the springs (Hogan's impedance: at rest, or at the constant
    descent speed that the set point's twist feeds forward, the spring balances whatever else
    acts, :math:`F = -K (x_d - x)`): over one tick the set point is held while {P} moves at
    :math:`v_d`, so the spring's mean over the tick is its value at the tick less
    :math:`K v_d \\Delta t / 2`. The translational spring is clipped
    (``max_position_error``: at most 10 N at the default gains), and what a larger force asks
    beyond it the translational damper bears, the arm lagging the set point at a steady speed
    :math:`v - v_d`; so its force enters the balance too (the rotational spring is not clipped,
    and its damper, which the law caps under a delay, bears nothing at a steady descent):

    .. math::

        \\hat F_{s} = -\\frac{1}{n}\\sum_k \\left[ F_{spring,k} - K v_d \\frac{\\Delta t}{2}
            + D_t (v_d - v_k) \\right],
        \\qquad \\hat\\tau_{off} = \\frac{1}{n}\\sum_k \\tau_{ext,k},
        \\qquad s = \\sigma\\!\\left(\\frac{\\hat F_s \\cdot \\hat F_{read}}
            {\\hat F_{read} \\cdot \\hat F_{read}}\\right),
        \\qquad \\hat F_{real} = s\\,\\hat F_{read}, \\quad \\hat\\tau_{real} = s\\,\\hat\\tau_{off}

    The springs say whether, and how much of, the read wrench :math:`\\hat F_{read}` the arm
    feels (the least-squares share s of it they bear out, force and moment components alike); the
    joint torque felt is the reading's joint-space mean scaled by the same share (the springs see
    only its Cartesian part; its null-space part, which the slow posture spring holds, is taken
    to be felt as much). Its size and direction come from the reading, which the springs would misstate: the joints'
    static friction holds the arm short of the spring's balance, and a delayed reading lags the
    set point (under the realistic preset the springs read 17 % more than the reading's 1.3 N,
    and the search misjudged its pushes).

    :math:`\\sigma` clips the least-squares share to [0, 1] and snaps it to 1 within
    :data:`FREE_AIR_SHARE_TOLERANCE` of 1 and to 0 within it of 0 (:func:`snapped_share`). The
    springs' balance misstates a share of 1 by a little (0.1 % at a 3 N m offset in the ideal
    world, the clipped spring's lag and the posture still settling; 1.3 % under the realistic
    preset), while the tilt search, pushing with 1 N m/rad about the tool's x and y, reads a tilt
    from 0.005 N m about {P}: 0.06 % of a 3 N m offset's moment there. The worlds modelled feel an
    offset wholly (a link-side sensor's, on which the torque loop closes; a wrong model's gravity,
    which the law's gravity term gets wrong as the observer does) or not at all (the reading's
    alone); a share between is kept as measured.

    Reference: N. Hogan, "Impedance control: an approach to manipulation", ASME J. Dyn. Syst.
    Meas. Control 107, 1985 (the spring's balance). Zeroing a force or torque sensor's offset in
    free air before a task is common practice (the tare of an F/T sensor; KUKA's iiwa asks for the
    tool's load data so that its external-torque estimate reads zero in free air); the split by
    the displacement is this project's.

    Args:
        ticks: How many of the last samples the calibration reads [-].
    """

    def __init__(self, ticks: int = FREE_AIR_TICKS) -> None:
        self.ticks = ticks
        self.times: list[float] = []
        self.tau_ext: list[np.ndarray] = []
        self.wrenches_read: list[np.ndarray] = []
        self._springs: list[np.ndarray] = []

    def add(
        self,
        observation: Observation,
        wrench_read_in_world: np.ndarray,
        command: Command,
        kinematics: PegKinematics,
    ) -> None:
        """One free-air tick: the reading, its wrench at {P}, and the set point it is held to."""
        twist = command.twist_d_in_world
        gains = command.gains
        spring = spring_wrench_in_world(command, kinematics)
        # the translational damper carries what the clipped spring cannot (its force is at most
        # K times max_position_error): balanced at a steady lag behind the set point
        damper = np.asarray(gains.damping_translation) * (twist[:3] - kinematics.twist_peg_in_world[:3])
        spring[:3] += damper
        drift = np.concatenate([np.asarray(gains.stiffness_translation) * twist[:3], np.zeros(3)])
        self.times.append(observation.time)
        self.tau_ext.append(observation.tau_ext)
        self.wrenches_read.append(wrench_read_in_world)
        self._springs.append(np.concatenate([spring, drift]))

    def result(self) -> FreeAirCalibration | None:
        """The calibration from the last :attr:`ticks` samples; None without any."""
        n = self.ticks
        tau_offset = significant_mean(self.tau_ext[-n:])
        wrench_read = significant_mean(self.wrenches_read[-n:])
        if tau_offset is None or wrench_read is None:
            return None
        share = 0.0
        read_squared = float(wrench_read @ wrench_read)
        if np.any(tau_offset != 0.0) and len(self.times) > 1 and read_squared > 0.0:
            step = float(np.mean(np.diff(self.times[-n:])))
            samples = [s[:6] - 0.5 * step * s[6:] for s in self._springs[-n:]]
            spring = significant_mean(samples)
            if spring is not None:
                share = snapped_share(-spring @ wrench_read / read_squared)
        return FreeAirCalibration(tau_offset, wrench_read, share * wrench_read, share * tau_offset)
