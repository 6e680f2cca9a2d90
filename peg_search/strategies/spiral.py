"""The paper's baseline: a blind Archimedean spiral on the plate (Sec. VI-B, the Spiral state).

The spiral :math:`\\rho = b\\varphi` with pitch :math:`p = 2\\pi b` (the radial gap between turns)
starts at the hole estimate. With p below the diametral clearance, the peg's centre passes within
p/2 of every point, so it cannot step over the hole: the peg drops once its centre is within the
radial clearance of the hole's. The spiral is traversed at constant angular speed by default (time
to reach a radius grows linearly with it; see ``docs/baselines.md``) or at constant linear speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from peg_search.strategies.base import MAX_PATH_SPEED, SceneGeometry
from peg_search.strategies.blind import BlindPathSearch
from peg_search.validation import Bound, bounded, validate

__all__ = ["SpiralConfig", "SpiralSearch", "spiral_angle", "spiral_arc_length"]


@dataclass(frozen=True)
class SpiralConfig:
    """Parameters of the spiral search.

    Attributes:
        pitch: Radial distance between successive turns [m] (below the diametral clearance).
        speed: Angular speed [rad/s] with ``mode="angular"``, linear speed [m/s] with ``"linear"``;
            the path's speed at ``max_radius`` at most
            :data:`~peg_search.strategies.base.MAX_PATH_SPEED` (0.1 m/s: at most 4.88 rad/s at the
            default 20.5 mm), which the 50 Hz FSM still samples finer than twice the clearance.
        mode: ``"angular"`` (constant angular speed) or ``"linear"`` (constant path speed).
        max_radius: The spiral ends at this radius [m].
    """

    pitch: float = bounded(0.0008, unit="m", low=0.0, low_open=True)
    speed: float = bounded(0.8, unit="rad/s or m/s", low=0.0, low_open=True)
    mode: Literal["angular", "linear"] = bounded("angular", choices=("angular", "linear"))
    max_radius: float = bounded(0.0205, unit="m", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        validate(self)
        angular = self.mode == "angular"
        high = MAX_PATH_SPEED / self.max_radius if angular else MAX_PATH_SPEED
        note = f"the path at most {MAX_PATH_SPEED * 1e3:g} mm/s" + (
            f" at the spiral's end, {self.max_radius * 1e3:g} mm out" if angular else ""
        )
        Bound(unit="rad/s" if angular else "m/s", low=0.0, high=high, low_open=True, note=note).check(
            "speed", self.speed, SpiralConfig
        )

    def validate_for(self, scene: SceneGeometry) -> None:
        """Refuse a pitch that is not below the diametral clearance: the peg could step over the hole."""
        if self.pitch >= scene.clearance:
            bound = Bound(
                unit="m",
                low=0.0,
                high=scene.clearance,
                low_open=True,
                high_open=True,
                note="below the clearance",
            )
            bound.check("pitch", self.pitch, SpiralConfig)

    @property
    def b(self) -> float:
        """Spiral constant b = pitch / 2 pi [m/rad]."""
        return self.pitch / (2.0 * math.pi)

    def time_to_radius(self, radius: float) -> float:
        """Time the spiral takes from its centre to ``radius`` [s]."""
        angle = radius / self.b
        if self.mode == "angular":
            return angle / self.speed
        return spiral_arc_length(self.b, angle) / self.speed


def spiral_arc_length(b: float, angle: float) -> float:
    """Arc length of rho = b phi from phi = 0 to ``angle`` [m].

    .. math:: s(\\varphi) = \\tfrac{b}{2}\\left(\\varphi\\sqrt{1+\\varphi^2} + \\operatorname{asinh}\\varphi\\right)
    """
    return 0.5 * b * (angle * math.sqrt(1.0 + angle * angle) + math.asinh(angle))


def spiral_angle(config: SpiralConfig, time: float) -> float:
    """Spiral angle phi at ``time`` [rad]; for constant linear speed, s(phi) = v t by Newton's method."""
    if config.mode == "angular":
        return config.speed * time
    target = config.speed * time
    angle = math.sqrt(2.0 * target / config.b)  # s ~ b phi^2 / 2 for large phi
    for _ in range(30):
        error = spiral_arc_length(config.b, angle) - target
        slope = config.b * math.sqrt(1.0 + angle * angle)  # ds/dphi
        angle -= error / slope
        if abs(error) < 1e-12:
            break
    return max(angle, 0.0)


class SpiralSearch(BlindPathSearch):
    """Blind Archimedean spiral about the hole estimate at the press force."""

    name: ClassVar[str] = "spiral"
    phase: ClassVar[str] = "Spiral"

    def __init__(self, config: SpiralConfig | None = None) -> None:
        self.config = config or SpiralConfig()

    @property
    def duration(self) -> float:
        """Time to reach ``max_radius`` [s]."""
        return self.config.time_to_radius(self.config.max_radius)

    def path(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Offset b phi (cos phi, sin phi) [m] and its velocity [m/s]."""
        c = self.config
        phi = spiral_angle(c, time)
        rate = c.speed if c.mode == "angular" else c.speed / (c.b * math.sqrt(1.0 + phi * phi))
        cos, sin = math.cos(phi), math.sin(phi)
        offset = c.b * phi * np.array([cos, sin])
        velocity = c.b * rate * np.array([cos - phi * sin, sin + phi * cos])
        return offset, velocity
