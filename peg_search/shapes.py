"""The peg's cross-section: round, square or rectangular, and the matching hole.

One description serves the model (the peg's collision prism, the hole's walls) and the strategies
(the support region a push acts on). A footprint is a convex polygon, seen from above in {W}'s
horizontal axes with the peg at its nominal orientation (pointing down, yaw as held by the
controller), about the shape's centre, vertices counter-clockwise. The hole's footprint is the
peg's grown so that the clearance keeps its meaning on each side: hole width minus peg width (for
the round peg, the diametral clearance).

Frames: vertices in metres, x along {W} x, y along {W} y, origin the centre of the peg's end face
({P}) or of the hole's top ({H}) respectively.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ["PEG_SHAPES", "Footprint", "footprint"]

#: The peg shapes a scene may hold.
PEG_SHAPES = ("round", "square", "rect")


class Footprint(NamedTuple):
    """A convex cross-section about its centre.

    Attributes:
        shape: ``round``, ``square`` or ``rect``.
        vertices_xy: Counter-clockwise vertices in {W}'s horizontal axes about the centre, shape
            (n, 2) [m]; for the round peg a regular n-gon on its circle.
        half_size_xy: Half extents along x and y [m] (the radius twice for the round peg).
    """

    shape: str
    vertices_xy: np.ndarray
    half_size_xy: tuple[float, float]

    def grown(self, clearance: float, sides: int = 48) -> Footprint:
        """The matching hole's footprint: each width larger by ``clearance`` [m]."""
        hx, hy = self.half_size_xy
        return footprint(self.shape, (2.0 * hx + clearance, 2.0 * hy + clearance), sides)

    def extent(self, direction: float | None = None) -> float:
        """Distance from the centre to the boundary along a direction [m].

        .. math::

            \\rho(\\varphi) = \\min\\left(\\frac{h_x}{|\\cos\\varphi|},
            \\frac{h_y}{|\\sin\\varphi|}\\right)

        for a rectangle of half extents h; a circle's radius in any direction.

        Args:
            direction: phi, from {W}'s +x about z [rad]; None: the least over every direction.
        """
        hx, hy = self.half_size_xy
        if self.shape == "round":
            return hx
        if direction is None:
            return min(hx, hy)
        c, s = abs(math.cos(direction)), abs(math.sin(direction))
        return min(hx / c if c > 0.0 else math.inf, hy / s if s > 0.0 else math.inf)

    def reach(self, other: Footprint, direction: float | None = None) -> float:
        """How far ``other``'s centre may lie from this one's while the two still overlap [m].

        Both of one shape at their nominal yaw: the extent of their Minkowski sum, a shape of the
        summed half extents (two circles: the sum of the radii).

        Args:
            other: The other footprint (the hole's, for the peg).
            direction: From {W}'s +x about z [rad]; None: the least over every direction.
        """
        (ax, ay), (bx, by) = self.half_size_xy, other.half_size_xy
        if self.shape == "round":
            return ax + bx
        return footprint(self.shape, (2.0 * (ax + bx), 2.0 * (ay + by))).extent(direction)


def footprint(shape: str, size_xy: tuple[float, float], sides: int = 48) -> Footprint:
    """The footprint of a shape of full widths ``size_xy`` [m] along {W} x and y.

    Args:
        shape: One of :data:`PEG_SHAPES`; ``round`` takes the diameter as both widths.
        size_xy: Full widths (W along x, L along y) [m]; for ``square`` both equal.
        sides: Vertices of the round shape's polygon [-].
    """
    hx, hy = 0.5 * float(size_xy[0]), 0.5 * float(size_xy[1])
    if shape == "round":
        angles = 2.0 * math.pi * np.arange(sides) / sides
        vertices = np.column_stack([np.cos(angles), np.sin(angles)]) * hx
    else:
        vertices = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    vertices.setflags(write=False)
    return Footprint(shape, vertices, (hx, hy))
