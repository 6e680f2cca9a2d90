"""The tilt detector of one rim push of ``--method belief``: its seat, reference pose, detection and fit.

A push (:class:`Push`) first seats the peg at its centre and takes the mean pose over the seat's
second half as the reference; then, while the rim force is on, it filters the tilt from that
reference, switches a detector on and off with hysteresis, collects the tilted poses and fits
the line the peg tilted about (:func:`~peg_search.strategies.belief_model.fit_tilt_line`), and
says when the push may be released. The forces and gains it is pushed with are the strategy's
(:mod:`peg_search.strategies.belief`); what the push observed is the footprint model's
(:mod:`peg_search.strategies.footprint_model`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from peg_search.control.dynamics import PegKinematics
from peg_search.strategies.belief_model import TiltLine, fit_tilt_line
from peg_search.strategies.tilt import tilt_angle
from peg_search.validation import bounded, validate

if TYPE_CHECKING:
    from peg_search.strategies.belief import BeliefConfig

__all__ = ["FSM_PERIOD", "STILL_TICKS", "Push", "PushTuning", "mean_rotation"]

#: The strategy's tick, the FSM's 50 Hz [s].
FSM_PERIOD = 0.02
#: FSM ticks over which the seat's face must have stopped turning (0.2 s at 50 Hz) [-].
STILL_TICKS = 10


@dataclass(frozen=True)
class PushTuning:
    """The push's seat, gains, detector and fit: constants measured or tuned in the simulation.

    Not knobs: each value was measured, tuned on the paper's grid or chosen, as the section of
    ``docs/belief.md`` in brackets says (the detector's thresholds and times: "The tilt
    detector" and "The shortest push that tilts reliably"). They enter a sweep's experiment hash under their own names, so
    that a store is never resumed with other values. The push's force, ramp and hold are
    :class:`~peg_search.strategies.belief.BeliefConfig`'s.

    Attributes:
        seat_time: Pressing at the centre before a push; the mean pose over its second half is the
            reference the tilt is measured from [s] (chosen; "The tilt detector").
        release_time: Rim force back to 0 while the roll and pitch stiffness rises, after a tilt [s]
            (chosen; the release's shape is the paper's tilt search's, "The tilt detector").
        flat_release_time: The same after a push that did not tilt (the peg is still flat) [s].
        settle_time: Pressing at the centre after a push, before a Move [s].
        rotational_stiffness: K_p on roll and pitch during a push [N m/rad] ("Off the ideal world").
        rotational_damping: K_d about the tool x and y axes during a push [N m s/rad] (the same).
        tilt_threshold: Filtered tilt from the reference that switches the tilt detector on [rad]
            (measured: pushes that do not tilt stay at 0.21 deg or less, "The tilt detector").
        tilt_release: Filtered tilt below which the detector switches off again (hysteresis) [rad].
        tilt_filter: Time constant of the detector's first-order filter of the tilt [s].
        confirm_time: The detector must stay on this long for o_t; then the push is released early
            [s].
        fit_min_tilt: Only poses tilted at least this much enter the line fit [rad].
        release_tilt: After o_t is confirmed the push goes on until the tilt reaches this and the
            fit's offset standard deviation is below ``fit_offset_target`` [rad].
        fit_offset_target: The tilt line's offset standard deviation that ends a tilting push [m].
        extra_hold_time: A tilting push may hold this much longer than one without a tilt, until
            the fit reaches ``fit_offset_target`` (with sensor noise) [s].
        grown_tilt: A tilt that grew to this is into the hole, however noisy its line (under
            joint-position noise a line is fitted to a millimetre only); one that did not, with a
            poor line, is pushed harder (``BeliefConfig.boost_force``) and may be none
            (``ObservationTuning.max_offset_std``) [rad] ("A rotation about no line").
        seat_force: Downward force at the centre during a flush seat (at least the press force) [N]
            ("Off the ideal world").
        seat_max_time: Longest seat, from its start: it goes on past ``seat_time`` while the face
            turns by more than ``seat_still`` within 0.2 s (``flush_seat`` only). Seats under
            ``--preset realistic`` last up to about 1.5 s; under 2 ms of delay the face never comes
            to rest [s] ("The seat's bound").
        seat_still: See ``seat_max_time`` [rad].
        seat_damping: K_d about the tool x and y axes during a flush seat [N m s/rad].
    """

    seat_time: float = bounded(0.15, unit="s", low=0.0)
    release_time: float = bounded(0.15, unit="s", low=0.0)
    flat_release_time: float = bounded(0.1, unit="s", low=0.0)
    settle_time: float = bounded(0.1, unit="s", low=0.0)
    rotational_stiffness: float = bounded(4.0, unit="N m/rad", low=0.0, low_open=True)
    rotational_damping: float = bounded(0.5, unit="N m s/rad", low=0.0)
    tilt_threshold: float = bounded(math.radians(0.25), unit="rad", low=0.0, low_open=True)
    tilt_release: float = bounded(math.radians(0.15), unit="rad", low=0.0)
    tilt_filter: float = bounded(0.04, unit="s", low=0.0)
    confirm_time: float = bounded(0.06, unit="s", low=0.0)
    fit_min_tilt: float = bounded(math.radians(0.1), unit="rad", low=0.0)
    release_tilt: float = bounded(math.radians(0.6), unit="rad", low=0.0)
    fit_offset_target: float = bounded(0.00015, unit="m", low=0.0)
    extra_hold_time: float = bounded(0.6, unit="s", low=0.0)
    grown_tilt: float = bounded(math.radians(1.5), unit="rad", low=0.0)
    seat_force: float = bounded(15.0, unit="N", low=0.0)
    seat_max_time: float = bounded(3.0, unit="s", low=0.0)
    seat_still: float = bounded(math.radians(0.02), unit="rad", low=0.0)
    seat_damping: float = bounded(0.1, unit="N m s/rad", low=0.0)

    def __post_init__(self) -> None:
        validate(self)


def mean_rotation(rotations: list[np.ndarray]) -> np.ndarray:
    """The rotation nearest the mean of rotation matrices (chordal mean)."""
    u, _, vt = np.linalg.svd(np.mean(rotations, axis=0))
    rotation = u @ vt
    if np.linalg.det(rotation) < 0.0:
        u[:, -1] = -u[:, -1]
        rotation = u @ vt
    return np.asarray(rotation)


@dataclass
class Push:
    """The push in progress: where it pushes, its seat and reference pose, and its tilt detector.

    Attributes:
        angle: Direction of the pushed point from the peg's centre about {W}'s z [rad].
        t_start: When the seat began; a seat that goes on moves it [s].
        point_in_world: The pushed point of the peg's boundary relative to its centre, in {W}'s
            axes [m], shape (3,).
        seat_start: When a seat that went on began (``t_start`` moves with it), else None [s].
        positions_seat: {P}'s origin in {W} during the seat [m], each (3,).
        rotations_seat: {P}'s rotation to {W} during the seat, each (3, 3).
        position_reference: The mean seated position: the line's offset is measured from it [m].
        rotation_reference: The mean seated rotation: the tilt is measured from it.
        referenced: Whether the reference was taken (the seat has ended).
        position_noise: White noise of the seated position readings [m].
        positions: Tilted poses' positions for the fit [m], each (3,).
        rotations: Tilted poses' rotations for the fit, each (3, 3).
        filtered: The filtered tilt from the reference [rad].
        peak: The largest filtered tilt with the pushed point going down [rad].
        on: Whether the detector is on.
        on_since: When it last switched on [s after the seat], infinite while off.
        t_release: When the release began [s after the seat], None before.
        tilted: Whether o_t was confirmed.
        line: The line fitted so far, None before the tilt reached ``release_tilt``.
        boosted: Whether the extra hold pushes at ``boost_force``; None: not decided.
    """

    angle: float
    t_start: float
    point_in_world: np.ndarray
    seat_start: float | None = None
    positions_seat: list[np.ndarray] = field(default_factory=list)
    rotations_seat: list[np.ndarray] = field(default_factory=list)
    position_reference: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation_reference: np.ndarray = field(default_factory=lambda: np.eye(3))
    referenced: bool = False
    position_noise: float = 0.0
    positions: list[np.ndarray] = field(default_factory=list)
    rotations: list[np.ndarray] = field(default_factory=list)
    filtered: float = 0.0
    peak: float = 0.0
    on: bool = False
    on_since: float = math.inf
    t_release: float | None = None
    tilted: bool = False
    line: TiltLine | None = None
    boosted: bool | None = None

    # --- the seat and the reference -------------------------------------------------------------

    def seat_goes_on(self, time: float, config: BeliefConfig) -> bool:
        """Whether a flush seat goes on at ``time`` [s]: its face still turns, and it is not too long.

        It goes on while the face turned by more than ``seat_still`` within the last
        :data:`STILL_TICKS` ticks, up to ``seat_max_time`` from its start.
        """
        seat_start = self.t_start if self.seat_start is None else self.seat_start
        if time - seat_start >= config.push.seat_max_time:
            return False
        recent = self.rotations_seat[-STILL_TICKS:]
        return (
            len(recent) < STILL_TICKS
            or max(tilt_angle(r, recent[-1]) for r in recent) > config.push.seat_still
        )

    def restart_seat(self, time: float, seat_time: float) -> float:
        """The seat goes on for ``seat_time`` [s] from ``time``, on its last still ticks' poses.

        Returns:
            The time after the seat's end, just before it [s].
        """
        self.seat_start = self.t_start if self.seat_start is None else self.seat_start
        self.t_start = time - seat_time - 1e-9
        del self.positions_seat[:-STILL_TICKS], self.rotations_seat[:-STILL_TICKS]
        return -1e-9

    def record_seat(self, kin: PegKinematics, t: float, seat_time: float) -> None:
        """Keep a seated pose ``t`` [s] before the seat's end, from its second half (the first at least)."""
        if t >= -0.5 * seat_time or not self.positions_seat:
            self.positions_seat.append(kin.position_peg_in_world.copy())
            self.rotations_seat.append(kin.rotation_peg_to_world.copy())

    def take_reference(self) -> None:
        """The reference pose: the seat's mean pose, and the noise of its position readings.

        The noise is white noise from the second differences, whose variance is
        :math:`6 \\sigma^2` (blind to smooth motion):

        .. math:: \\sigma_p = \\sqrt{\\overline{(p_{i+1} - 2 p_i + p_{i-1})^2} / 6}.
        """
        self.position_reference = np.mean(self.positions_seat, axis=0)
        self.rotation_reference = mean_rotation(self.rotations_seat)
        self.referenced = True
        if len(self.positions_seat) > 3:
            curvature = np.diff(np.array(self.positions_seat), n=2, axis=0)
            self.position_noise = float(np.sqrt(np.mean(curvature**2) / 6.0))

    # --- the detector ---------------------------------------------------------------------------

    def watch(self, t: float, kin: PegKinematics, config: BeliefConfig) -> None:
        """Detect and fit at ``t`` [s] after the seat; start the release when the fit is good or time is up.

        The line is fitted once the tilt reaches ``release_tilt``, and again every fifth tick; the
        release starts once its offset deviation is ``fit_offset_target`` or less, or once the
        hold (longer by ``extra_hold_time`` after a tilt) has ended.
        """
        c = config
        self.detect(t, kin, c)
        if self.tilted and self.filtered >= c.push.release_tilt and self.line is None:
            self.line = self.fit()
        if self.line is not None and len(self.positions) > self.line.n_poses + 4:
            self.line = self.fit()  # refit every fifth tick
        enough = self.line is not None and self.line.offset_std <= c.push.fit_offset_target
        done = t >= c.ramp_time + c.hold_time + (c.push.extra_hold_time if self.tilted else 0.0)
        if enough or done:
            self.t_release = t

    def detect(self, t: float, kin: PegKinematics, config: BeliefConfig) -> None:
        """Filter the tilt, switch the detector with hysteresis, collect the poses for the fit.

        The tilt :math:`\\theta` from the reference is filtered at the FSM's tick :math:`\\Delta t`
        with the time constant ``tilt_filter`` :math:`\\tau`,

        .. math:: \\bar\\theta \\leftarrow \\bar\\theta + (1 - e^{-\\Delta t / \\tau})(\\theta - \\bar\\theta),

        and counts only while the rotation carries the pushed point down (a tilt towards it). The
        detector switches on at ``tilt_threshold`` and off below ``tilt_release``; o_t is
        confirmed once it has stayed on for ``confirm_time`` with four tilted poses or more.
        """
        c = config
        rim_in_world = self.point_in_world
        angle = tilt_angle(self.rotation_reference, kin.rotation_peg_to_world)
        alpha = 1.0 if c.push.tilt_filter <= 0.0 else 1.0 - math.exp(-FSM_PERIOD / c.push.tilt_filter)
        self.filtered += alpha * (angle - self.filtered)
        delta = kin.rotation_peg_to_world @ self.rotation_reference.T
        rim_down = (delta @ rim_in_world)[2] < rim_in_world[2] - 0.5 * math.sin(c.push.tilt_threshold) * (
            np.linalg.norm(rim_in_world)
        )
        if rim_down:
            self.peak = max(self.peak, self.filtered)
        if angle >= c.push.fit_min_tilt and rim_down:
            self.positions.append(kin.position_peg_in_world.copy())
            self.rotations.append(kin.rotation_peg_to_world.copy())
        if not self.on and self.filtered >= c.push.tilt_threshold and rim_down:
            self.on, self.on_since = True, t
        elif self.on and (self.filtered < c.push.tilt_release or not rim_down):
            self.on, self.on_since = False, math.inf
        self.tilted = self.tilted or (
            self.on and t - self.on_since >= c.push.confirm_time and len(self.positions) >= 4
        )

    def fit(self) -> TiltLine:
        """o_t from the push's tilted poses.

        The rotation between tilted poses, from the first: blind to a reference taken while the arm
        still moved.
        """
        return fit_tilt_line(
            self.position_reference[:2],
            self.positions[0],
            self.rotations[0],
            np.array(self.positions[1:]),
            np.array(self.rotations[1:]),
            self.position_noise,
        )
