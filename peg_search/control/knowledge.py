"""What the robot is told before a trial: one frozen value, and nothing of the true world in it.

The FSM, its search strategy and the strategy config's check against the scene are built from a
:class:`RobotKnowledge` alone (and the robot's own model of its arm): the nominal geometry of peg
and hole, the rough estimate p_hat of the hole, the start pose, and the robot's own settings. It
holds no true pose: not where the hole is, nor its tilt, yaw or height error, nor any other
condition of the world. It is built in one place, :func:`peg_search.experiment.trial.robot_knowledge`,
the only code that knows both sides; ``tests/test_honesty.py`` checks that two worlds that differ
only in the true hole hand the robot the same knowledge.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from peg_search.control.fsm import FsmConfig
from peg_search.shapes import Footprint

__all__ = ["NominalGeometry", "RobotKnowledge"]


@dataclass(frozen=True)
class NominalGeometry:
    """Peg and hole as designed: their shape, sizes, clearance and depth, not where the hole is.

    It is what a strategy config's ``validate_for`` receives
    (:class:`peg_search.strategies.base.SceneGeometry`).

    Attributes:
        peg_shape: The peg's cross-section: ``round``, ``square`` or ``rect``.
        peg_radius: The peg's radius, or a square or rectangular peg's inscribed one (its least
            half width) [m].
        hole_radius: The hole's radius, or its inscribed one [m].
        clearance: Diametral clearance, hole width minus peg width [m].
        hole_depth: Depth of the hole from the plate's top to its bottom [m].
        peg_footprint: The peg's cross-section (:mod:`peg_search.shapes`); None for the round peg
            of ``peg_radius``.
        hole_footprint: The hole's cross-section; None for the round hole of ``hole_radius``.
    """

    peg_shape: str
    peg_radius: float
    hole_radius: float
    clearance: float
    hole_depth: float
    peg_footprint: Footprint | None = None
    hole_footprint: Footprint | None = None


@dataclass(frozen=True)
class RobotKnowledge:
    """Everything the robot's decision code is given for one trial.

    Attributes:
        method: The search strategy's registry name.
        strategy: The strategy's config, or None for its defaults.
        fsm: The FSM's parameters.
        geometry: The nominal geometry of peg and hole.
        p_hole_estimate_in_world: The rough estimate p_hat of {H}'s origin in {W} [m], (3,),
            read-only.
        position_start_in_world: {P} at the start, above p_hat [m], (3,), read-only.
    """

    method: str
    strategy: Any
    fsm: FsmConfig
    geometry: NominalGeometry
    p_hole_estimate_in_world: np.ndarray
    position_start_in_world: np.ndarray

    def __post_init__(self) -> None:
        for name in ("p_hole_estimate_in_world", "position_start_in_world"):
            value = np.array(getattr(self, name), dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
