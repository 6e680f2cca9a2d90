"""The round peg's footprint model for ``--method belief``: two circles and their radical line.

b_0 is the annulus :math:`R - r < |h - c_0| < R + r`
(:class:`~peg_search.strategies.belief_model.GridBelief`), a push presses the rim at the angle
likeliest to tilt, and its tilt line is the chord of :class:`~peg_search.strategies.belief_model.PushObservation`.
The rules measured on the round peg (``docs/belief.md``) are here: the pivot rule, the unfounded
tilt, going back to the start, the flush seat and the boost.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from peg_search.strategies.base import SearchContext
from peg_search.strategies.belief_model import GridBelief, MoveObservation, PushObservation, TiltLine
from peg_search.strategies.footprint_model import FootprintModel, RimPoint

if TYPE_CHECKING:
    from peg_search.strategies.belief import BeliefConfig

__all__ = ["RoundFootprint"]


class RoundFootprint(FootprintModel[GridBelief]):
    """A round peg of radius r over its round hole of radius R.

    The drop radius is ``drop_fraction`` of the radial clearance, :math:`\\rho = f (R - r)`; the
    candidate pushes are ``n_angles`` rim angles evenly spaced from ``first_angle``.
    """

    flush_seat: ClassVar[bool] = True
    boosts: ClassVar[bool] = True
    move_type = MoveObservation

    def __init__(self, context: SearchContext, config: BeliefConfig) -> None:
        super().__init__(
            context, config, config.observation.drop_fraction * (context.hole_radius - context.peg_radius)
        )
        c = config
        self._angles = c.first_angle + 2.0 * math.pi * np.arange(c.n_angles) / c.n_angles

    def prior(self, centre_xy_in_world: np.ndarray) -> GridBelief:
        """b_0 uniform on the annulus :math:`R - r < |h - c_0| < R + r`."""
        c, ctx = self.config, self.context
        radii = (ctx.hole_radius - ctx.peg_radius, ctx.hole_radius + ctx.peg_radius)
        return GridBelief(centre_xy_in_world, *radii, c.grid_step, c.observation.refine_step)

    def drop_target(self, belief: GridBelief) -> np.ndarray:
        """The mode of b."""
        return belief.mode()

    def next_push(
        self,
        belief: GridBelief,
        peg_centre_xy_in_world: np.ndarray,
        start_xy_in_world: np.ndarray,
        tilted_here: bool,
    ) -> RimPoint | None:
        """The rim angle of the largest P(o_t | b, phi); None when the start's is likelier by ``reposition_gain``.

        b_0 is uniform in direction: its push is at the first angle. A Move that missed can leave
        the peg where no push reaches what b still holds: then back to the start.
        """
        c, ctx, angles = self.config, self.context, self._angles
        if not belief.observations:
            return self._rim(float(angles[0]))
        terms = (
            angles,
            ctx.peg_radius,
            ctx.hole_radius,
            c.observation.tilt_margin,
            c.observation.tilt_width,
            c.lapse,
        )
        p_tilt = belief.tilt_probabilities(peg_centre_xy_in_world, *terms)
        away = float(np.linalg.norm(peg_centre_xy_in_world - start_xy_in_world)) > belief.step
        if c.move.reposition_gain < 1.0 and away:
            p_start = belief.tilt_probabilities(start_xy_in_world, *terms)
            if float(p_start.max()) >= float(p_tilt.max()) + c.move.reposition_gain:
                return None
        return self._rim(float(angles[int(np.argmax(p_tilt))]))

    def push_observation(
        self, centre_xy_in_world: np.ndarray, push: RimPoint, line: TiltLine | None, peak: float
    ) -> PushObservation:
        """o_s or o_t, with the pivot rule and the unfounded tilt (``docs/belief.md``).

        A line through (or beyond) the pushed rim point is no chord: the peg pivoted about the
        point it was pushed at (the face settling, not a tilt into the hole), and so is one whose
        normal is within ``pivot_angle`` of the pushed radius and that lies within s_0 of the
        point: o_s. A small rotation (below ``grown_tilt``) about a poorly fitted line (offset
        deviation above ``max_offset_std``) may be the face settling, or the joints' friction
        giving way, as well as a small tilt into the hole: both, o_s with ``unfounded_weight``.
        """
        c, ctx = self.config, self.context
        flat_weight = 0.0
        if line is not None:
            inside = self._inside(line, push)
            square = (
                abs(math.remainder(line.normal_angle - push.angle, 2.0 * math.pi))
                <= c.observation.pivot_angle
            )
            pivot = inside <= 0.5 * c.observation.tilt_margin or (
                square and inside <= c.observation.tilt_margin
            )
            if not pivot and line.offset_std > c.observation.max_offset_std and peak < c.push.grown_tilt:
                flat_weight = c.observation.unfounded_weight
            if pivot:
                line = None
        return PushObservation(
            centre_xy_in_world,
            push.angle,
            line,
            ctx.peg_radius,
            ctx.hole_radius,
            *self._push_terms(),
            flat_weight,
        )

    def retilt(self, p_drop: float, tilted_here: bool) -> bool:
        """Never: another push refits a chord of its own."""
        return False

    def _rim(self, angle: float) -> RimPoint:
        """The rim point at ``angle`` [rad]."""
        return RimPoint(angle, self.context.peg_radius * np.array([math.cos(angle), math.sin(angle), 0.0]))
