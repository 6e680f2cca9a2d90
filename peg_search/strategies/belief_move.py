"""The Move of ``--method belief``: a straight line from the peg through b's mode, on a minimum-jerk profile.

:func:`line_spread` places the stop past the mode by b's spread along the line and gives b's mass
on the path (what P(o_i) of a Move counts); :class:`Move` is the Move in progress, its command on
the profile and where it stops and dwells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from peg_search.strategies.belief_model import GridBelief
from peg_search.validation import bounded, validate

__all__ = ["Move", "MoveTuning", "line_spread"]


@dataclass(frozen=True)
class MoveTuning:
    """The Move's profile, stop and the rules that decide it: constants measured or tuned in the simulation.

    Not knobs: each value was measured, tuned on the paper's grid or chosen, as the section in
    brackets says (of ``docs/belief.md`` unless named). They enter a sweep's experiment hash under
    their own names. The Move's speed and the confidence it needs are
    :class:`~peg_search.strategies.belief.BeliefConfig`'s.

    Attributes:
        move_accel: Peak acceleration of a Move [m/s^2] ("The fastest Move that keeps the peg on
            its line").
        lead: The Move's command runs this far ahead of the stop point, for the friction lag of the
            peg behind x_d [m] (chosen above that lag, mu F / k, about 1 mm: "Choosing the action").
        stop_sigmas: A Move stops once the peg is past b's mode by this many of b's standard
            deviations along the line [-] (chosen; the same).
        dwell_time: Time at the stop before a Move counts as ending without a drop [s] (the same).
        reposition_gain: Round pegs: the peg goes back to the search start, before it pushes, when
            the likeliest push from there is likelier to tilt than the likeliest from where it is
            by at least this (a Move that missed can leave the peg where no push reaches what b
            still holds); 1 never goes back [-] (chosen, for the realistic preset's misses; the
            same).
        retilt_confidence: A polygonal peg only: after a tilt from where the peg is, the P(o_i) that
            suffices to Move (another tilt from there refits the same chord) [-]
            (``docs/shapes.md``).
    """

    move_accel: float = bounded(0.3, unit="m/s^2", low=0.0, low_open=True)
    lead: float = bounded(0.0015, unit="m", low=0.0)
    stop_sigmas: float = bounded(2.0, low=0.0)
    dwell_time: float = bounded(0.3, unit="s", low=0.0)
    reposition_gain: float = bounded(0.2, low=0.0, high=1.0)
    retilt_confidence: float = bounded(0.1, low=0.0, high=1.0)

    def __post_init__(self) -> None:
        validate(self)


def line_spread(
    belief: GridBelief,
    mode_xy_in_world: np.ndarray,
    start_xy_in_world: np.ndarray,
    drop_radius: float,
    stop_sigmas: float,
) -> tuple[np.ndarray, float, float]:
    """The Move's line from ``start_xy_in_world`` through b's mode, and b along it.

    Args:
        belief: b.
        mode_xy_in_world: Its mode (where the Move aims) [m], shape (2,).
        start_xy_in_world: Where the Move starts [m], shape (2,).
        drop_radius: rho: the tube about the line b is taken in [m].
        stop_sigmas: The stop is past the mode by this many of b's deviations along the line [-].

    Returns:
        The line's unit direction; b's standard deviation along it, within the drop radius of
        the line [m]; b's mass on the path to the stop, within the drop radius of the segment
        from the start to the mode plus ``stop_sigmas`` deviations [-].
    """
    offset = mode_xy_in_world - start_xy_in_world
    length = float(np.linalg.norm(offset))
    direction = offset / length if length > 1e-9 else np.array([1.0, 0.0])
    rel = belief.points_xy_in_world - mode_xy_in_world
    along = rel @ direction
    across = np.abs(rel @ np.array([-direction[1], direction[0]]))
    tube = across <= drop_radius + 0.5 * belief.step
    w = belief.weights()
    wt = w[tube] / max(float(w[tube].sum()), 1e-300)
    spread = math.sqrt(max(float(wt @ along[tube] ** 2), 0.0))
    beyond = stop_sigmas * spread
    on_path = tube & (along >= -length) & (along <= beyond + 0.5 * belief.step)
    return direction, spread, float(w[on_path].sum())


@dataclass
class Move:
    """The Move in progress: a line from ``start_xy`` through b's mode to the stop.

    The command runs ``command_end`` (the stop plus a lead) along ``direction`` on the
    minimum-jerk profile over ``duration`` T, the shortest within the peak speed v and
    acceleration a (the profile's peaks are 1.875 L / T and 5.7735 L / T^2):

    .. math::

        x_d(t) = x_0 + L\\, s(\\tau)\\, \\hat d, \\quad s(\\tau) = 10 \\tau^3 - 15 \\tau^4 + 6 \\tau^5,
        \\quad \\tau = \\min(t / T, 1), \\quad T = \\max(1.875 L / v, \\sqrt{5.7735 L / a}).

    Attributes:
        t_start: When it began [s].
        start_xy: The peg's centre then, in {W} [m], shape (2,).
        direction: The line's unit direction in {W}, shape (2,).
        stop: How far along the line the peg stops [m].
        command_end: L: how far the command runs [m].
        duration: T [s].
        path: The peg centre's path so far, in {W} [m], each (2,).
        t_stopped: When the peg reached the stop or the profile ended, else None [s].
        held_xy: Where the peg reached the stop, in {W} [m]; None if the profile ended first.
    """

    t_start: float
    start_xy: np.ndarray
    direction: np.ndarray
    stop: float
    command_end: float
    duration: float
    path: list[np.ndarray] = field(default_factory=list)
    t_stopped: float | None = None
    held_xy: np.ndarray | None = None

    @classmethod
    def along(
        cls,
        time: float,
        start_xy: np.ndarray,
        direction: np.ndarray,
        stop: float,
        lead: float,
        speed: float,
        accel: float,
    ) -> Move:
        """A Move from ``start_xy`` [m] along ``direction`` to ``stop`` [m], its command ``lead`` [m] past it.

        ``speed`` [m/s] and ``accel`` [m/s^2] are the profile's peaks v and a.
        """
        command_end = stop + lead
        duration = max(1.875 * command_end / speed, math.sqrt(5.7735 * command_end / accel))
        return cls(time, start_xy, direction, stop, command_end, duration)

    def track(self, time: float, xy_in_world: np.ndarray) -> None:
        """Keep the peg centre's position [m] at ``time`` [s]; note when it reaches the stop or the profile ends."""
        self.path.append(xy_in_world.copy())
        travelled = float((xy_in_world - self.start_xy) @ self.direction)
        if self.t_stopped is None and (travelled >= self.stop or time - self.t_start >= self.duration):
            self.t_stopped = time
            self.held_xy = xy_in_world.copy() if travelled >= self.stop else None

    def held_target(self) -> np.ndarray:
        """Where the peg is held once stopped: where it reached the stop, else the command's end [m]."""
        if self.held_xy is not None:
            return self.held_xy
        return self.start_xy + self.command_end * self.direction

    def command_at(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """The commanded position and velocity on the profile at ``time`` [s]: ([m], [m/s]), each (2,)."""
        tau = min((time - self.t_start) / self.duration, 1.0)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / self.duration
        target = self.start_xy + self.command_end * s * self.direction
        return target, self.command_end * ds * self.direction
