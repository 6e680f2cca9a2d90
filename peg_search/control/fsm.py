"""The 50 Hz finite-state machine of the paper (Sec. V, Fig. 3) over the impedance law.

States: Approach -> search (the strategy's phases: Tilt and Move, or Spiral, ...) -> Insert ->
Finish, with Fail on any failure and Reset (back to the start, then Approach) only while retries
remain (default 0, as in the paper). Every transition reads only the proprioceptive observation
(q, dq, tau_ext) through forward kinematics and the wrench that tau_ext implies.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from peg_search.control.calibration import FreeAirCalibration, FreeAirCalibrator
from peg_search.control.dynamics import Dynamics, PegKinematics
from peg_search.control.impedance import PEG_DOWN_RPY, Command, ImpedanceGains
from peg_search.control.sensing import Observation, estimate_wrench
from peg_search.shapes import Footprint
from peg_search.strategies.base import SearchContext, SearchStrategy
from peg_search.validation import bounded, validate

__all__ = ["FsmConfig", "InsertionFsm", "Outcome", "State"]


class State(StrEnum):
    """The FSM's own states.

    Any other state name is a phase of the search strategy (Tilt, Move, Spiral, ...), which the FSM
    treats as search.
    """

    APPROACH = "Approach"
    INSERT = "Insert"
    FINISH = "Finish"
    FAIL = "Fail"
    RESET = "Reset"


class Outcome(StrEnum):
    """How a trial ended."""

    SUCCESS = "success"
    FAIL = "fail"
    TIMEOUT = "timeout"
    DIVERGED = "diverged"
    ERROR = "error"


#: Contact with noisy sensors is only looked for below this height above the reference height (the
#: estimate's before the plate was touched, the measured surface's after), and the arm is taken as
#: in free air above it: the highest the robot assumes the plate's top to lie above the estimate [m].
FREE_AIR_HEIGHT = 0.01
#: Ticks averaged for contact with noisy sensors [-].
CONTACT_WINDOW = 5

#: Gains away from contact: stiff in every direction.
FREE_GAINS = ImpedanceGains()
#: Gains while pressing on the plate: no vertical stiffness (the feed-forward force presses).
PRESS_GAINS = ImpedanceGains(stiffness_translation=(2000.0, 2000.0, 0.0))
#: Insert counts as going deeper once {P} has sunk this much past its deepest so far: a wedged
#: peg creeps by a tenth of a millimetre a second, a free one sinks 30 mm in 0.4 s [m].
INSERT_PROGRESS = 0.0005
#: Search ticks before a drop whose highest {P} is the plate's top where the peg dropped (0.3 s at
#: 50 Hz: a level peg pressed at 5 N sinks into the hole over some 0.15 s before the drop's
#: threshold, and a Move at 40 mm/s down a 3 deg slope descends 0.6 mm over the window, within
#: the 1 mm between the FSM's own depth margin and the truth's) [-].
LOCAL_SURFACE_TICKS = 15
#: Insert's depth counts from the plate's top where the peg dropped instead of where the Approach
#: found it when the two differ by more than this: a plate that is not level (3 deg over 15 mm:
#: 0.8 mm). On a level plate they agree to micrometres, and the realistic preset's 0.5 deg gives at
#: most 0.13 mm over the grid, so that neither changes [m].
LOCAL_SURFACE_TOLERANCE = 0.0002
#: Gains while inserting: laterally compliant so that the hole's wall can centre the peg.
INSERT_GAINS = ImpedanceGains(
    stiffness_translation=(300.0, 300.0, 0.0), damping_translation=(60.0, 60.0, 120.0)
)


@dataclass(frozen=True)
class FsmConfig:
    """Parameters of the FSM's own states (the search's are the strategy's).

    Attributes:
        approach_speed: Descent speed of x_d in Approach [m/s].
        contact_force: Upward force at {P}, estimated from tau_ext, that counts as contact [N].
        press_force: Downward force held on the plate while searching (paper: 5 N) [N].
        settle_time: Time pressing after contact before the search starts [s].
        drop_depth: o_i: {P} this far below the measured surface's height means the peg dropped into
            the hole [m].
        insert_force: Downward force during Insert [N].
        noise_margin: o_i needs the drop to exceed ``drop_depth`` plus this many standard deviations
            of {P}'s height as seen while settling after contact (zero without sensor noise) [-].
        insert_margin: Fully inserted means {P} within this of the nominal hole depth [m].
        insert_timeout: Fail if Insert lasts longer than this [s].
        retries: Resets allowed after a failure (paper: 0) [-], at most 100 (every reset searches
            again within the same time limit).
        reset_time: Time to lift back to the start in Reset [s].
        surface_range: How far below the estimate's height the Approach looks for the plate by
            contact [m] (the guarded move: :meth:`InsertionFsm._approach`). A contact no lower than
            this is the plate's top; {P} past it untouched is inside the hole (the plate, assumed
            within this range, was not there to stop it), and its next contact is the hole's
            bottom, which must lie at most :data:`FREE_AIR_HEIGHT` plus ``insert_margin`` above
            the estimate less the nominal depth; nothing by the range's end less the depth and
            ``insert_margin`` fails the trial (no surface). Default 15 mm: several times the few
            millimetres a camera or a taught point is off in height, and, with the 10 mm above the
            estimate that the robot takes as free air and the 2 mm margin, less than the 30 mm
            nominal depth, so that a contact in the range can never be the bottom of a hole whose
            top lies in it (a hole shallower than the range plus 12 mm loses that guarantee for an
            aligned start only).
        free_gains: Impedance gains away from contact.
        press_gains: Impedance gains while pressing on the plate.
        insert_gains: Impedance gains during Insert.
        insert_stall_time: An Insert that has gone no deeper for this long backs out (an upward
            ``insert_force`` for ``insert_backout_time``) and presses on at the orientation the
            search last held (where the strategy measured the plate's face, as ``belief``'s flush
            seat does; the others hold the peg level), once: the level peg wedges in a tilted hole
            where the clearance no longer covers the tilt, some 20 mm deep at 3 deg and 1 mm.
            Longer than any Insert of the committed sweeps (0.5 s at most), so that none of them
            reaches it [s].
        insert_backout_time: See ``insert_stall_time`` [s].
    """

    approach_speed: float = bounded(0.01, unit="m/s", low=0.0, low_open=True)
    contact_force: float = bounded(2.0, unit="N", low=0.0, low_open=True)
    press_force: float = bounded(5.0, unit="N", low=0.0, low_open=True)
    settle_time: float = bounded(0.5, unit="s", low=0.0)
    drop_depth: float = bounded(0.0015, unit="m", low=0.0, low_open=True)
    insert_force: float = bounded(10.0, unit="N", low=0.0, low_open=True)
    noise_margin: float = 6.0
    insert_margin: float = bounded(0.002, unit="m", low=0.0)
    insert_timeout: float = bounded(5.0, unit="s", low=0.0)
    retries: int = bounded(0, low=0, high=100, integer=True)
    reset_time: float = bounded(1.5, unit="s", low=0.0)
    surface_range: float = bounded(0.015, unit="m", low=0.0, low_open=True)
    free_gains: ImpedanceGains = field(default=FREE_GAINS)
    press_gains: ImpedanceGains = field(default=PRESS_GAINS)
    insert_gains: ImpedanceGains = field(default=INSERT_GAINS)
    insert_stall_time: float = bounded(1.0, unit="s", low=0.0, low_open=True)
    insert_backout_time: float = bounded(0.3, unit="s", low=0.0)

    def __post_init__(self) -> None:
        validate(self)


class InsertionFsm:
    """The supervisor: one instance per trial.

    Args:
        strategy: The search strategy (Tilt/Move, Spiral, ...).
        dynamics: Forward kinematics and Jacobians of q (proprioceptive).
        p_hole_estimate_in_world: The rough hole estimate p_hat [m].
        peg_radius: Nominal peg radius [m].
        hole_radius: Nominal hole radius [m].
        hole_depth: Nominal hole depth [m].
        position_start_in_world: {P} at the start, above p_hat [m].
        config: The FSM's parameters.
        peg_footprint: The peg's nominal cross-section, handed to the strategy (None: the round
            peg of ``peg_radius``).
        hole_footprint: The hole's nominal cross-section (None: the round hole of ``hole_radius``).
    """

    def __init__(
        self,
        strategy: SearchStrategy,
        dynamics: Dynamics,
        p_hole_estimate_in_world: np.ndarray,
        peg_radius: float,
        hole_radius: float,
        hole_depth: float,
        position_start_in_world: np.ndarray,
        config: FsmConfig | None = None,
        peg_footprint: Footprint | None = None,
        hole_footprint: Footprint | None = None,
    ) -> None:
        self.strategy = strategy
        self.dynamics = dynamics
        self.config = config or FsmConfig()
        self.p_hole_estimate = np.array(p_hole_estimate_in_world, dtype=float)
        self.peg_radius = peg_radius
        self.hole_radius = hole_radius
        self.peg_footprint = peg_footprint
        self.hole_footprint = hole_footprint
        self.hole_depth = hole_depth
        self.position_start = np.array(position_start_in_world, dtype=float)
        self.retries_left = self.config.retries
        self.timeline: list[tuple[float, str]] = []
        self.reason = ""
        self._search_rpy = PEG_DOWN_RPY  # the orientation the search last held
        self.aligned_at_start = False
        #: The plate's top as measured by contact: {P}'s height pressed on it after settling, or the
        #: hole's bottom plus the nominal depth where the peg went in untouched; None before [m].
        self.surface_height: float | None = None
        self._reset_from: np.ndarray | None = None
        self._state: str = State.APPROACH
        self._enter(State.APPROACH, 0.0)

    # --- bookkeeping ------------------------------------------------------------------------------

    @property
    def state(self) -> str:
        """The current state's name: one of :class:`State`, or the strategy's phase."""
        return str(self._state)

    @property
    def done(self) -> bool:
        """Whether Finish or Fail was reached."""
        return self._state in (State.FINISH, State.FAIL)

    def _enter(self, state: str, time: float) -> None:
        self._state = state
        self._t_enter = time
        if not self.timeline or self.timeline[-1][1] != state:
            self.timeline.append((round(time, 6), str(state)))
        if state == State.APPROACH:
            self._contact_time: float | None = None
            self._z_contact = float("nan")  # the measured surface this Approach leads to [m]
            self._settle_heights: list[float] = []
            self._drop_threshold = self.config.drop_depth
            self._recent_heights: deque[float] = deque(maxlen=LOCAL_SURFACE_TICKS)  # {P}'s in Search [m]
            self._free_forces: list[float] = []  # upward force at {P} in free air [N]
            self._calibrator = FreeAirCalibrator()  # the free-air window's samples
            #: The free-air calibration of this Approach, once its window closed (None before).
            self.calibration: FreeAirCalibration | None = None

    def fail(self, reason: str, time: float) -> None:
        """Enter Fail (or Reset while retries remain) with ``reason``."""
        if self.retries_left > 0 and self._state not in (State.FINISH, State.FAIL):
            self.retries_left -= 1
            self.reason = f"reset after: {reason}"
            self._reset_from = None
            self._enter(State.RESET, time)
            return
        self.reason = reason
        self._enter(State.FAIL, time)

    # --- the tick ---------------------------------------------------------------------------------

    def update(self, observation: Observation) -> Command:
        """Advance the FSM at one 50 Hz tick; returns the command until the next one.

        Once the Approach's free-air calibration is made and has found anything, every state sees
        the calibrated reading and every command cancels the real free-air joint torque by its
        joint feed-forward (:class:`~peg_search.control.calibration.FreeAirCalibration`).
        """
        kin = self.dynamics.peg_kinematics(observation.q, observation.dq)
        calibration = self.calibration
        if calibration is None or not calibration.active:
            return self._tick(observation, kin)
        command = self._tick(calibration.calibrated(observation), kin)
        return calibration.compensated(command)

    def _tick(self, observation: Observation, kin: PegKinematics) -> Command:
        time = observation.time
        if self._state == State.APPROACH:
            return self._approach(time, observation, kin)
        if self._state == State.INSERT:
            return self._insert(time, kin)
        if self._state == State.RESET:
            return self._reset(time, kin)
        if self._state in (State.FINISH, State.FAIL):
            return self._hold(kin)
        return self._search(time, observation, kin)

    def _press(
        self, xy: np.ndarray, z: float, gains: ImpedanceGains, force: float, rpy: np.ndarray = PEG_DOWN_RPY
    ) -> Command:
        return Command(
            np.array([xy[0], xy[1], z]),
            rpy,
            gains,
            wrench_ff_in_world=np.array([0.0, 0.0, -force, 0.0, 0.0, 0.0]),
        )

    def _hold(self, kin: PegKinematics) -> Command:
        return self._press(
            kin.position_peg_in_world[:2], kin.position_peg_in_world[2], self.config.press_gains, 0.0
        )

    @property
    def _reference_height(self) -> float:
        """The plate's top as the robot knows it: the measured surface, else the estimate's [m]."""
        return float(self.p_hole_estimate[2]) if self.surface_height is None else self.surface_height

    def _approach(self, time: float, obs: Observation, kin: PegKinematics) -> Command:
        """The guarded move: descend from the start until sensed contact, then settle and search.

        With :math:`z_r` the reference height (the estimate's, or the surface measured before a
        Reset), :math:`r` the ``surface_range``, :math:`d` the nominal hole depth and
        :math:`h_f` :data:`FREE_AIR_HEIGHT`, a contact at :math:`z_c` is

        .. math::

            z_c \\ge z_r - r: \\ \\text{the plate's top}; \\qquad
            z_c < z_r - r \\text{ and } z_c + d \\le z_r + h_f + o_{ins}: \\ \\text{the hole's bottom}

        (:math:`o_{ins}` the ``insert_margin``, the nominal depth's tolerance) and anything else
        fails, as does no contact down to :math:`z_r - r - d - o_{ins}`. This is
        the guarded move of compliant assembly (T. Lozano-Perez, M. T. Mason, R. H. Taylor,
        "Automatic synthesis of fine-motion strategies for robots", IJRR 3(1), 1984): a motion
        that ends on a sensed contact, not at a position.
        """
        c = self.config
        z = kin.position_peg_in_world[2]
        if self._contact_time is None:
            reference = self._reference_height
            wrench = estimate_wrench(kin.jacobian_peg_in_world, obs.tau_ext)
            if z > reference + FREE_AIR_HEIGHT:
                self._calibrator.add(obs, wrench, self._descent(time), kin)
            elif self.calibration is None:  # the free-air window has just closed
                obs, wrench = self._calibrate(obs, kin)
            force_up = float(wrench[2])
            if self._touching(time, force_up, float(z)):
                if z >= reference - c.surface_range:
                    self._contact_time = time
                else:
                    return self._bottom_touched(time, float(z), kin)
            elif z < reference - c.surface_range - self.hole_depth - c.insert_margin:
                self.fail(
                    f"no surface found within {c.surface_range * 1e3:.1f} mm below the estimate "
                    f"(nor a hole's bottom under it): nothing touched down to "
                    f"{(reference - z) * 1e3:.1f} mm below it",
                    time,
                )
                return self._hold(kin)
            else:
                return self._descent(time)
        if time - self._contact_time < c.settle_time:
            self._settle_heights.append(float(z))
            return self._press(self.position_start[:2], z, c.press_gains, c.press_force)
        self.surface_height = self._z_contact = float(z)
        # The drop threshold grows with the height noise seen while settling (none without noise).
        heights = np.array(self._settle_heights[len(self._settle_heights) // 2 :])
        self._drop_threshold = (
            c.drop_depth + c.noise_margin * float(heights.std()) if len(heights) > 1 else c.drop_depth
        )
        self._search_t0 = time
        context = SearchContext(
            p_hole_estimate_in_world=self.p_hole_estimate.copy(),
            peg_radius=self.peg_radius,
            hole_radius=self.hole_radius,
            position_start_in_world=kin.position_peg_in_world.copy(),
            rpy_d=PEG_DOWN_RPY,
            press_force=c.press_force,
            press_gains=c.press_gains,
            peg_footprint=self.peg_footprint,
            hole_footprint=self.hole_footprint,
            wrench_free_in_world=self._wrench_free(),
        )
        self.strategy.start(context)
        return self._search(time, obs, kin)

    def _descent(self, time: float) -> Command:
        """The Approach's set point at ``time``: down from the start at the approach speed."""
        c = self.config
        z_d = self.position_start[2] - c.approach_speed * (time - self._t_enter)
        return Command(
            np.array([*self.position_start[:2], z_d]),
            PEG_DOWN_RPY,
            c.free_gains,
            twist_d_in_world=np.array([0.0, 0.0, -c.approach_speed, 0.0, 0.0, 0.0]),
        )

    def _calibrate(self, obs: Observation, kin: PegKinematics) -> tuple[Observation, np.ndarray]:
        """Make the free-air calibration; the present reading and its wrench at {P}, calibrated.

        The free-air forces kept for the noise-aware contact test are expressed as calibrated ones
        too, so that their spread is the noise's, not the step the calibration takes off.
        """
        self.calibration = calibration = self._calibrator.result()
        if calibration is not None and calibration.active:
            obs = calibration.calibrated(obs)
            offset = estimate_wrench(kin.jacobian_peg_in_world, calibration.tau_offset)
            self._free_forces = [f - float(offset[2]) for f in self._free_forces]
        return obs, estimate_wrench(kin.jacobian_peg_in_world, obs.tau_ext)

    def _wrench_free(self) -> np.ndarray | None:
        """The free-air wrench handed to the strategy: zero once calibrated away, None without any.

        With a calibration that found something, the readings the strategy gets are calibrated and
        the commands compensated, so what is left of it in free air is zero; without one (ideal
        sensing), the reading's free-air mean, exactly zero there, as before the calibration.
        """
        calibration = self.calibration
        if calibration is None:
            return None
        if calibration.active:
            return np.zeros(6)
        return calibration.wrench_read_in_world

    def _bottom_touched(self, time: float, z: float, kin: PegKinematics) -> Command:
        """A contact below the surface's range: the hole's bottom, if the hole's top fits the range.

        {P} went past the range untouched, so the peg is inside the hole (aligned from the start);
        the surface is the bottom's height plus the nominal depth, and Insert finds the peg home.
        """
        c = self.config
        reference = self._reference_height
        if z + self.hole_depth > reference + FREE_AIR_HEIGHT + c.insert_margin:
            self.fail(
                f"touched {(reference - z) * 1e3:.1f} mm below the estimate: below the "
                f"{c.surface_range * 1e3:.1f} mm the plate is looked for, too shallow for the hole's bottom",
                time,
            )
            return self._hold(kin)
        self.aligned_at_start = True
        self.surface_height = self._z_contact = z + self.hole_depth
        return self._begin_insert(time, kin)

    def _touching(self, time: float, force_up: float, z: float) -> bool:
        """Contact in Approach: the upward force at {P} estimated from tau_ext exceeds contact_force.

        Never while {P} is more than FREE_AIR_HEIGHT above the reference height (the estimate's,
        or the surface measured before a Reset): the arm is taken as in free air there, the window
        the free-air calibration reads. Below it, without sensor noise, the force is the whole test
        (tau_ext, calibrated, is exactly zero in free air). With noise, seen as the spread of the
        force in free air, contact needs the mean force of the last CONTACT_WINDOW ticks above
        contact_force plus ``noise_margin`` standard deviations of that mean, and the height
        change: {P} held up by the plate, at least contact_force / K_p,z above x_d (in free air it
        follows x_d), so that noise alone cannot trip it.
        """
        c = self.config
        self._free_forces.append(force_up)
        if z > self._reference_height + FREE_AIR_HEIGHT:
            return False  # free air: the window the calibration reads
        free = np.array(self._free_forces[: -CONTACT_WINDOW or None])
        noise = float(free.std()) if len(free) > 1 else 0.0
        if noise == 0.0:
            return force_up > c.contact_force
        recent = float(np.mean(self._free_forces[-CONTACT_WINDOW:]))
        z_d = self.position_start[2] - c.approach_speed * (time - self._t_enter)
        lag = z - z_d
        threshold = c.contact_force + c.noise_margin * noise / np.sqrt(CONTACT_WINDOW)
        return recent > threshold and lag > c.contact_force / c.free_gains.stiffness_translation[2]

    def _search(self, time: float, obs: Observation, kin: PegKinematics) -> Command:
        if self._dropped(kin):
            return self._begin_insert(time, kin)
        self._recent_heights.append(float(kin.position_peg_in_world[2]))
        action = self.strategy.step(time - self._search_t0, obs, kin)
        if action.failure is not None:
            self.fail(action.failure, time)
            return self._hold(kin)
        if action.phase != self.state:
            self._enter(action.phase, time)
        self._search_rpy = action.command.rpy_d
        return action.command

    def _dropped(self, kin: PegKinematics) -> bool:
        """o_i: the peg is partly inside the hole."""
        return kin.position_peg_in_world[2] < self._z_contact - self._drop_threshold

    def _begin_insert(self, time: float, kin: PegKinematics) -> Command:
        self._insert_top = self._local_surface()
        self._insert_xy = kin.position_peg_in_world[:2].copy()
        self._insert_deepest, self._insert_deeper_at = -math.inf, time
        self._insert_rpy = PEG_DOWN_RPY
        self._backout_until: float | None = None  # when a back-out ends, once one began
        self._enter(State.INSERT, time)
        return self._insert(time, kin)

    def _local_surface(self) -> float:
        """The plate's top where the peg dropped, which Insert's depth counts from [m].

        The highest {P} of the last :data:`LOCAL_SURFACE_TICKS` Search ticks before the drop, where
        it differs from the surface the Approach found by more than
        :data:`LOCAL_SURFACE_TOLERANCE` plus the noise margin the drop's own threshold carries
        (``noise_margin`` standard deviations of the settled heights: the highest of 15 noisy
        heights lies some 1.7 of them above the plate); else that surface. Under noise the top
        it takes is that much high, which the 1 mm between the FSM's depth margin and the truth's
        covers up to a height noise of about 0.5 mm.
        """
        if not self._recent_heights:
            return self._z_contact
        local = max(self._recent_heights)
        tolerance = LOCAL_SURFACE_TOLERANCE + (self._drop_threshold - self.config.drop_depth)
        return local if abs(local - self._z_contact) > tolerance else self._z_contact

    def _insert(self, time: float, kin: PegKinematics) -> Command:
        c = self.config
        depth = self._insert_top - kin.position_peg_in_world[2]
        if depth >= self.hole_depth - c.insert_margin:
            self.reason = "fully inserted" + (
                " (aligned at start: no search needed)" if self.aligned_at_start else ""
            )
            self._enter(State.FINISH, time)
            return self._hold(kin)
        if time - self._t_enter > c.insert_timeout:
            self.fail(f"jammed in Insert at depth {depth * 1e3:.1f} mm", time)
            return self._hold(kin)
        if depth > self._insert_deepest + INSERT_PROGRESS:
            self._insert_deepest, self._insert_deeper_at = depth, time
        force = c.insert_force
        if self._backout_until is None and time - self._insert_deeper_at >= c.insert_stall_time:
            # Wedged: back out and press on at the orientation the search held (once).
            self._backout_until = time + c.insert_backout_time
            self._insert_rpy = self._search_rpy
        if self._backout_until is not None and time < self._backout_until:
            force = -c.insert_force
            self._insert_deeper_at = time  # the stall is timed afresh once it presses again
        z = kin.position_peg_in_world[2]
        return self._press(self._insert_xy, z, c.insert_gains, force, self._insert_rpy)

    def _reset(self, time: float, kin: PegKinematics) -> Command:
        c = self.config
        if self._reset_from is None:
            self._reset_from = kin.position_peg_in_world.copy()
        s = min(1.0, (time - self._t_enter) / c.reset_time) if c.reset_time > 0 else 1.0
        if s >= 1.0:
            self._enter(State.APPROACH, time)
        target = self._reset_from + s * (self.position_start - self._reset_from)
        return Command(target, PEG_DOWN_RPY, c.free_gains)
