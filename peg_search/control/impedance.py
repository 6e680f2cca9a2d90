"""The 1 kHz Cartesian impedance law of the paper (Sec. V), with Pinocchio's dynamics terms.

The 50 Hz supervisor sets a frozen :class:`Command`; :class:`ImpedanceController` turns it into
joint torques every 1 ms from the robot's proprioception (q, dq) alone.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from peg_search.control._kernel import N_PARAMS, N_WORK, law_kernel, pack_gains, pack_params
from peg_search.control.dynamics import Dynamics
from peg_search.control.predictor import REST_FILTER_TIME, DelayPredictor
from peg_search.errors import InvalidParameterError
from peg_search.frames import PEG_DOWN_ROTATION
from peg_search.validation import bounded, validate

__all__ = [
    "LATENCY_DAMPING_MARGIN",
    "PEG_DOWN_RPY",
    "Command",
    "ImpedanceController",
    "ImpedanceGains",
    "euler_rate_matrix",
    "latency_damping_caps",
    "rotation_of",
    "rpy_of",
    "wrap_angle",
]

Vec3 = tuple[float, float, float]


def _frozen_arrays(owner: object, shapes: tuple[tuple[str, tuple[int, ...]], ...]) -> None:
    """Replace the named fields of a frozen dataclass by read-only float copies of their shapes.

    One finiteness check covers all of them (this runs at the FSM's 50 Hz); only when it fails are
    the fields checked one by one to name the bad one.
    """
    arrays = []
    for name, shape in shapes:
        value = getattr(owner, name)
        array = np.array(value, float)
        if array.shape != shape:
            raise InvalidParameterError(name, value, f"finite numbers of shape {shape}")
        array.setflags(write=False)
        object.__setattr__(owner, name, array)
        arrays.append(array)
    if not np.isfinite(np.concatenate(arrays)).all():
        name = next(n for (n, _), a in zip(shapes, arrays, strict=True) if not np.isfinite(a).all())
        raise InvalidParameterError(name, getattr(owner, name), "finite numbers")


@dataclass(frozen=True)
class ImpedanceGains:
    """Diagonal impedance gains; the FSM picks a set per state.

    Attributes:
        stiffness_translation: K_p for the position of {P}, along {W}'s axes [N/m].
        stiffness_rotation: K_p for the roll-pitch-yaw angles of {P} in {W} [N m/rad].
        damping_translation: K_d for the linear velocity of {P}, along {W}'s axes [N s/m].
        damping_rotation_in_tool: K_d for the angular velocity of {P}, about {P}'s own axes
            [N m s/rad] (per tool axis: about the peg axis the arm has little inertia,
            docs/model.md, damping about the peg axis).
        null_stiffness: K_p^null, posture stiffness of every joint [N m/rad].
        null_damping: K_d^null, posture damping of every joint [N m s/rad].
        max_position_error: The position error x_d - x_p is clipped to this length before the
            spring acts, so a large step of x_d moves the peg at a bounded force [m].
    """

    stiffness_translation: Vec3 = bounded((2000.0, 2000.0, 2000.0), unit="N/m", low=0.0, size=3)
    stiffness_rotation: Vec3 = bounded((1000.0, 1000.0, 1000.0), unit="N m/rad", low=0.0, size=3)
    damping_translation: Vec3 = bounded((120.0, 120.0, 120.0), unit="N s/m", low=0.0, size=3)
    damping_rotation_in_tool: Vec3 = bounded((30.0, 30.0, 4.0), unit="N m s/rad", low=0.0, size=3)
    null_stiffness: float = bounded(5.0, unit="N m/rad", low=0.0)
    null_damping: float = bounded(1.0, unit="N m s/rad", low=0.0)
    max_position_error: float = bounded(0.005, unit="m", low=0.0)

    def __post_init__(self) -> None:
        validate(self)

    def rotation_towards(self, other: ImpedanceGains, progress: float) -> ImpedanceGains:
        r"""These gains with the rotational stiffness and damping moved towards ``other``'s.

        Geometric where both ends are positive (1 to 1000 N m/rad evenly in the logarithm, so that
        a tilted peg is not slammed back flat), linear otherwise; every other gain is this set's.

        .. math:: k(s) = k_0 \, (k_1 / k_0)^{s}, \quad s \in [0, 1]

        Args:
            other: The gains at ``progress`` 1.
            progress: s, clipped to [0, 1] [-].
        """
        s = min(max(progress, 0.0), 1.0)

        def blend(a: float, b: float) -> float:
            return a * (b / a) ** s if a > 0.0 and b > 0.0 else a + s * (b - a)

        def blend3(a: Vec3, b: Vec3) -> Vec3:
            return (blend(a[0], b[0]), blend(a[1], b[1]), blend(a[2], b[2]))

        return dataclasses.replace(
            self,
            stiffness_rotation=blend3(self.stiffness_rotation, other.stiffness_rotation),
            damping_rotation_in_tool=blend3(self.damping_rotation_in_tool, other.damping_rotation_in_tool),
        )


@dataclass(frozen=True)
class Command:
    """What the 50 Hz supervisor asks of the 1 kHz law; held until the next one.

    Attributes:
        position_d_in_world: x_d, desired origin of {P} in {W} [m].
        rpy_d: Desired orientation of {P} in {W} as roll-pitch-yaw (R = Rz Ry Rx) [rad].
        gains: K_p, K_d and the null-space gains.
        twist_d_in_world: v_d, desired (v [m/s], omega [rad/s]) of {P} in {W}.
        wrench_ff_in_world: F, feed-forward wrench (force [N], moment [N m]) in {W}, applied at {a}.
        point_ff_in_peg: Origin of {a} in {P} [m] (a point on the rim for the tilt primitives).
        q_null: q_0, the posture the null-space term pulls to [rad]; None keeps the law's default.
        torque_ff: tau_ff, a joint torque added to the law's before saturation [N m], shape (7,);
            None adds none. The free-air calibration sets it to cancel a constant joint torque the
            arm feels (:meth:`~peg_search.control.calibration.FreeAirCalibration.compensated`).
    """

    position_d_in_world: np.ndarray
    rpy_d: np.ndarray
    gains: ImpedanceGains = field(default_factory=ImpedanceGains)
    twist_d_in_world: np.ndarray = field(default_factory=lambda: np.zeros(6))
    wrench_ff_in_world: np.ndarray = field(default_factory=lambda: np.zeros(6))
    point_ff_in_peg: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q_null: np.ndarray | None = None
    torque_ff: np.ndarray | None = None

    def __post_init__(self) -> None:
        shapes: tuple[tuple[str, tuple[int, ...]], ...] = _COMMAND_SHAPES
        if self.q_null is not None:
            shapes = (*shapes, ("q_null", (7,)))
        if self.torque_ff is not None:
            shapes = (*shapes, ("torque_ff", (7,)))
        _frozen_arrays(self, shapes)


_COMMAND_SHAPES = (
    ("position_d_in_world", (3,)),
    ("rpy_d", (3,)),
    ("twist_d_in_world", (6,)),
    ("wrench_ff_in_world", (6,)),
    ("point_ff_in_peg", (3,)),
)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi) [rad]."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def rpy_of(rotation: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix [rad]."""
    return np.asarray(pin.rpy.matrixToRpy(rotation))


def rotation_of(rpy: np.ndarray) -> np.ndarray:
    """The rotation matrix of roll-pitch-yaw angles (R = Rz(yaw) Ry(pitch) Rx(roll)) [-], (3, 3)."""
    return np.asarray(pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float)))


