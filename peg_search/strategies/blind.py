"""Blind search: follow a predefined path on the plate at the press force until the peg drops.

The path is an offset from the estimated hole p_hat (where the peg starts), as a function of time.
The FSM detects the drop (o_i); the strategy fails once its path has ended without one.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

import numpy as np

from peg_search.control.dynamics import PegKinematics
from peg_search.control.sensing import Observation
from peg_search.strategies.base import SearchAction, SearchContext, SearchStrategy

__all__ = ["PATH_END_GRACE", "BlindPathSearch"]

#: How long a path's end is held for a drop before the search fails [s].
PATH_END_GRACE = 0.5


class BlindPathSearch(SearchStrategy):
    """A strategy that presses along ``path(t)`` around the hole estimate (paper Sec. I, Fig. 1c)."""

    #: The FSM state name while following the path.
    phase: ClassVar[str]

    @abstractmethod
    def path(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Offset of {P} from p_hat [m] and its velocity [m/s] at ``time`` [s], both shape (2,)."""

    @property
    @abstractmethod
    def duration(self) -> float:
        """Time the path lasts [s]."""

    def start(self, context: SearchContext) -> None:
        """Begin the path at the estimate (where the peg was pressed)."""
        self.context = context
        self._centre = context.p_hole_estimate_in_world[:2].copy()

    def step(self, time: float, observation: Observation, kinematics: PegKinematics) -> SearchAction:
        """Press at the path's point for ``time``; fail once the path has ended."""
        t = min(time, self.duration)
        offset, velocity = self.path(t)
        command = self.context.press_at(self._centre + offset, velocity if time < self.duration else None)
        if time > self.duration + PATH_END_GRACE:
            return SearchAction(
                self.phase, command, f"{self.name} path ended after {self.duration:.1f} s without a drop"
            )
        return SearchAction(self.phase, command)
