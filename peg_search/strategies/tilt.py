"""The paper's active tilt search (Wang et al., Sec. IV-B and V; Tilt and Move states).

Action primitives a_f^1..a_f^K push down on K points evenly spaced on the peg's rim, one after the
other, with the rotational stiffness lowered. A push outside the support polygon (over the hole)
tilts the peg about the chord where peg and hole circles cross. The observation primitive
o_t = (k_hat, p) is fitted from the {P} trajectory that forward kinematics gives; the belief collapses
to one displacement (:func:`displacement_from_chord`), and the peg moves straight there (a_m) at the
press force until it drops (o_i).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar, Literal, NamedTuple

import numpy as np
import pinocchio as pin

from peg_search.control.dynamics import PegKinematics
from peg_search.control.impedance import Command, ImpedanceGains
from peg_search.control.sensing import Observation
from peg_search.errors import InvalidParameterError, PegSearchError
from peg_search.strategies.base import SceneGeometry, SearchAction, SearchContext, SearchStrategy
from peg_search.validation import bounded, validate

__all__ = [
    "TiltAxis",
    "TiltConfig",
    "TiltSearch",
    "displacement_from_chord",
    "fit_tilt_axis",
    "tilt_angle",
]

TILT, MOVE = "Tilt", "Move"


@dataclass(frozen=True)
class TiltConfig:
    """Parameters of the tilt search; the paper leaves them open (see ``docs/choices.md``).

    Attributes:
        n_primitives: K, the number of rim points pushed in turn [-].
        first_angle: Direction of a_f^1's rim point from the peg centre, about {W}'s z from +x [rad].
        force: Peak downward force of each a_f^i [N].
        seat_time: Time each primitive first presses at the centre so that the peg sits flat; its
            pose at the end is the reference the tilt is measured from [s].
        ramp_time: Time to ramp the force from 0 to its peak [s].
        hold_time: Time the peak force is held [s].
        release_time: Time to ramp it back to 0 [s].
        reseat_time: Time pressing at the centre after the tilting primitive's release, before
            Move [s].
        tilt_threshold: Tilt of the peg axis that counts as o_t being observed [rad].
        fit_min_tilt: Only poses tilted at least this much enter the axis fit [rad].
        rotational_stiffness: K_p on roll and pitch during a_f^i, low so that the peg can tilt
            [N m/rad].
        rotational_damping: K_d about the tool x and y axes during a_f^i [N m s/rad].
        move_speed: Speed of a_m along the estimated direction [m/s].
        overshoot: Distance a_m may go past the estimate before the search fails [m].
        geometry: ``"exact"`` uses both radii (two-circle chord); ``"equal"`` the paper's
            equal-radius formula e = 2 sqrt(r^2 - l^2/4).
    """

    n_primitives: int = bounded(6, low=1, integer=True)
    first_angle: float = bounded(0.0, unit="rad")
    force: float = bounded(15.0, unit="N", low=0.0, low_open=True)
    seat_time: float = bounded(0.3, unit="s", low=0.0)
    ramp_time: float = bounded(0.5, unit="s", low=0.0, low_open=True)
    hold_time: float = bounded(0.5, unit="s", low=0.0)
    release_time: float = bounded(0.3, unit="s", low=0.0)
    reseat_time: float = bounded(0.4, unit="s", low=0.0)
    tilt_threshold: float = bounded(math.radians(0.3), unit="rad", low=0.0, low_open=True)
    fit_min_tilt: float = bounded(math.radians(0.1), unit="rad", low=0.0)
    rotational_stiffness: float = bounded(1.0, unit="N m/rad", low=0.0, low_open=True)
    rotational_damping: float = bounded(0.5, unit="N m s/rad", low=0.0)
    move_speed: float = bounded(0.005, unit="m/s", low=0.0, low_open=True)
    overshoot: float = bounded(0.003, unit="m", low=0.0)
    geometry: Literal["exact", "equal"] = bounded("exact", choices=("exact", "equal"))

    def __post_init__(self) -> None:
        validate(self)

    def validate_for(self, scene: SceneGeometry) -> None:
        """Refuse a peg that is not round: the chord geometry (Sec. IV-B) holds for circles only."""
        if scene.peg_shape != "round":
            raise InvalidParameterError(
                "peg_shape", scene.peg_shape, "round with the tilt method (its chord geometry holds "
                "for round pegs only; belief, spiral and lissajous take any shape)", owner=type(scene),
            )  # fmt: skip

    @property
    def primitive_time(self) -> float:
        """Duration of one a_f^i [s]."""
        return self.seat_time + self.ramp_time + self.hold_time + self.release_time

    def force_at(self, t: float) -> float:
        """Downward rim force of a_f^i at time ``t`` [s] since its seat phase ended [N]: a trapezoid."""
        if t < 0.0:
            return 0.0
        if t < self.ramp_time:
            return self.force * t / self.ramp_time
        if t < self.ramp_time + self.hold_time:
            return self.force
        end = self.ramp_time + self.hold_time + self.release_time
        if self.release_time > 0.0 and t < end:
            return self.force * (end - t) / self.release_time
        return 0.0


class TiltAxis(NamedTuple):
    """The observation primitive o_t: the line the peg tilted about.

    Attributes:
        direction_in_world: k_hat, unit direction of the line, horizontal, in {W} [-], shape (3,).
        point_in_world: p, a point on the line in {W} [m], shape (3,).
        angle: Largest tilt seen in the fit [rad].
    """

    direction_in_world: np.ndarray
    point_in_world: np.ndarray
    angle: float


def tilt_angle(rotation_reference: np.ndarray, rotation: np.ndarray) -> float:
    """Angle of the rotation from ``rotation_reference`` to ``rotation`` [rad]."""
    cos = 0.5 * (np.trace(rotation @ rotation_reference.T) - 1.0)
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


def fit_tilt_axis(
    position_reference: np.ndarray,
    rotation_reference: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
) -> TiltAxis:
    """Fit the line a rigid body rotated about from its poses (the paper's o_t).

    Each pose i is a rotation :math:`\\Delta R_i = R_i R_0^T` about a fixed line through c, so

    .. math::

        p_i - c = \\Delta R_i (p_0 - c) \\;\\Rightarrow\\; (I - \\Delta R_i)\\, c = p_i - \\Delta R_i p_0,

    stacked over i and solved for c in least squares; k_hat is the mean of the rotation axes
    (:math:`\\log \\Delta R_i`, weighted by their angles) made horizontal.

    Args:
        position_reference: p_0, {P}'s origin before the tilt, in {W} [m].
        rotation_reference: R_0, {P}'s rotation before the tilt.
        positions: p_i, shape (n, 3) [m].
        rotations: R_i, shape (n, 3, 3).
    """
    if len(positions) == 0:
        raise PegSearchError("no tilted pose to fit a tilt axis to")
    axis_sum = np.zeros(3)
    rows, rhs = [], []
    largest = 0.0
    for p, rotation in zip(positions, rotations, strict=True):
        delta = rotation @ rotation_reference.T
        axis_sum += pin.log3(delta)
        largest = max(largest, tilt_angle(rotation_reference, rotation))
        rows.append(np.eye(3) - delta)
        rhs.append(p - delta @ position_reference)
    direction = axis_sum.copy()
    direction[2] = 0.0
    direction /= np.linalg.norm(direction)
    point = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=1e-9)[0]
    return TiltAxis(direction, point, largest)


def displacement_from_chord(
    peg_centre_xy: np.ndarray,
    axis: TiltAxis,
    peg_radius: float,
    hole_radius: float,
    geometry: Literal["exact", "equal"] = "exact",
) -> np.ndarray:
    """The belief update: the displacement e_hat of the hole from the peg, from the tilt line.

    The tilt line is the chord where the peg circle (radius r, centre c_P) and the hole circle
    (radius R) cross. With a the distance from c_P to the chord and n_hat the unit normal from c_P
    towards it (the paper's Rot(-pi/2) k_hat), the centre distance d solves
    :math:`a = (d^2 + r^2 - R^2) / (2d)`:

    .. math::

        \\hat e = d\\,\\hat n, \\qquad d = a + \\sqrt{a^2 + R^2 - r^2} \\quad (\\text{exact}),
        \\qquad d = 2a = 2\\sqrt{r^2 - l^2/4} \\quad (\\text{paper, } R = r).

    Args:
        peg_centre_xy: c_P in {W} [m], shape (2,).
        axis: The fitted tilt line.
        peg_radius: r [m].
        hole_radius: R [m].
        geometry: ``"exact"`` or ``"equal"``.

    Returns:
        e_hat in {W}'s horizontal plane [m], shape (2,).
    """
    k = axis.direction_in_world[:2] / np.linalg.norm(axis.direction_in_world[:2])
    offset = axis.point_in_world[:2] - peg_centre_xy
    normal = offset - (offset @ k) * k
    a = float(np.linalg.norm(normal))
    n_hat = normal / a if a > 1e-9 else np.array([-k[1], k[0]])
    a = min(a, peg_radius)
    if geometry == "equal":
        distance = 2.0 * a
    else:
        distance = a + math.sqrt(max(a * a + hole_radius**2 - peg_radius**2, 0.0))
    return distance * n_hat


@dataclass
class _Primitive:
    index: int
    t_start: float
    position_reference: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation_reference: np.ndarray = field(default_factory=lambda: np.eye(3))
    positions: list[np.ndarray] = field(default_factory=list)
    rotations: list[np.ndarray] = field(default_factory=list)
    tilted: bool = False


class TiltSearch(SearchStrategy):
    """Tilt then Move: the paper's search strategy from its POMDP (Sec. IV-B).

    Args:
        config: Parameters of the primitives.
    """

    name: ClassVar[str] = "tilt"

    def __init__(self, config: TiltConfig | None = None) -> None:
        self.config = config or TiltConfig()
        self._estimate: np.ndarray | None = None

    def start(self, context: SearchContext) -> None:
        """Begin with a_f^1 from the pressed start pose."""
        self.context = context
        self._primitive: _Primitive | None = None
        self._estimate = None
        self._axis: TiltAxis | None = None
        self._move_start: tuple[float, np.ndarray] | None = None
        self._tilt_end = 0.0
        self._releasing = False
        self._peg_centre = context.position_start_in_world[:2].copy()
        c = self.config
        gains = context.press_gains
        self._tilt_gains = dataclasses.replace(
            gains,
            stiffness_rotation=(c.rotational_stiffness, c.rotational_stiffness, gains.stiffness_rotation[2]),
            damping_rotation_in_tool=(
                c.rotational_damping,
                c.rotational_damping,
                gains.damping_rotation_in_tool[2],
            ),
        )

    def estimate(self) -> np.ndarray | None:
        """e_hat [m] once a tilt has been observed, else None."""
        return None if self._estimate is None else self._estimate.copy()

    @property
    def axis(self) -> TiltAxis | None:
        """The observed o_t, once a tilt has been observed."""
        return self._axis

    def step(self, time: float, observation: Observation, kinematics: PegKinematics) -> SearchAction:
        """Run the primitives until a tilt is seen, then move straight along the estimate."""
        if self._estimate is None or self._releasing:
            return self._tilt(time, kinematics)
        return self._move(time, kinematics)

    def _tilt(self, time: float, kin: PegKinematics) -> SearchAction:
        c, ctx = self.config, self.context
        prim = self._primitive
        if self._releasing and prim is not None and time - prim.t_start >= c.primitive_time:
            self._releasing = False  # o_t was observed and the push released: Move
            self._tilt_end = time
            return self._move(time, kin)
        if prim is None or time - prim.t_start >= c.primitive_time:
            index = 0 if prim is None else prim.index + 1
            if index >= c.n_primitives:
                return SearchAction(
                    TILT,
                    ctx.press_at(self._peg_centre),
                    f"no tilt observed after {c.n_primitives} primitives",
                )
            prim = self._primitive = _Primitive(index, time)
        t = time - prim.t_start - c.seat_time
        if t < 0.0:  # seat: press at the centre; the last seated pose is the reference
            prim.position_reference = kin.position_peg_in_world.copy()
            prim.rotation_reference = kin.rotation_peg_to_world.copy()
            return SearchAction(TILT, ctx.press_at(self._peg_centre))
        if not self._releasing:
            angle = tilt_angle(prim.rotation_reference, kin.rotation_peg_to_world)
            if angle >= c.fit_min_tilt:
                prim.positions.append(kin.position_peg_in_world.copy())
                prim.rotations.append(kin.rotation_peg_to_world.copy())
            prim.tilted = prim.tilted or angle >= c.tilt_threshold
            if prim.tilted and t >= c.ramp_time + c.hold_time:
                self._observe(prim)
                self._releasing = True
        direction = c.first_angle + 2.0 * math.pi * prim.index / c.n_primitives
        rim_in_world = ctx.peg_radius * np.array([math.cos(direction), math.sin(direction), 0.0])
        rim_force = c.force_at(t)
        # The centre press hands over to the rim force (and back in the release), so that it does not
        # hold the peg against tilting.
        hold = c.ramp_time <= t < c.ramp_time + c.hold_time
        centre_force = 0.0 if hold else ctx.press_force * max(0.0, 1.0 - rim_force / c.force)
        # {a} in {P}: the rim point, expressed in {P} at the reference pose.
        point_in_peg = prim.rotation_reference.T @ rim_in_world
        force = rim_force + centre_force
        point_in_peg = point_in_peg * (rim_force / force) if force > 0.0 else point_in_peg
        position = np.array([*self._peg_centre, ctx.position_start_in_world[2]])
        release = (t - c.ramp_time - c.hold_time) / c.release_time if c.release_time > 0 else 1.0
        return SearchAction(
            TILT,
            Command(
                position,
                ctx.rpy_d,
                self._gains_in_release(release) if release > 0.0 else self._tilt_gains,
                wrench_ff_in_world=np.array([0.0, 0.0, -force, 0.0, 0.0, 0.0]),
                point_ff_in_peg=point_in_peg,
            ),
        )

    def _gains_in_release(self, progress: float) -> ImpedanceGains:
        """Roll and pitch stiffness and damping back from the tilt's to the press's, geometrically.

        Switching from 1 to 1000 N m/rad at once would slam a tilted peg back (a 100 N m spike in
        tau_ext); over the release the peg follows the rising stiffness smoothly.
        """
        return self._tilt_gains.rotation_towards(self.context.press_gains, progress)

    def _observe(self, prim: _Primitive) -> None:
        ctx, c = self.context, self.config
        self._axis = fit_tilt_axis(
            prim.position_reference,
            prim.rotation_reference,
            np.array(prim.positions),
            np.array(prim.rotations),
        )
        self._estimate = displacement_from_chord(
            prim.position_reference[:2], self._axis, ctx.peg_radius, ctx.hole_radius, c.geometry
        )
        self._peg_centre = prim.position_reference[:2].copy()

    def _move(self, time: float, kin: PegKinematics) -> SearchAction:
        c, ctx = self.config, self.context
        if self._estimate is None:  # not reachable: step() moves only after an observation
            raise RuntimeError("Move before any tilt was observed")
        if time - self._tilt_end < c.reseat_time:  # press at the centre so that the peg sits flat again
            return SearchAction(MOVE, ctx.press_at(self._peg_centre))
        distance = float(np.linalg.norm(self._estimate))
        direction = self._estimate / distance
        travel = c.move_speed * (time - self._tilt_end - c.reseat_time)
        limit = distance + c.overshoot
        if travel > limit:
            settled = travel - limit > c.move_speed * 0.5  # half a second at the end of the line
            target = self._peg_centre + limit * direction
            failure = (
                f"overshoot: moved {limit * 1e3:.1f} mm along the estimate without the peg dropping"
                if settled
                else None
            )
            return SearchAction(MOVE, ctx.press_at(target), failure)
        return SearchAction(
            MOVE, ctx.press_at(self._peg_centre + travel * direction, c.move_speed * direction)
        )