def euler_rate_matrix(rpy: np.ndarray) -> np.ndarray:
    """T(phi): maps roll-pitch-yaw rates to the angular velocity in {W}, omega = T(phi) dphi/dt.

    .. math::

        T(\\varphi) = \\begin{bmatrix}
            c_\\psi c_\\theta & -s_\\psi & 0 \\\\
            s_\\psi c_\\theta & c_\\psi & 0 \\\\
            -s_\\theta & 0 & 1 \\end{bmatrix},
        \\qquad \\varphi = (\\phi, \\theta, \\psi)
    """
    _, pitch, yaw = rpy
    cp, sp, cy, sy = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])


#: The joint feed-forward of a command that sets none [N m].
_NO_TORQUE_FF = np.zeros(7)
_NO_TORQUE_FF.setflags(write=False)

#: The law's step: it runs at 1 kHz [s].
_STEP = 1e-3

#: Roll-pitch-yaw of the peg pointing straight down [rad].
PEG_DOWN_RPY = rpy_of(PEG_DOWN_ROTATION)
PEG_DOWN_RPY.setflags(write=False)


#: Fraction of the delayed damper's stability bound pi/2 that :func:`latency_damping_caps` allows
#: (0.5: a gain margin of about 3) [-].
LATENCY_DAMPING_MARGIN = 0.5


