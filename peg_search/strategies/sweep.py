"""The belief search's last resort: a sweep of its own support, pressed on the plate.

When pushes and Moves have not found the hole (the pushes allowed are spent, or every hypothesis
is ruled out because the world does not behave as the observation models say: joint friction
that holds the peg flat, a softer plate, a model error), ``belief`` does not fail where the blind
spiral would still succeed. It presses along a path that covers what b holds, in the order of
its mass:

1. where b is concentrated, a spiral about b's mode over the disc :math:`D_{m}` that holds
   :data:`CORE_MASS` of b (taken only when that disc's radius is at most a quarter of the
   support's, so that it costs at most a sixteenth of step 2);
2. a spiral about the search start :math:`c_0` over the whole support of :math:`b_0` (the
   partial-overlap region, out to :math:`R + r`), the prior's order, as the paper's baseline.

Both are Archimedean spirals :math:`\\rho = \\tfrac{p}{2\\pi}\\varphi` (paper Sec. VI-B) at a
constant path speed v, joined by straight lines at v, so that a sweep of radius a lasts about

.. math:: T(a) \\approx \\frac{\\pi a^2}{p\\,v},

with the pitch p below the diametral clearance (the peg's centre passes within p/2 of every
point, so it cannot step over the hole; :data:`PITCH_FRACTION` of it, as the spiral's 0.8 mm at
the paper's 1 mm). The FSM detects the drop as in any phase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from peg_search.strategies.spiral import SpiralConfig, SpiralSearch

__all__ = ["CORE_MASS", "CORE_RADIUS_FRACTION", "PITCH_FRACTION", "SweepPath", "credible_radius"]

#: The share of b the first spiral covers about its mode [-].
CORE_MASS = 0.9
#: The sweep's pitch as a share of the diametral clearance: the spiral's default 0.8 mm at the
#: paper's 1 mm [-].
PITCH_FRACTION = 0.8
#: The spiral about b's mode comes first only where its radius is at most this share of the
#: support's: then it costs at most a sixteenth of the whole sweep (the time grows with the area) [-].
CORE_RADIUS_FRACTION = 0.25


def credible_radius(points_xy: np.ndarray, weights: np.ndarray, centre_xy: np.ndarray, mass: float) -> float:
    """The radius of the smallest disc about ``centre_xy`` that holds ``mass`` of the weights [m]."""
    distance = np.linalg.norm(points_xy - centre_xy, axis=1)
    order = np.argsort(distance)
    cumulative = np.cumsum(weights[order])
    index = int(np.searchsorted(cumulative, mass * cumulative[-1]))
    return float(distance[order[min(index, len(order) - 1)]])


@dataclass(frozen=True)
class _Line:
    start_xy: np.ndarray
    end_xy: np.ndarray
    speed: float

    @property
    def duration(self) -> float:
        return float(np.linalg.norm(self.end_xy - self.start_xy)) / self.speed

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        offset = self.end_xy - self.start_xy
        length = float(np.linalg.norm(offset))
        if length <= 0.0:
            return self.start_xy.copy(), np.zeros(2)
        direction = offset / length
        return self.start_xy + min(self.speed * t, length) * direction, self.speed * direction


@dataclass(frozen=True)
class _Spiral:
    centre_xy: np.ndarray
    spiral: SpiralSearch

    @property
    def duration(self) -> float:
        return self.spiral.duration

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        offset, velocity = self.spiral.path(t)
        return self.centre_xy + offset, velocity


class SweepPath:
    """The sweep from the peg's centre: lines and spirals at one path speed (module docstring).

    Args:
        peg_xy_in_world: Where the peg's centre is when the sweep begins [m].
        start_xy_in_world: c_0, the search start (b_0's centre) [m].
        points_xy_in_world: b's hypotheses [m], (n, 2).
        weights: b over them, None where every hypothesis was ruled out (no core spiral) [-], (n,).
        clearance: The nominal diametral clearance [m].
        speed: The path speed [m/s].
    """

    def __init__(
        self,
        peg_xy_in_world: np.ndarray,
        start_xy_in_world: np.ndarray,
        points_xy_in_world: np.ndarray,
        weights: np.ndarray | None,
        clearance: float,
        speed: float,
    ) -> None:
        pitch = PITCH_FRACTION * clearance
        support = float(np.linalg.norm(points_xy_in_world - start_xy_in_world, axis=1).max())
        segments: list[_Line | _Spiral] = []
        here = np.asarray(peg_xy_in_world, dtype=float)
        if weights is not None:
            mode = points_xy_in_world[int(np.argmax(weights))]
            core = credible_radius(points_xy_in_world, weights, mode, CORE_MASS)
            if 0.0 < core <= CORE_RADIUS_FRACTION * support:
                segments += self._spiral_from(here, mode, core, pitch, speed)
                here = segments[-1].at(segments[-1].duration)[0]
        segments += self._spiral_from(here, np.asarray(start_xy_in_world, dtype=float), support, pitch, speed)
        self._segments = tuple(segments)
        self.duration = sum(s.duration for s in self._segments)

    @staticmethod
    def _spiral_from(
        here: np.ndarray, centre: np.ndarray, radius: float, pitch: float, speed: float
    ) -> list[_Line | _Spiral]:
        # Half a pitch past the radius: every point within it lies between two turns.
        config = SpiralConfig(pitch=pitch, speed=speed, mode="linear", max_radius=radius + 0.5 * pitch)
        return [_Line(here, centre, speed), _Spiral(centre, SpiralSearch(config))]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The path's point [m] and velocity [m/s] ``t`` [s] after the sweep began; at rest at its end."""
        for segment in self._segments:
            if t <= segment.duration:
                return segment.at(t)
            t -= segment.duration
        return self._segments[-1].at(self._segments[-1].duration)[0], np.zeros(2)
