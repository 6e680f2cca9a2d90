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
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Generic, NamedTuple, Protocol, TypeVar

import numpy as np

from peg_search.strategies.base import SearchContext
from peg_search.strategies.belief_model import GridBelief, MoveObservation, Observation, TiltLine
from peg_search.strategies.polygon_model import BoxMoveObservation
from peg_search.validation import bounded, validate

if TYPE_CHECKING:
    from peg_search.strategies.belief import BeliefConfig

__all__ = ["FootprintModel", "ObservationTuning", "PushResult", "RimPoint", "footprint_model"]

B = TypeVar("B", bound=GridBelief)


@dataclass(frozen=True)
class ObservationTuning:
    """The observation models' widths, floors and rules: constants measured or tuned in the simulation.

    Not knobs: each value was measured, tuned on the paper's grid or chosen, as the section of
    ``docs/belief.md`` in brackets says ("The observation models" unless named). They enter a
    sweep's experiment hash under their own names. The lapse rate, the one a user may want to
    widen, is :class:`~peg_search.strategies.belief.BeliefConfig`'s.

    Attributes:
        refine_step: Spacing of the fine grid the mode is found on [m].
        tilt_margin: s_0: how far past the chord a rim point must be for a tilt to be seen [m]
            (measured: the s whose tilt the detector confirms within the push's 0.7 s).
        tilt_width: w: width of the tilt probability's step [m] (chosen).
        angle_floor: Floor of the tilt line's normal angle standard deviation [rad] (tuned;
            "The likelihoods against the simulation": 0.18 deg rms measured).
        offset_floor: Floor of the tilt line's offset standard deviation [m] (the same: 0.049 mm
            rms measured).
        offset_bias: Measured chord offset minus the two-circle model's [m] (measured with the 15 N
            push at 1 mm clearance, "The observation models"; the later check over 16
            displacements gave -0.033 mm mean, "The likelihoods against the simulation").
        outlier: Floor of the tilt line's Gaussian likelihood, for a fit gone wrong [-] (chosen: one
            fit costs at most log(1e-3) and cannot empty b alone).
        drop_fraction: rho / (R - r): the peg drops once its centre passes within this fraction of
            the nominal radial clearance of the hole's centre [-] ("A Move without a drop").
        drop_width: w of the no-drop likelihood [m] (the same).
        miss: mu: probability that the peg passes within ``drop_radius`` without dropping [-] (the
            same).
        rule_out: A hypothesis whose log-likelihood falls below this is ruled out; when all are,
            the pushes end [-] (chosen: e^-20 of the largest weight).
        pivot_angle: Round pegs: a tilted line within ``tilt_margin`` of the pushed rim point whose
            normal is within this of the pushed radius is a pivot about the point, not a chord
            (o_s); any line within half the margin is [rad] ("The pivot rule").
        max_offset_std: Round pegs: a tilt whose line's offset deviation is still above this when
            the push ends, and that never reached ``PushTuning.grown_tilt``, may be none: the face
            turned by a fraction of a degree about no line (settling on a plate that is not level,
            the joints' friction giving way), or a small tilt into the hole. It is weighed as o_s
            with ``unfounded_weight`` and as o_t with the rest [m] ("A rotation about no line":
            the realistic preset's confirmed tilts).
        unfounded_weight: See ``max_offset_std`` [-].
    """

    refine_step: float = bounded(0.00002, unit="m", low=1e-6, high=0.001)
    tilt_margin: float = bounded(0.0012, unit="m")
    tilt_width: float = bounded(0.0003, unit="m", low=0.0, low_open=True)
    angle_floor: float = bounded(math.radians(0.3), unit="rad", low=0.0, low_open=True)
    offset_floor: float = bounded(0.00008, unit="m", low=0.0, low_open=True)
    offset_bias: float = bounded(-0.00005, unit="m")
    outlier: float = bounded(1e-3, low=0.0, high=1.0)
    drop_fraction: float = bounded(0.6, low=0.0, high=1.0, low_open=True)
    drop_width: float = bounded(0.00005, unit="m", low=0.0, low_open=True)
    miss: float = bounded(0.05, low=0.0, high=1.0, low_open=True, high_open=True)
    rule_out: float = bounded(-20.0, high=0.0, high_open=True)
    pivot_angle: float = bounded(math.radians(15.0), unit="rad", low=0.0, high=math.pi)
    max_offset_std: float = bounded(0.001, unit="m", low=0.0, low_open=True)
    unfounded_weight: float = bounded(0.5, low=0.0, high=1.0, high_open=True)

    def __post_init__(self) -> None:
        validate(self)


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
        return self.move_type(
            path_xy_in_world, self.drop_radius, c.observation.drop_width, c.observation.miss
        )

    def _push_terms(self) -> tuple[float, float, float, float, float, float, float]:
        """The push likelihood's terms shared by every shape: s_0, w, lambda, the floors, beta, epsilon."""
        c = self.config
        return (
            c.observation.tilt_margin,
            c.observation.tilt_width,
            c.lapse,
            c.observation.angle_floor,
            c.observation.offset_floor,
            c.observation.offset_bias,
            c.observation.outlier,
        )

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