def latency_damping_caps(dynamics: Dynamics, q: np.ndarray, latency: float) -> tuple[np.ndarray, np.ndarray]:
    r"""The largest damping along each axis of the law that a loop ``latency`` old keeps stable.

    A damper alone on an inertia m, acting on a reading T old, :math:`m \ddot x = -K_d \dot x(t - T)`,
    rings and then grows once :math:`K_d T / m \geq \pi/2`, at the frequency
    :math:`\pi / (2T)`. Each axis i of the law (translation along {W}'s axes, rotation about
    {P}'s) is capped at a fraction :data:`LATENCY_DAMPING_MARGIN` of that bound, with m_i the
    inertia that axis moves while every other is free, and T the latency plus half a 1 ms step
    (the torque is held over the step):

    .. math::

        K_{d,i} \leq \beta \, \frac{m_i}{T}, \qquad
        m_i = \frac{1}{\left(J M^{-1}(q) J^T\right)_{ii}}, \qquad
        T = \text{latency} + \Delta t / 2

    with J the Jacobian of {P} (rotation rows about {P}'s axes) and M the controller's mass
    matrix at q. The iiwa's light wrist (m about 0.03 kg m^2 about the tool's x and y) is where
    the default 30 N m s/rad rang: at 167 Hz, 0.7 mm peak to peak at {P}, under 1 ms
    (``docs/conditions.md``, sensor delay).

    Args:
        dynamics: The controller's model.
        q: The posture [rad].
        latency: Age of the readings [s], > 0.

    Returns:
        (translation caps along {W}'s axes [N s/m], rotation caps about {P}'s axes [N m s/rad]).
    """
    jacobian = dynamics.peg_jacobian(q)
    _, rotation = dynamics.peg_pose(q)
    jacobian[3:] = rotation.T @ jacobian[3:]
    mobility = np.diag(jacobian @ np.linalg.solve(dynamics.mass_matrix(q), jacobian.T))
    period = latency + 0.5 * _STEP
    caps = LATENCY_DAMPING_MARGIN * (1.0 / mobility) / period
    return caps[:3], caps[3:]


