"""A belief-keeping tilt search (``--method belief``): the paper's POMDP with its belief kept.

The paper (Wang et al., Sec. IV) collapses its belief b(v) to one displacement after one tilt and
moves there. This strategy keeps b over the hole's position on a grid
(:class:`~peg_search.strategies.belief_model.GridBelief`, uniform :math:`b_0` on the
partial-overlap annulus) and updates it with every observation: a rim push that does not tilt
(o_s), one that tilts about a fitted line (o_t), and a Move that ends without a drop (no o_i).
It chooses each push's rim angle from b (the largest probability of a tilt), moves to b's mode
when b is concentrated enough for a drop, stops there by a rule from b, and, when no drop comes,
pushes again where the peg now is. Phases: Probe (a push), Settle (pressing at the centre before a
Move), Move, and Sweep (b's support, when the pushes are spent). The models and what was measured:
``docs/belief.md``.

This module is the configuration and the state machine; the rest is split by concern:

- :mod:`~peg_search.strategies.footprint_model`: what depends on the footprints (b_0, the drop
  radius, the next push, the observations), one model for the round peg
  (:mod:`~peg_search.strategies.round_footprint`) and one for the polygons
  (:mod:`~peg_search.strategies.polygon_footprint`), over the observation models of
  :mod:`~peg_search.strategies.belief_model` and :mod:`~peg_search.strategies.polygon_model`;
- :mod:`~peg_search.strategies.tilt_detector`: a push's seat, reference pose, tilt detector and fit;
- :mod:`~peg_search.strategies.belief_move`: the Move's line and profile;
- :mod:`~peg_search.strategies.sweep`: the sweep of b's support.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from peg_search.control.calibration import tared
from peg_search.control.dynamics import PegKinematics
from peg_search.control.impedance import Command, ImpedanceGains, rotation_of, rpy_of
from peg_search.control.sensing import Observation
from peg_search.strategies.base import (
    MAX_PATH_SPEED,
    BeliefSnapshot,
    SearchAction,
    SearchContext,
    SearchStrategy,
)
from peg_search.strategies.belief_model import GridBelief, MoveObservation
from peg_search.strategies.belief_move import Move, MoveTuning, line_spread
from peg_search.strategies.blind import PATH_END_GRACE
from peg_search.strategies.footprint_model import ObservationTuning, PushResult, RimPoint, footprint_model
from peg_search.strategies.polygon_model import BoxMoveObservation
from peg_search.strategies.sweep import SweepPath
from peg_search.strategies.tilt import tilt_angle
from peg_search.strategies.tilt_detector import Push, PushTuning
from peg_search.validation import bounded, validate

__all__ = ["MOVE", "PROBE", "SETTLE", "SWEEP", "BeliefConfig", "BeliefSearch"]

#: The largest tilt of the plate's face from level that the sweep holds, as the seats measured it;
#: past it the face is the seat's error, not the plate's (a cell's plate is level to a degree or
#: two; a 5 % model error turns the compliant seat's face by 9 deg) [rad].
PLATE_TILT_LIMIT = math.radians(5.0)
#: The firmest push [N]: twice the boost's 100 N, which the realistic preset's friction needed.
MAX_PUSH_FORCE = 200.0

PROBE, SETTLE, MOVE, SWEEP = "Probe", "Settle", "Move", "Sweep"


@dataclass(frozen=True)
class BeliefConfig:
    """Parameters of the belief search (``docs/belief.md`` says how each was chosen or measured).

    The quantities a user may set; the constants measured or tuned in the simulation are grouped
    in :attr:`push`, :attr:`observation` and :attr:`move` (each documented where it is used).

    Attributes:
        force: Peak downward rim force of a push [N], at most 200 N (twice the boost's 100 N).
        ramp_time: Rim force ramp from 0 to ``force`` [s], at most 10 s.
        hold_time: Time the peak force is held; a push without a tilt takes all of it [s], at most
            10 s (twelve pushes of 10 s would fill most of the paper's 150 s).
        boost_force: Round pegs: the rim force a push ramps on to, over ``ramp_time``, once its hold
            has ended with a tilt (the extra hold) that has not grown to ``push.grown_tilt`` and
            whose line is fitted no better than ``push.fit_offset_target``: a tilt that the joints'
            friction holds to half a degree grows until its line can be fitted. ``force`` turns it
            off. Also the factor ``boost_force / force`` of ``escalate`` [N].
        max_probes: Pushes allowed per approach before the harder round or the sweep [-], at most
            1000 (a push takes about a second).
        escalate: Whether pushes that tilted nothing on an approach (``max_probes`` of them) are
            tried again from b_0 with the force raised by ``boost_force / force`` each time, up
            to 200 N, before the sweep: the joints' friction can hold the peg flat against a
            60 N push.
        grid_step: Spacing of the belief grid [m].
        n_angles: Candidate rim angles for the next push, evenly spaced from ``first_angle`` [-].
        first_angle: The first candidate angle, about {W}'s z from +x [rad].
        lapse: lambda: probability that a push's outcome contradicts the geometry [-].
        move_confidence: b's mass within the drop radius of its mode needed to Move, else push [-].
        move_speed: Peak speed of a Move [m/s], at most
            :data:`~peg_search.strategies.base.MAX_PATH_SPEED` (0.1 m/s).
        sweep_speed: Path speed of the sweep of b's support that follows when the pushes allowed
            are spent or every hypothesis is ruled out (:mod:`peg_search.strategies.sweep`),
            instead of failing; 0 fails there. The default is the blind spiral's speed at its end
            (0.8 rad/s x 20.5 mm), at which its drops are measured [m/s].
        yaw_std: A polygonal peg only: the standard deviation of the hole's yaw about the peg's,
            which the robot does not know. It widens the tilt line's likelihood and shrinks the
            drop square (``docs/shapes.md``) [rad].
        keep_belief: Whether a re-approach after Reset (``--retries``) keeps b.
        flush_seat: Whether the seat before a push holds roll and pitch with the push's gains, so
            that the face settles flush on a plate that is not level before the reference pose is
            taken (with the press's stiff gains the face stays level and rests on the plate's
            uphill rim, and settling flush during the push reads as a tilt). Round pegs only: a
            square's or a rectangle's centre may lie off its support region, where a compliant
            seat tips the peg into the hole.
        tare: Whether every command takes the free-air wrench of the approach off its feed-forward
            (:func:`~peg_search.control.calibration.tared`; no effect with a perfect model and ideal
            sensing, where it is zero, nor after the FSM's free-air calibration, which hands
            the strategy a zero wrench once it has taken the real one off every command).
        push: The push's seat, gains, detector and fit
            (:class:`~peg_search.strategies.tilt_detector.PushTuning`).
        observation: The observation models' widths, floors and rules
            (:class:`~peg_search.strategies.footprint_model.ObservationTuning`).
        move: The Move's profile and stop, and the rules that decide it
            (:class:`~peg_search.strategies.belief_move.MoveTuning`).
    """

    force: float = bounded(60.0, unit="N", low=0.0, high=MAX_PUSH_FORCE, low_open=True)
    ramp_time: float = bounded(0.1, unit="s", low=0.0, high=10.0, low_open=True)
    hold_time: float = bounded(0.6, unit="s", low=0.0, high=10.0)
    boost_force: float = bounded(100.0, unit="N", low=0.0, low_open=True)
    max_probes: int = bounded(12, low=1, high=1000, integer=True)
    escalate: bool = True
    grid_step: float = bounded(0.0003, unit="m", low=1e-5, high=0.002)
    n_angles: int = bounded(48, low=1, high=720, integer=True)
    first_angle: float = bounded(0.0, unit="rad")
    lapse: float = bounded(0.02, low=0.0, high=0.5, high_open=True)
    move_confidence: float = bounded(0.5, low=0.0, high=1.0)
    move_speed: float = bounded(0.04, unit="m/s", low=0.0, high=MAX_PATH_SPEED, low_open=True)
    sweep_speed: float = bounded(0.016, unit="m/s", low=0.0, high=MAX_PATH_SPEED)
    yaw_std: float = bounded(math.radians(1.0), unit="rad", low=0.0, high=math.radians(10.0))
    keep_belief: bool = True
    flush_seat: bool = True
    tare: bool = True
    push: PushTuning = field(default_factory=PushTuning)
    observation: ObservationTuning = field(default_factory=ObservationTuning)
    move: MoveTuning = field(default_factory=MoveTuning)

    #: Fields added after sweeps were stored: left out of a sweep's hash at their defaults.
    later_fields: ClassVar[tuple[str, ...]] = ("retilt_confidence", "yaw_std")
    #: Fields whose records enter the hash flattened, each value under its own name (as when they
    #: were this config's own fields).
    flat_fields: ClassVar[tuple[str, ...]] = ("push", "observation", "move")

    def __post_init__(self) -> None:
        validate(self)

    @property
    def push_time(self) -> float:
        """Duration of a push without a tilt, seat to release [s]."""
        return self.push.seat_time + self.ramp_time + self.hold_time + self.push.flat_release_time

    def rim_force(self, t: float, boosted: bool = False) -> float:
        """The rim force of a push ``t`` [s] after its seat ended, up to its release [N].

        ``boosted``: past the hold, the force ramps on to ``boost_force`` over ``ramp_time`` (a tilt
        still held for its fit, round pegs).
        """
        if t < 0.0:
            return 0.0
        force = self.force * min(t / self.ramp_time, 1.0)
        extra = t - self.ramp_time - self.hold_time
        if boosted and extra > 0.0 and self.boost_force > self.force:
            force += (self.boost_force - self.force) * min(extra / self.ramp_time, 1.0)
        return force


class _Sweep(NamedTuple):
    """The sweep of b's support in progress.

    Attributes:
        path: Where it presses, from its start.
        t_start: When it began [s].
        plate: The context it presses with: the plate's face, or level.
        reason: What ended the pushes.
    """

    path: SweepPath
    t_start: float
    plate: SearchContext
    reason: str


class BeliefSearch(SearchStrategy):
    """Probe, Settle and Move on a belief that keeps every observation (``docs/belief.md``).

    What depends on the footprints goes through the approach's
    :class:`~peg_search.strategies.footprint_model.FootprintModel`; a push's seat, reference and
    tilt detector are :class:`~peg_search.strategies.tilt_detector.Push`'s, a Move's profile
    :class:`~peg_search.strategies.belief_move.Move`'s.

    Args:
        config: Parameters of the pushes, the models and the Move.
    """

    name: ClassVar[str] = "belief"

    def __init__(self, config: BeliefConfig | None = None) -> None:
        self.config = self._configured = config or BeliefConfig()
        self.belief: GridBelief | None = None
        self.attempts = 0
        self._snapshot: BeliefSnapshot | None = None
        self._snapshot_of: np.ndarray | None = None  # the log-weights ``_snapshot`` was taken of
        self._mode: np.ndarray | None = None  # b's mode; None until start() (an aligned start never searches)

    # --- the interface --------------------------------------------------------------------------

    def start(self, context: SearchContext) -> None:
        """Begin from the pressed start pose; a re-approach keeps b (``keep_belief``)."""
        c = self.config = self._configured
        self.context = context
        self.attempts += 1
        centre = context.position_start_in_world[:2].copy()
        keep = c.keep_belief and self.belief is not None and self.belief.plausible(c.observation.rule_out)
        self._model = footprint_model(context, c)
        if not keep:
            self.belief = self._model.prior(centre)
            self._start_xy = centre
        self._peg_centre = centre
        self._plate = context  # the context with the orientation of the plate's face, once seen
        self._push: Push | None = None
        self._move: Move | None = None
        self._settle_until: float | None = None
        self._target: np.ndarray | None = None  # where a Move back to the start goes, else None
        self._probes = 0
        self._tilts = 0  # pushes of this approach that tilted
        self._failure: str | None = None
        self._sweep: _Sweep | None = None
        self._mode = None
        self._tilted_here = False  # whether a push from where the peg is tilted since its last Move
        gains = context.press_gains
        self._tilt_gains = dataclasses.replace(
            gains,
            stiffness_rotation=(
                c.push.rotational_stiffness,
                c.push.rotational_stiffness,
                gains.stiffness_rotation[2],
            ),
            damping_rotation_in_tool=(
                c.push.rotational_damping,
                c.push.rotational_damping,
                gains.damping_rotation_in_tool[2],
            ),
        )
        self._flush = c.flush_seat and self._model.flush_seat
        self._seat_force = max(context.press_force, c.push.seat_force) if self._flush else context.press_force
        self._seat_gains = dataclasses.replace(
            self._tilt_gains,
            damping_rotation_in_tool=(
                c.push.seat_damping,
                c.push.seat_damping,
                gains.damping_rotation_in_tool[2],
            ),
        )
        self._decide(0.0)

    def estimate(self) -> np.ndarray | None:
        """e_hat: b's mode relative to the first search start [m], once anything was observed."""
        if self._mode is None or self.belief is None or not self.belief.observations:
            return None
        return np.asarray(self._mode - self._start_xy)

    def belief_snapshot(self) -> BeliefSnapshot | None:
        """The belief on its grid, for the log: a new snapshot after each update, the same one until the next.

        :meth:`GridBelief.update` replaces the log-weights with a new array, so an unchanged b is
        one identity check; a snapshot reads b and changes nothing.
        """
        belief = self.belief
        if belief is None:
            return None
        if self._snapshot is not None and self._snapshot_of is belief.log_weight:
            return self._snapshot
        points = belief.points_xy_in_world.view()
        weights = belief.weights()
        points.flags.writeable = weights.flags.writeable = False
        revision = 0 if self._snapshot is None else self._snapshot.revision + 1
        self._snapshot, self._snapshot_of = BeliefSnapshot(revision, points, weights), belief.log_weight
        return self._snapshot

    def step(self, time: float, observation: Observation, kinematics: PegKinematics) -> SearchAction:
        """Run the push, settle or Move in progress; decide the next when it ends."""
        action = self._act(time, kinematics)
        free = self.context.wrench_free_in_world
        if not self.config.tare or free is None:
            return action
        return action._replace(command=tared(action.command, free, kinematics.rotation_peg_to_world))

    def _act(self, time: float, kinematics: PegKinematics) -> SearchAction:
        if self._failure is not None:
            return SearchAction(PROBE, self._plate.press_at(self._peg_centre), self._failure)
        if self._sweep is not None:
            return self._sweeping(time)
        if self._push is not None:
            return self._probe(time, kinematics)
        if self._settle_until is not None:
            if time < self._settle_until:
                return SearchAction(SETTLE, self._plate.press_at(self._peg_centre))
            self._settle_until = None
            self._begin_move(time, kinematics)
        return self._moving(time, kinematics)

    # --- decisions ------------------------------------------------------------------------------

    def _decide(self, time: float) -> None:
        """The next action from b: Move when b is concentrated, else push where a tilt is likeliest."""
        c, belief = self.config, self.belief
        assert belief is not None
        if not belief.plausible(c.observation.rule_out):
            self._give_up(
                f"belief empty: every hypothesis ruled out after {len(belief.observations)} observations",
                time,
                emptied=True,
            )
            return
        self._mode = self._model.drop_target(belief)
        if belief.observations:
            p_drop = self._drop_probability()
            if p_drop >= c.move_confidence or self._model.retilt(p_drop, self._tilted_here):
                self._settle_until = time + c.push.settle_time
                return
        if self._probes >= c.max_probes:
            self._give_up(f"no drop after {self._probes} pushes on this approach", time)
            return
        rim = self._model.next_push(belief, self._peg_centre, self._start_xy, self._tilted_here)
        if rim is None:  # back to the search start first
            self._target = self._start_xy.copy()
            self._settle_until = time + c.push.settle_time
            return
        self._probes += 1
        self._push = Push(rim.angle, time, rim.point_in_world)

    def _give_up(self, reason: str, time: float, emptied: bool = False) -> None:
        """Push harder, sweep b's support from where the peg is (``sweep_speed``), or fail with ``reason``.

        Pushes that tilted nothing anywhere refute the push's model, not the hypotheses they
        ruled out (the joints' friction holds the peg flat against the push's moment): the search
        starts over from b_0 with the force raised by ``boost_force / force`` (100 N, 167 N, then
        :data:`MAX_PUSH_FORCE`, from the default 60 N).
        """
        c, ctx, belief = self.config, self.context, self.belief
        assert belief is not None
        first = self._configured
        if (
            not emptied
            and self._tilts == 0
            and c.escalate
            and first.force < first.boost_force
            and c.force < MAX_PUSH_FORCE
        ):
            force = min(c.force * first.boost_force / first.force, MAX_PUSH_FORCE)
            self.config = dataclasses.replace(c, force=force)
            self.belief, self._probes = self._model.prior(self._start_xy), 0
            self._decide(time)
            return
        if c.sweep_speed <= 0.0:
            self._failure = reason
            return
        weights = None if emptied else belief.weights()
        clearance = 2.0 * (ctx.hole_radius - ctx.peg_radius)
        path = SweepPath(
            self._peg_centre, self._start_xy, belief.points_xy_in_world, weights, clearance, c.sweep_speed
        )
        tilt = tilt_angle(rotation_of(ctx.rpy_d), rotation_of(self._plate.rpy_d))
        self._sweep = _Sweep(path, time, self._plate if tilt <= PLATE_TILT_LIMIT else ctx, reason)

    def _sweeping(self, time: float) -> SearchAction:
        """Press along the sweep at the plate's orientation; fail once it has ended without a drop.

        The face's orientation the seats measured, where it lies within :data:`PLATE_TILT_LIMIT`
        of the level the search began at (a tilted plate: the FSM's Insert turns a wedged peg to
        it), else level, as the spiral presses: a model error can turn the compliant seat's face by
        degrees (9 deg at 5 % with the ideal tau_ext), and a peg dragged that tilted rides on its
        rim, whose height varies, and reads as a drop.
        """
        sweep = self._sweep
        assert sweep is not None
        t = time - sweep.t_start
        xy, velocity = sweep.path.at(t)
        command = sweep.plate.press_at(xy, velocity)
        if t > sweep.path.duration + PATH_END_GRACE:
            reason = f"{sweep.reason}, nor in a {sweep.path.duration:.0f} s sweep of b's support"
            return SearchAction(SWEEP, command, reason)
        return SearchAction(SWEEP, command)

    def _line_spread(self, start_xy: np.ndarray) -> tuple[np.ndarray, float, float]:
        """The Move's line from ``start_xy`` through b's mode, and b along it (:func:`line_spread`)."""
        assert self.belief is not None and self._mode is not None
        return line_spread(
            self.belief, self._mode, start_xy, self._model.drop_radius, self.config.move.stop_sigmas
        )

    def _drop_probability(self) -> float:
        """P(o_i) of a Move from the peg's centre through b's mode to the stop [-]."""
        assert self.belief is not None and self._mode is not None
        fine = self.belief.mass_within(self._mode, self._model.drop_radius)
        return max(fine, self._line_spread(self._peg_centre)[2])

    def _observe(self, observation: PushResult | MoveObservation | BoxMoveObservation, time: float) -> None:
        """Bayes' rule with ``observation``, then the next action."""
        assert self.belief is not None
        self.belief.update(observation)
        self._decide(time)

    # --- a push (Probe) -------------------------------------------------------------------------

    def _probe(self, time: float, kin: PegKinematics) -> SearchAction:
        c, ctx = self.config, self.context
        push = self._push
        assert push is not None
        t = time - push.t_start - c.push.seat_time
        if t >= 0.0 and not push.referenced and self._flush and push.seat_goes_on(time, c):
            # The seat goes on while the face still turns (settling flush on a plate that is not
            # level): the push starts from a face at rest.
            t = push.restart_seat(time, c.push.seat_time)
        if t < 0.0:
            push.record_seat(kin, t, c.push.seat_time)
            seat = self._plate.press_at(self._peg_centre)
            if self._flush:  # compliant roll and pitch: the face settles flush on the plate
                seat = dataclasses.replace(
                    seat,
                    gains=self._seat_gains,
                    wrench_ff_in_world=np.array([0.0, 0.0, -self._seat_force, 0.0, 0.0, 0.0]),
                )
            return SearchAction(PROBE, seat)
        if not push.referenced:
            push.take_reference()
            if self._flush:  # the face lies flush: hold the plate's orientation from now on
                self._plate = self._plate._replace(rpy_d=rpy_of(push.rotation_reference))
        rim_in_world = push.point_in_world
        if push.t_release is None:
            push.watch(t, kin, c)
        if push.t_release is None:
            release = -1.0
        else:
            duration = c.push.release_time if push.tilted else c.push.flat_release_time
            release = (t - push.t_release) / duration if duration > 0 else 1.0
        if release >= 1.0:
            self._end_push(push, time, rim_in_world)
            return self._act(time, kin)
        releasing = push.t_release is not None and push.t_release < t
        if (
            push.boosted is None
            and push.tilted
            and push.t_release is None
            and t >= c.ramp_time + c.hold_time
            and self._model.boosts
        ):
            # A tilt still small and poorly fitted when the hold ends: pushed harder. A small one
            # with a good line is the contact giving under the push, which more force would only
            # deepen.
            push.boosted = push.peak < c.push.grown_tilt and push.fit().offset_std > c.push.fit_offset_target
        boosted = bool(push.boosted)
        peak = c.rim_force(push.t_release or 0.0, boosted)
        rim_force = peak * (1.0 - release) if releasing else c.rim_force(t, boosted)
        hold = not releasing and t >= c.ramp_time
        # The centre press hands over to the rim force (and back in the release), so that it does not
        # hold the peg against tilting.
        centre_force = 0.0 if hold else self._seat_force * max(0.0, 1.0 - rim_force / c.force)
        point_in_peg = push.rotation_reference.T @ rim_in_world
        force = rim_force + centre_force
        point_in_peg = point_in_peg * (rim_force / force) if force > 0.0 else point_in_peg
        position = np.array([*self._peg_centre, ctx.position_start_in_world[2]])
        gains = self._gains_in_release(release) if releasing else self._tilt_gains
        return SearchAction(
            PROBE,
            Command(
                position,
                self._plate.rpy_d,
                gains,
                wrench_ff_in_world=np.array([0.0, 0.0, -force, 0.0, 0.0, 0.0]),
                point_ff_in_peg=point_in_peg,
            ),
        )

    def _end_push(self, push: Push, time: float, rim_in_world: np.ndarray) -> None:
        """The push's observation from its fitted line (the footprint model's), then the next action."""
        self._push = None
        centre = push.position_reference[:2].copy()
        line = push.fit() if push.tilted else None
        observation = self._model.push_observation(
            centre, RimPoint(push.angle, rim_in_world), line, push.peak
        )
        self._tilts += observation.tilted
        self._tilted_here = self._tilted_here or observation.tilted
        self._observe(observation, time)
        if observation.tilted and self._push is not None:
            # After a tilt the peg needs time to sit flat again before the next reference pose.
            self._push.t_start += self.config.push.settle_time

    def _gains_in_release(self, progress: float) -> ImpedanceGains:
        """Roll and pitch gains back from the push's to the press's, geometrically (as tilt's)."""
        return self._tilt_gains.rotation_towards(self.context.press_gains, progress)

    # --- Move -----------------------------------------------------------------------------------

    def _begin_move(self, time: float, kin: PegKinematics) -> None:
        """A line from the peg through b's mode; the stop is past the mode by b's spread along it."""
        c = self.config
        assert self._mode is not None
        start = kin.position_peg_in_world[:2].copy()
        if self._target is not None:  # back to the search start: a straight line to it
            offset = self._target - start
            stop = float(np.linalg.norm(offset))
            direction = offset / max(stop, 1e-9)
            self._target = None
        else:
            direction, spread, _ = self._line_spread(start)
            stop = float((self._mode - start) @ direction) + c.move.stop_sigmas * spread
        self._move = Move.along(time, start, direction, stop, c.move.lead, c.move_speed, c.move.move_accel)

    def _moving(self, time: float, kin: PegKinematics) -> SearchAction:
        move = self._move
        assert move is not None
        xy = kin.position_peg_in_world[:2]
        move.track(time, xy)
        if move.t_stopped is not None:
            if time - move.t_stopped >= self.config.move.dwell_time:
                self._move = None
                self._peg_centre = xy.copy()
                self._tilted_here = False
                self._observe(self._model.move_observation(np.array(move.path)), time)
                return self._act(time, kin)
            return SearchAction(MOVE, self._plate.press_at(move.held_target()))
        target, velocity = move.command_at(time)
        return SearchAction(MOVE, self._plate.press_at(target, velocity))
