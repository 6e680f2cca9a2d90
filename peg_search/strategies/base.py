"""The one interface every search strategy implements, and what a strategy may know.

A strategy runs the search phase of the FSM (paper Sec. V: Tilt and Move for the paper's method,
Spiral for the baseline). It sees exactly what the robot sees: the proprioceptive
:class:`~peg_search.control.sensing.Observation`, forward kinematics of q (:class:`PegKinematics`), and the
:class:`SearchContext` (the rough hole estimate, the nominal geometry and where contact was made).
It never receives the simulator or the true hole pose; ``tests/test_honesty.py`` checks this.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple, Protocol

import numpy as np

from peg_search.control.dynamics import PegKinematics
from peg_search.control.impedance import Command, ImpedanceGains
from peg_search.control.sensing import Observation
from peg_search.shapes import Footprint

__all__ = [
    "MAX_PATH_SPEED",
    "BeliefSnapshot",
    "SceneGeometry",
    "SearchAction",
    "SearchContext",
    "SearchStrategy",
]

#: The fastest a strategy may drag the peg over the plate [m/s]: at 0.1 m/s the 50 Hz FSM moves
#: its set point 2 mm a tick, twice the paper's clearance, so a path sampled that coarsely no
#: longer passes near each of its points; it is six times the default spiral's speed at its end
#: (0.8 rad/s x 20.5 mm) and five times the Lissajous default.
MAX_PATH_SPEED = 0.1


class SceneGeometry(Protocol):
    """The nominal geometry a strategy's config is checked against, in its ``validate_for``.

    What is passed is what the robot is told (:class:`peg_search.control.knowledge.NominalGeometry`),
    never the scene's config: no true pose of the hole. A square or rectangular peg's radii are the
    inscribed ones.
    """

    @property
    def peg_radius(self) -> float:
        """Peg radius [m]."""

    @property
    def hole_radius(self) -> float:
        """Hole radius [m]."""

    @property
    def clearance(self) -> float:
        """Diametral clearance [m]."""

    @property
    def peg_shape(self) -> str:
        """The peg's cross-section: ``round``, ``square`` or ``rect`` (:mod:`peg_search.shapes`)."""


class SearchContext(NamedTuple):
    """What the robot knows when its search begins.

    Attributes:
        p_hole_estimate_in_world: The rough estimate p_hat of {H}'s origin in {W} [m].
        peg_radius: Nominal peg radius [m].
        hole_radius: Nominal hole radius [m].
        position_start_in_world: Origin of {P} in {W} when the search began (peg pressed) [m].
        rpy_d: Orientation to hold, roll-pitch-yaw of {P} in {W} [rad].
        press_force: Downward force held on the plate during the search [N].
        press_gains: Impedance gains for pressing: no vertical stiffness, the force does it.
        peg_footprint: The peg's nominal cross-section (:mod:`peg_search.shapes`); None: the round
            peg of ``peg_radius``.
        hole_footprint: The hole's nominal cross-section; None: the round hole of ``hole_radius``.
        wrench_free_in_world: The mean external wrench at {P} estimated from tau_ext in free air
            during the approach (force [N], moment [N m], in {W}), each component within three
            standard errors of zero set to zero (noise): zero for a perfect model and ideal
            sensing, else what the model's error looks like as an external wrench; None if the
            approach had no free-air readings.
    """

    p_hole_estimate_in_world: np.ndarray
    peg_radius: float
    hole_radius: float
    position_start_in_world: np.ndarray
    rpy_d: np.ndarray
    press_force: float
    press_gains: ImpedanceGains
    peg_footprint: Footprint | None = None
    hole_footprint: Footprint | None = None
    wrench_free_in_world: np.ndarray | None = None

    def press_at(self, xy_in_world: np.ndarray, velocity_xy: np.ndarray | None = None) -> Command:
        """A command that holds {P} at a horizontal position while pressing down."""
        position = np.array([xy_in_world[0], xy_in_world[1], self.position_start_in_world[2]])
        twist = np.zeros(6)
        if velocity_xy is not None:
            twist[:2] = velocity_xy
        return Command(
            position,
            self.rpy_d,
            self.press_gains,
            twist_d_in_world=twist,
            wrench_ff_in_world=np.array([0.0, 0.0, -self.press_force, 0.0, 0.0, 0.0]),
        )


class SearchAction(NamedTuple):
    """A strategy's answer at one 50 Hz tick.

    Attributes:
        phase: Name of the FSM state the strategy is in (e.g. ``"Tilt"``, ``"Move"``, ``"Spiral"``).
        command: The impedance command until the next tick.
        failure: None while searching; the reason when the strategy gives up.
    """

    phase: str
    command: Command
    failure: str | None = None


class BeliefSnapshot(NamedTuple):
    """A strategy's belief b(h) over the hole's position at one moment, for the trial's log.

    Attributes:
        revision: Counts the belief's changes; the same number while b is unchanged [-].
        points_xy_in_world: The hypotheses h, hole centres in {W}'s horizontal plane [m], (n, 2),
            read-only.
        weights: b(h), normalised to sum 1 [-], (n,), read-only.
    """

    revision: int
    points_xy_in_world: np.ndarray
    weights: np.ndarray


class SearchStrategy(ABC):
    """A search strategy: started once per trial, then stepped at the FSM's rate.

    The FSM itself detects the drop into the hole (observation o_i) and moves on to Insert, so a
    strategy only decides how to move while searching, and when to give up.
    """

    #: Registry name, e.g. ``"tilt"``.
    name: ClassVar[str]

    @abstractmethod
    def start(self, context: SearchContext) -> None:
        """Begin a search from the pressed start pose."""

    @abstractmethod
    def step(self, time: float, observation: Observation, kinematics: PegKinematics) -> SearchAction:
        """Decide the command at ``time`` [s] since the search began."""

    def estimate(self) -> np.ndarray | None:
        """The estimated displacement e_hat of the hole from the peg [m], if the strategy makes one."""
        return None

    def belief_snapshot(self) -> BeliefSnapshot | None:
        """The belief b(h) now, if the strategy keeps one (None otherwise).

        Called by the trial's runner after every 50 Hz tick, to log b whenever its ``revision``
        changes, so a call while b is unchanged must be cheap and must not alter what the
        strategy decides.
        """
        return None
