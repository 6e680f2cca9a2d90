"""What ``--method belief`` does differently for each footprint: one interface, a model a shape.

The belief search (:mod:`peg_search.strategies.belief`) runs the same pushes, Moves and updates
for every peg; what depends on the peg's and the hole's footprints goes through a
:class:`FootprintModel`, made once per approach by :func:`footprint_model`:

- b_0 and its grid (:meth:`FootprintModel.prior`), the drop radius rho and where a Move aims;
- where to push next (:meth:`FootprintModel.next_push`), and what a push saw
  (:meth:`FootprintModel.push_observation`: o_s or o_t about the fitted line) or a Move
  (:meth:`FootprintModel.move_observation`);
- whether the compliant flush seat and the boost of a held tilt apply, and the retilt rule.

The round peg's model is :class:`~peg_search.strategies.round_footprint.RoundFootprint`, the
polygons' (square, rectangle) :class:`~peg_search.strategies.polygon_footprint.PolygonFootprint`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar, Generic, NamedTuple, Protocol, TypeVar

import numpy as np

from peg_search.strategies.base import SearchContext
from peg_search.strategies.belief_model import GridBelief, MoveObservation, Observation, TiltLine
from peg_search.strategies.polygon_model import BoxMoveObservation

if TYPE_CHECKING:
    from peg_search.strategies.belief import BeliefConfig

__all__ = ["FootprintModel", "PushResult", "RimPoint", "footprint_model"]

B = TypeVar("B", bound=GridBelief)


class RimPoint(NamedTuple):
    """Where a push presses: a point of the peg's boundary.

    Attributes:
        angle: Its direction from the peg's centre about {W}'s z [rad].
        point_in_world: The point relative to the peg's centre, in {W}'s axes [m], shape (3,).
    """

    angle: float
    point_in_world: np.ndarray


class PushResult(Observation, Protocol):
    """A push's observation: o_s or o_t, with its likelihood."""

    @property
    def tilted(self) -> bool:
        """Whether this was o_t."""


class FootprintModel(ABC, Generic[B]):
    """The shape-specific part of the belief search, for one peg over its hole.

    Made for one approach from its context and the search's configuration (its model and
    geometry fields; an escalation raises the force only, which no model reads).

    Args:
        context: The approach's context (the footprints, the radii).
        config: The belief search's parameters.
        drop_radius: rho: the peg drops once its centre passes within this of the hole's [m].

    Attributes:
        flush_seat: Whether the compliant flush seat may be used (``BeliefConfig.flush_seat``).
        boosts: Whether a tilt held small and poorly fitted is pushed harder (``boost_force``).
        move_type: The observation of a Move that ended without a drop.
    """

    flush_seat: ClassVar[bool]
    boosts: ClassVar[bool]
    move_type: ClassVar[type[MoveObservation] | type[BoxMoveObservation]]

    def __init__(self, context: SearchContext, config: BeliefConfig, drop_radius: float) -> None:
        self.context, self.config, self.drop_radius = context, config, drop_radius

    @abstractmethod
    def prior(self, centre_xy_in_world: np.ndarray) -> B:
        """b_0 about the search start ``centre_xy_in_world`` [m]: uniform where the peg overlaps the hole partly."""

    @abstractmethod
    def drop_target(self, belief: B) -> np.ndarray:
        """Where a Move aims, from b [m], shape (2,)."""

    @abstractmethod
    def next_push(
        self, belief: B, peg_centre_xy_in_world: np.ndarray, start_xy_in_world: np.ndarray, tilted_here: bool
    ) -> RimPoint | None:
        """Where to push next from the peg's centre; None: go back to the search start first.

        ``tilted_here``: whether a push from where the peg is tilted since its last Move.
        """

    @abstractmethod
    def push_observation(
        self, centre_xy_in_world: np.ndarray, push: RimPoint, line: TiltLine | None, peak: float
    ) -> PushResult:
        """What a push at ``push`` from the reference centre [m] saw, from its fitted line and peak tilt [rad].

        ``line`` is None where the push did not tilt (o_s); a line that the model reads as no
        chord makes o_s too.
        """

    @abstractmethod
    def retilt(self, p_drop: float, tilted_here: bool) -> bool:
        """Whether a Move with P(o_i) ``p_drop`` [-] below ``move_confidence`` is still worth it."""

    def move_observation(self, path_xy_in_world: np.ndarray) -> MoveObservation | BoxMoveObservation:
        """A Move along ``path_xy_in_world`` [m], shape (m, 2), that ended without a drop."""
        c = self.config
        return self.move_type(path_xy_in_world, self.drop_radius, c.drop_width, c.miss)

    def _push_terms(self) -> tuple[float, float, float, float, float, float, float]:
        """The push likelihood's terms shared by every shape: s_0, w, lambda, the floors, beta, epsilon."""
        c = self.config
        return (c.tilt_margin, c.tilt_width, c.lapse, c.angle_floor, c.offset_floor, c.offset_bias, c.outlier)

    @staticmethod
    def _inside(line: TiltLine, push: RimPoint) -> float:
        """How far inside the pushed point the line lies, along its normal [m] (negative: beyond it)."""
        normal = np.array([math.cos(line.normal_angle), math.sin(line.normal_angle)])
        return float(push.point_in_world[:2] @ normal) - line.offset


def footprint_model(context: SearchContext, config: BeliefConfig) -> FootprintModel[Any]:
    """The model of the context's footprints: a polygon's where both are given and not round."""
    from peg_search.strategies.polygon_footprint import PolygonFootprint
    from peg_search.strategies.round_footprint import RoundFootprint

    peg, hole = context.peg_footprint, context.hole_footprint
    if peg is None or hole is None or peg.shape == "round":
        return RoundFootprint(context, config)
    return PolygonFootprint(context, config, peg, hole)
