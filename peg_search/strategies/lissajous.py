"""A Lissajous blind search (the paper's Fig. 1c): a dense Lissajous figure on the plate.

.. math:: x = A \\sin(a\\,\\omega t), \\qquad y = A \\sin(b\\,\\omega t)

about the hole estimate, with coprime a, b = a + 1 (a closed curve through the centre). The default
A = 15.5 mm covers the paper's displacements (up to 15 mm) and a = 40 leaves no point of the disc
farther than 0.42 mm from the curve, under the 0.5 mm radial clearance, so the curve cannot miss the
hole. It is traversed at a constant mean path speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from peg_search.errors import InvalidParameterError
from peg_search.strategies.base import MAX_PATH_SPEED
from peg_search.strategies.blind import BlindPathSearch
from peg_search.validation import bounded, validate

__all__ = ["LissajousConfig", "LissajousSearch", "lissajous_cycle_length"]


@dataclass(frozen=True)
class LissajousConfig:
    """Parameters of the Lissajous search.

    Attributes:
        amplitude: A, half-width of the square the curve fills [m].
        frequency_a: a, the x frequency in cycles per period [-].
        frequency_b: b, the y frequency in cycles per period [-] (coprime with a).
        speed: Mean path speed [m/s], at most :data:`~peg_search.strategies.base.MAX_PATH_SPEED`
            (0.1 m/s, which the 50 Hz FSM still samples finer than twice the clearance).
        cycles: Number of periods before the search gives up [-].
    """

    amplitude: float = bounded(0.0155, unit="m", low=0.0, low_open=True)
    frequency_a: int = bounded(40, low=1, integer=True)
    frequency_b: int = bounded(41, low=1, integer=True)
    speed: float = bounded(0.02, unit="m/s", low=0.0, high=MAX_PATH_SPEED, low_open=True)
    cycles: float = bounded(1.0, low=0.0, low_open=True)

    def __post_init__(self) -> None:
        validate(self)
        if math.gcd(self.frequency_a, self.frequency_b) != 1:
            raise InvalidParameterError(
                "frequency_b", self.frequency_b, f"an integer coprime with {self.frequency_a}"
            )


def lissajous_cycle_length(config: LissajousConfig, samples: int = 200_000) -> float:
    """Length of one period of the curve [m], by summing a fine polyline."""
    tau = np.linspace(0.0, 2.0 * math.pi, samples)
    a, b, amp = config.frequency_a, config.frequency_b, config.amplitude
    x, y = amp * np.sin(a * tau), amp * np.sin(b * tau)
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


class LissajousSearch(BlindPathSearch):
    """Blind Lissajous search about the hole estimate at the press force."""

    name: ClassVar[str] = "lissajous"
    phase: ClassVar[str] = "Lissajous"

    def __init__(self, config: LissajousConfig | None = None) -> None:
        self.config = config or LissajousConfig()

    @cached_property
    def omega(self) -> float:
        """Rate of the curve parameter that gives the mean path speed [rad/s]."""
        return 2.0 * math.pi * self.config.speed / lissajous_cycle_length(self.config)

    @property
    def duration(self) -> float:
        """Time of ``cycles`` periods [s]."""
        return self.config.cycles * 2.0 * math.pi / self.omega

    def path(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Offset (A sin a w t, A sin b w t) [m] and its velocity [m/s]."""
        c, w = self.config, self.omega
        ta, tb = c.frequency_a * w * time, c.frequency_b * w * time
        offset = c.amplitude * np.array([math.sin(ta), math.sin(tb)])
        velocity = c.amplitude * w * np.array([c.frequency_a * math.cos(ta), c.frequency_b * math.cos(tb)])
        return offset, velocity