class ImpedanceController:
    """The paper's Cartesian impedance law at {P} (Wang et al., Sec. V, the equation for tau_cmd).

    .. math::

        \\tau = g(q) + C(q,\\dot q)\\dot q + J_a^T(q) F
            + J_P^T(q)\\left[A^{-T}(\\varphi) K_p (x_d - x_p) + K_d (v_d - v_p)\\right]
            + (I - J_P^\\dagger J_P)\\left[K_p^{null}(q_0 - q) - K_d^{null}\\dot q\\right]
            + \\tau_{ff}

    with :math:`x_p = ({}^W p^P, \\varphi_p)`, :math:`\\varphi` the roll-pitch-yaw angles of {P} in
    {W}, :math:`A(\\varphi) = \\mathrm{diag}(I, T(\\varphi))` (:func:`euler_rate_matrix`), the angle
    error wrapped to [-pi, pi), :math:`v_p = J_P \\dot q` in {W}, and :math:`J_a` the Jacobian of the
    point {a} where the feed-forward wrench F acts. The paper prints the damping term as
    :math:`-K_d(v_d - v_p)`; the sign that damps is :math:`+K_d(v_d - v_p)`, used here. The
    rotational damping is diagonal in the tool frame {P}: :math:`K_{d,\\omega} = R\\,D\\,R^T`. The
    torque is saturated at the joint limits. The position error is clipped to
    ``max_position_error`` (a saturated spring, as in common iiwa and Franka impedance
    controllers), so a large step of x_d does not slam the arm; errors in contact are far smaller. :math:`J_P^\\dagger = J_P^T (J_P J_P^T)^{-1}`.

    The joint feed-forward :math:`\\tau_{ff}` (the command's ``torque_ff``, zero unless set; not in
    the paper) cancels a constant joint torque :math:`\\hat\\tau_d` that the free-air calibration
    found the arm to feel, :math:`\\tau_{ff} = -\\hat\\tau_d`, in joint space as the gravity term
    cancels g(q), so that it is cancelled at every posture (a Cartesian feed-forward
    :math:`J^T F` cancels it only where :math:`F = J^{\\dagger T}\\hat\\tau_d` was computed, and
    leaves its null-space part): a known joint torque disturbance compensated by feed-forward, as
    the Cartesian impedance law of torque-controlled arms compensates gravity (C. Ott, "Cartesian
    Impedance Control of Redundant and Flexible-Joint Robots", Springer STAR 49, 2008).

    With a known loop latency (``latency`` > 0) every damping gain is capped by
    :func:`latency_damping_caps` at the posture q_0, so that the delayed loop does not ring, and
    (``predict``) the law acts on the present state as a predictor on the controller's own model
    carries it forward from the reading over the d = latency / 1 ms steps, with the torques the law
    wrote since (:class:`~peg_search.control.predictor.DelayPredictor`: the state predictor of
    finite spectrum assignment, Manitius & Olbrot, IEEE T-AC 24(4), 1979, the discrete,
    nonlinear form of Smith's predictor, with the torques it does not command from a disturbance
    observer):

    .. math::

        \\tau_k = \\tau\\left(\\hat q_k, \\hat{\\dot q}_k\\right), \\qquad
        \\begin{bmatrix} \\hat q_k \\\\ \\hat{\\dot q}_k \\end{bmatrix}
        = \\Phi_d\\left(\\tilde q_k, \\dot{\\tilde q}_k;\\ \\tau_{k-d}, \\dots, \\tau_{k-1}\\right)

    with :math:`(\\tilde q_k, \\dot{\\tilde q}_k)` the reading, the state of step k - d, and
    :math:`\\Phi_d` d semi-implicit Euler steps of :math:`M(\\tilde q)\\ddot q = \\tau + \\hat w`.
    Without a latency the law is the equation above, evaluated as it always was.

    Args:
        dynamics: Pinocchio terms of the arm.
        torque_limit: Symmetric joint torque limits [N m], shape (7,).
        q_null: Default posture q_0 [rad], shape (7,).
        latency: Age of the readings the law acts on, which the controller knows [s]; 0: none.
        predict: Under a latency, act on the predicted present state; False: on the readings.
    """

    def __init__(
        self,
        dynamics: Dynamics,
        torque_limit: np.ndarray,
        q_null: np.ndarray,
        latency: float = 0.0,
        predict: bool = True,
    ) -> None:
        self.dynamics = dynamics
        self.torque_limit = np.asarray(torque_limit, dtype=float).copy()
        self.latency = float(latency)
        self._caps: tuple[np.ndarray, np.ndarray] | None = None
        steps = round(self.latency / _STEP)
        self._predictor = (
            DelayPredictor(dynamics.model, steps, _STEP, REST_FILTER_TIME) if predict and steps > 0 else None
        )
        self.q_null = np.asarray(q_null, dtype=float).copy()
        self._command: Command | None = None
        self._params = np.zeros(N_PARAMS)
        self._gains: ImpedanceGains | None = None
        self._gains_block = np.zeros(0)
        self._peg_terms = dynamics.peg_terms
        self._work = np.empty(N_WORK)

    @property
    def q_null(self) -> np.ndarray:
        """The default posture q_0 [rad]; setting it renews the latency's damping caps."""
        return self._q_null

    @q_null.setter
    def q_null(self, q: np.ndarray) -> None:
        self._q_null = q
        if self.latency > 0.0:
            self._caps = latency_damping_caps(self.dynamics, q, self.latency)
            self._gains = None  # packed again with the new caps
            self._command = None

    def forget(self) -> None:
        """Forget the torques the predictor remembers, if any (the arm was put somewhere new)."""
        if self._predictor is not None:
            self._predictor.reset()

    def set_command(self, command: Command) -> None:
        """Hold ``command`` from now on; its values are packed for the kernel once, here (50 Hz)."""
        if command is self._command:
            return
        g = command.gains
        if g is not self._gains:
            self._gains = g
            d_t, d_r = g.damping_translation, g.damping_rotation_in_tool
            if self._caps is not None:
                d_t, d_r = np.minimum(d_t, self._caps[0]), np.minimum(d_r, self._caps[1])
            self._gains_block = pack_gains(
                g.stiffness_translation, d_t, g.stiffness_rotation, d_r, g.max_position_error,
                g.null_stiffness, g.null_damping, self.torque_limit, *self.dynamics.peg_placement_on_joint,
            )  # fmt: skip
        self._command = command
        self._params = pack_params(
            command.position_d_in_world, command.twist_d_in_world, command.rpy_d,
            command.wrench_ff_in_world, command.point_ff_in_peg,
            self.q_null if command.q_null is None else command.q_null,
            _NO_TORQUE_FF if command.torque_ff is None else command.torque_ff, self._gains_block,
        )  # fmt: skip

    def write_torque(self, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
        """The 1 kHz law under the held command: tau [N m] at (q, dq) into ``out``, saturated.

        A :data:`peg_search.sim.simulator.ControlLaw`. Pinocchio gives the joints' pose and Jacobian and
        C dq + g (:meth:`~peg_search.control.dynamics.Dynamics.peg_terms`); the arithmetic, {P}'s pose and
        Jacobian included, runs in one compiled kernel (:mod:`peg_search.control._kernel`), with T^-T in closed
        form and the null-space projection as one Cholesky solve of J J^T.
        ``tests/test_impedance.py`` holds it equal to the equation.
        """
        predictor = self._predictor
        if predictor is not None:
            q, dq = predictor.predict(q, dq)
        rotation_joint, position_joint, jacobian_world, nonlinear = self._peg_terms(q, dq)
        law_kernel(
            q, dq, rotation_joint, position_joint, jacobian_world, nonlinear, self._params, self._work, out
        )
        if predictor is not None:
            predictor.remember(out)

    def torque(self, q: np.ndarray, dq: np.ndarray, command: Command) -> np.ndarray:
        """The joint torque tau [N m] that ``command`` asks for at (q, dq) (a new array).

        Holds ``command`` from now on (:meth:`set_command`), then evaluates :meth:`write_torque`.
        """
        self.set_command(command)
        tau = np.empty(q.shape[0])
        self.write_torque(q, dq, tau)
        return tau
