"""The polygonal pegs' footprint model for ``--method belief``: the square and the rectangle.

b_0 is the partial-overlap region of the peg's footprint over the hole's
(:class:`~peg_search.strategies.polygon_model.FootprintBelief`), a push presses a point of the
peg's boundary, its tilt line is the support chord of
:class:`~peg_search.strategies.polygon_model.PolygonPushObservation`, and a Move that ends without
a drop rules out the square about its path
(:class:`~peg_search.strategies.polygon_model.BoxMoveObservation`). A polygon tilts about the same
chord wherever it is pushed: after a tilt the next push asks what is least certain, and a less
likely Move is worth it (the retilt rule).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from peg_search.shapes import Footprint
from peg_search.strategies.base import SearchContext
from peg_search.strategies.belief_model import TiltLine
from peg_search.strategies.footprint_model import FootprintModel, RimPoint
from peg_search.strategies.polygon_model import (
    BoxMoveObservation,
    FootprintBelief,
    PolygonPushObservation,
    boundary_points,
)

if TYPE_CHECKING:
    from peg_search.strategies.belief import BeliefConfig

__all__ = ["PolygonFootprint"]


class PolygonFootprint(FootprintModel[FootprintBelief]):
    """A convex polygonal peg over its hole.

    The aligned peg drops once its centre is within half the clearance on each axis; a peg turned
    by :math:`\\psi` (``yaw_std``) against the hole is wider by :math:`a_x (\\cos\\psi - 1) + a_y
    \\sin\\psi`, so that with the peg's half-sizes a and the hole's b the drop square's half-size
    is

    .. math:: \\rho = f \\min(b_x - a_x \\cos\\psi - a_y \\sin\\psi,\\; b_y - a_y \\cos\\psi - a_x \\sin\\psi)

    for ``drop_fraction`` f. The candidate pushes are the peg's vertices and ``n_angles`` points
    evenly spaced along its edges (:func:`~peg_search.strategies.polygon_model.boundary_points`).
    No flush seat: a polygon's centre may lie off its support region (a strip along one edge),
    where a compliant seat tips it into the hole. No boost: it was measured on the round peg.

    Args:
        context: The approach's context.
        config: The belief search's parameters.
        peg: The peg's footprint P.
        hole: The hole's footprint H.
    """

    flush_seat: ClassVar[bool] = False
    boosts: ClassVar[bool] = False
    move_type = BoxMoveObservation

    def __init__(self, context: SearchContext, config: BeliefConfig, peg: Footprint, hole: Footprint) -> None:
        c = config
        (ax, ay), (bx, by) = peg.half_size_xy, hole.half_size_xy
        cos, sin = math.cos(c.yaw_std), math.sin(c.yaw_std)
        half_clearance = min(bx - ax * cos - ay * sin, by - ay * cos - ax * sin)
        super().__init__(context, config, c.observation.drop_fraction * half_clearance)
        self.peg, self.hole = peg, hole
        self._points_in_peg = boundary_points(peg.vertices_xy, c.n_angles, c.first_angle / (2.0 * math.pi))

    def prior(self, centre_xy_in_world: np.ndarray) -> FootprintBelief:
        """b_0 uniform where P about c_0 and H overlap partly."""
        c = self.config
        return FootprintBelief.over(
            centre_xy_in_world, self.peg, self.hole, c.grid_step, c.observation.refine_step
        )

    def drop_target(self, belief: FootprintBelief) -> np.ndarray:
        """The point whose drop square holds the most of b (:meth:`FootprintBelief.drop_target`)."""
        return belief.drop_target(self.drop_radius)

    def next_push(
        self,
        belief: FootprintBelief,
        peg_centre_xy_in_world: np.ndarray,
        start_xy_in_world: np.ndarray,
        tilted_here: bool,
    ) -> RimPoint:
        """The next push at a boundary point q.

        Before a tilt from here: the point likeliest to tilt, P(o_t | b, q). After one, a tilt
        anywhere would refit the same chord, so the point whose outcome is least certain, the
        largest binary entropy: it tells on which side of q the chord lies.

        .. math:: H(p) = -p \\log p - (1 - p) \\log(1 - p), \\qquad p = P(o_t \\mid b, q).
        """
        c, points = self.config, self._points_in_peg
        w, p, _ = belief.push_tilt_probabilities(
            peg_centre_xy_in_world, points, c.observation.tilt_margin, c.observation.tilt_width, c.lapse
        )
        p_tilt = np.clip(w @ p, 1e-12, 1.0 - 1e-12)
        score = -(p_tilt * np.log(p_tilt) + (1.0 - p_tilt) * np.log(1.0 - p_tilt)) if tilted_here else p_tilt
        q = points[int(np.argmax(score))]
        return RimPoint(math.atan2(q[1], q[0]), np.array([q[0], q[1], 0.0]))

    def push_observation(
        self, centre_xy_in_world: np.ndarray, push: RimPoint, line: TiltLine | None, peak: float
    ) -> PolygonPushObservation:
        """o_s or o_t; a line within s_0 / 2 of the pushed point (or beyond it) is a pivot about it: o_s."""
        c = self.config
        if line is not None and self._inside(line, push) <= 0.5 * c.observation.tilt_margin:
            line = None
        point = push.point_in_world[:2].copy()
        return PolygonPushObservation(
            centre_xy_in_world, point, line, self.peg, self.hole, *self._push_terms(), c.yaw_std
        )

    def retilt(self, p_drop: float, tilted_here: bool) -> bool:
        """After a tilt from here, a Move with P(o_i) of ``retilt_confidence`` or more (another tilt refits that line)."""
        return tilted_here and p_drop >= self.config.move.retilt_confidence
