"""One experiment: start above the estimate, run the FSM over the 1 kHz law, log, score.

The runner is the only code that knows both sides of the sensing boundary: it places the true hole
(from :class:`TrialConfig`), tells the robot only what :func:`robot_knowledge` puts in a
:class:`~peg_search.control.knowledge.RobotKnowledge` (the nominal geometry and the estimate
p_hat = hole - e), steps the simulator, and records what happened. The FSM and the strategy are
built from that knowledge (:func:`robot_fsm`) and see observations alone.
"""

from __future__ import annotations

import dataclasses
import math
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from peg_search.control.dynamics import Dynamics
from peg_search.control.fsm import FsmConfig, InsertionFsm, Outcome, State
from peg_search.control.impedance import Command, rpy_of
from peg_search.control.knowledge import NominalGeometry, RobotKnowledge
from peg_search.control.sensing import SensorNoise
from peg_search.errors import DivergenceError, GeometryError, InvalidParameterError, UnknownNameError
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.metrics import Metrics, compute_metrics
from peg_search.experiment.rig import START_HEIGHT, Rig
from peg_search.experiment.storage import BeliefLog, state_names, trial_summary
from peg_search.sim.config import SceneConfig, WorldConditions, without_later_defaults
from peg_search.sim.robots import joint_friction, robot_named
from peg_search.sim.simulator import ControlLaw, Simulator
from peg_search.strategies import STRATEGIES, PluginError, make_strategy
from peg_search.strategies.base import BeliefSnapshot
from peg_search.validation import Bound, bounded, validate, validate_for_scene

__all__ = [
    "MAX_SEED",
    "MAX_TIME_LIMIT",
    "PITCH_PER_CLEARANCE",
    "TrialConfig",
    "TrialLog",
    "TrialResult",
    "TrialRunner",
    "check_strategy_for_scene",
    "fit_pitch_to_clearance",
    "flat_parameters",
    "nominal_geometry",
    "robot_fsm",
    "robot_knowledge",
    "run_trial",
    "state_names",
    "strategy_parameters",
]

#: FSM rate [Hz] (paper Sec. VI-A).
FSM_RATE = 50.0
#: The longest time limit of a trial [s]: a simulated hour (the paper's is 150 s; the default
#: spiral reaches its end in about 200 s, one at 0.8 of a 0.1 mm clearance in about 2,000 s).
MAX_TIME_LIMIT = 3600.0
#: The largest seed [-]: a 32-bit word, as the random grid's trial seeds.
MAX_SEED = 2**32 - 1


@dataclass(frozen=True)
class TrialConfig:
    """Everything that defines one experiment.

    Attributes:
        method: Search strategy's registry name (``tilt``, ...).
        dr: |e|, distance of the hole from the peg's start [m].
        theta: Direction of e about {W}'s z from +x [rad].
        scene: Geometry and contact parameters.
        fsm: The FSM's parameters.
        strategy: The strategy's config (its own dataclass), or None for its defaults.
        time_limit: Longest simulated time before the trial counts as failed [s], at most
            :data:`MAX_TIME_LIMIT`.
        noise: Sensor noise.
        seed: Seed of everything random in the trial (sensor noise) [-], at most :data:`MAX_SEED`.
        log_every: Log one sample every this many 1 ms steps [-] (10: 100 Hz).
        success_margin: Success (from the simulation's truth) needs {P} within this of the hole's
            bottom [m]; a little more lenient than the FSM's own 2 mm, so that it catches a wrong
            Finish without second-guessing a right one by micrometres.
        conditions: Reality conditions (joint friction, hole tilt and height, contacts, sensor
            delay and bias, the source of tau_ext, model error); the default is the ideal world.
    """

    method: str = "tilt"
    dr: float = bounded(0.0066, unit="m", low=0.0)
    theta: float = bounded(math.radians(-137.0), unit="rad", low=-math.tau, high=math.tau)
    scene: SceneConfig = field(default_factory=SceneConfig)
    fsm: FsmConfig = field(default_factory=FsmConfig)
    strategy: Any = None
    time_limit: float = bounded(150.0, unit="s", low=0.0, high=MAX_TIME_LIMIT, low_open=True)
    noise: SensorNoise = field(default_factory=SensorNoise)
    seed: int = bounded(0, low=0, high=MAX_SEED, integer=True)
    log_every: int = bounded(10, low=1, integer=True)
    success_margin: float = bounded(0.003, unit="m", low=0.0)
    conditions: Conditions = field(default_factory=Conditions)

    def __post_init__(self) -> None:
        if self.method not in STRATEGIES:
            raise UnknownNameError("method", self.method, STRATEGIES)
        validate(self)
        overlap = self.scene.overlap_reach(self.theta)
        if self.dr >= overlap:
            bound = Bound(unit="m", low=0.0, high=overlap, high_open=True, note="peg and hole overlap",
                          error=GeometryError)  # fmt: skip
            bound.check("dr", self.dr, TrialConfig)
        strategy = self.strategy if self.strategy is not None else STRATEGIES[self.method].config({})
        check_strategy_for_scene(strategy, self.scene)  # the defaults too (tilt refuses a square peg)
        joint_friction(robot_named(self.scene.robot), self.conditions.world.joint_friction, WorldConditions)

    @property
    def displacement(self) -> np.ndarray:
        """The displacement e = dr (cos theta, sin theta) of the hole from the peg's start [m]."""
        return self.dr * np.array([math.cos(self.theta), math.sin(self.theta)])

    @property
    def aligned(self) -> bool:
        """Whether dr is within the radial clearance, so the peg starts aligned with the hole."""
        return self.dr <= 0.5 * self.scene.clearance

    def to_dict(self) -> dict[str, Any]:
        """Every parameter, as plain JSON-able values (units as in the fields).

        ``conditions`` appears only when they are not the ideal world's, and the fields added since
        results were stored only away from their defaults
        (:func:`~peg_search.sim.config.without_later_defaults`), so that the parameters of every
        trial stored before them read the same.
        """
        d = without_later_defaults(dataclasses.asdict(self))
        if self.conditions.ideal:
            del d["conditions"]
        strategy = self.strategy
        is_config = dataclasses.is_dataclass(strategy) and not isinstance(strategy, type)
        d["strategy"] = strategy_parameters(strategy) if is_config else None
        return d


def strategy_parameters(config: Any) -> Any:
    """A strategy's config as JSON values, less the fields it gained later while at their defaults.

    A config class names those in ``later_fields``, so that the sweeps stored before them keep
    their experiment hash; and the fields in ``flat_fields``, records of constants whose values
    enter flattened, each under its own name (as when they were the config's own fields).
    """
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        return config
    d, defaults = flat_parameters(config), flat_parameters(type(config)())
    for name in getattr(config, "later_fields", ()):
        if d[name] == defaults[name]:
            del d[name]
    return d


def flat_parameters(config: Any) -> dict[str, Any]:
    """A strategy's config as a dict of every field, the records it names in ``flat_fields`` merged into it."""
    d = dataclasses.asdict(config)
    for name in getattr(config, "flat_fields", ()):
        record = d.pop(name)
        if set(record) & set(d):
            raise ValueError(f"{type(config).__name__}.{name} repeats a field name: {set(record) & set(d)}")
        d.update(record)
    return d


def nominal_geometry(scene: SceneConfig) -> NominalGeometry:
    """The scene as the robot is told it: shape, sizes, clearance and depth, never the true pose.

    A square or rectangular peg's radii are its and its hole's inscribed ones (the least half
    width), and it carries their footprints; the round peg's are None.
    """
    if scene.peg_shape == "round":
        return NominalGeometry(
            scene.peg_shape, scene.peg_radius, scene.hole_radius, scene.clearance, scene.hole_depth
        )
    peg, hole = scene.peg_footprint(), scene.hole_footprint()
    return NominalGeometry(scene.peg_shape, min(peg.half_size_xy), min(hole.half_size_xy), scene.clearance,
                           scene.hole_depth, peg, hole)  # fmt: skip


def check_strategy_for_scene(strategy: Any, scene: SceneConfig) -> None:
    """Let a strategy's config check itself against the scene's nominal geometry alone.

    The config's ``validate_for`` sees :func:`nominal_geometry`, not the scene (whose
    ``hole_position`` is the true hole); a refusal of one of the geometry's fields is re-raised as
    the scene's field of that name, so that the CLI names the flag that set it.
    """
    try:
        validate_for_scene(strategy, nominal_geometry(scene))
    except InvalidParameterError as exc:
        if exc.owner is not NominalGeometry:
            raise
        raise type(exc)(exc.name, exc.value, exc.allowed, bound=exc.bound, owner=SceneConfig) from None


#: A blind strategy's pitch where it does not fit below the clearance: this fraction of the clearance
#: (the default spiral's 0.8 mm at the paper's 1 mm) [-].
PITCH_PER_CLEARANCE = 0.8


def fit_pitch_to_clearance(strategy: Any, clearance: float) -> Any:
    """``strategy`` with its ``pitch`` at :data:`PITCH_PER_CLEARANCE` of ``clearance`` where it is not below it.

    A blind strategy whose pitch reaches the diametral clearance could step over the hole; a study
    level or a trial whose clearance its default pitch does not fit runs it at 0.8 of the clearance.
    A config without a pitch, or whose pitch fits, is returned as it is.

    Args:
        strategy: A strategy's config.
        clearance: The scene's diametral clearance [m].
    """
    pitch = getattr(strategy, "pitch", None)
    if pitch is None or pitch < clearance:
        return strategy
    return dataclasses.replace(strategy, pitch=PITCH_PER_CLEARANCE * clearance)


def robot_knowledge(config: TrialConfig) -> RobotKnowledge:
    """What the robot is told about ``config``: the one place that turns the truth into knowledge.

    The nominal geometry of the scene, the estimate p_hat = hole - (e, 0) of the hole, the start
    :data:`~peg_search.experiment.rig.START_HEIGHT` above it, and the robot's own settings (method,
    strategy config, FSM config); nothing of the true hole's pose or of the world's conditions.
    """
    hole = np.array(config.scene.hole_position)
    e = config.displacement
    p_hat = hole - np.array([e[0], e[1], 0.0])
    return RobotKnowledge(
        method=config.method,
        strategy=config.strategy,
        fsm=config.fsm,
        geometry=nominal_geometry(config.scene),
        p_hole_estimate_in_world=p_hat,
        position_start_in_world=p_hat + np.array([0.0, 0.0, START_HEIGHT]),
    )


def robot_fsm(knowledge: RobotKnowledge, dynamics: Dynamics) -> InsertionFsm:
    """The FSM and its search strategy, built from the robot's knowledge and its model of its arm alone."""
    geometry = knowledge.geometry
    return InsertionFsm(
        make_strategy(knowledge.method, knowledge.strategy),
        dynamics,
        knowledge.p_hole_estimate_in_world,
        peg_radius=geometry.peg_radius,
        hole_radius=geometry.hole_radius,
        hole_depth=geometry.hole_depth,
        position_start_in_world=knowledge.position_start_in_world,
        config=knowledge.fsm,
        peg_footprint=geometry.peg_footprint,
        hole_footprint=geometry.hole_footprint,
    )


class TrialLog(NamedTuple):
    """The trial's time series, one row per logged step, and its state timeline.

    Attributes:
        t: Time [s], (n,).
        q: Joint positions [rad], (n, 7).
        dq: Joint velocities [rad/s], (n, 7).
        tau_ext: External joint torques as sensed [N m], (n, 7).
        tau: Commanded joint torques [N m], (n, 7).
        position_peg_in_world: {P}'s origin [m], (n, 3).
        rpy_peg_in_world: {P}'s roll-pitch-yaw [rad], (n, 3).
        state: FSM state as an index into :func:`state_names`, (n,).
        position_d_in_world: Commanded x_d [m], (n, 3).
        wrench_ff_in_world: Commanded feed-forward wrench [N, N m], (n, 6).
        point_ff_in_peg: Commanded point {a} in {P} [m], (n, 3).
        timeline: (time [s], state name) at each state entry.
        belief: The strategy's belief after each of its updates, or None (a strategy without one).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau_ext: np.ndarray
    tau: np.ndarray
    position_peg_in_world: np.ndarray
    rpy_peg_in_world: np.ndarray
    state: np.ndarray
    position_d_in_world: np.ndarray
    wrench_ff_in_world: np.ndarray
    point_ff_in_peg: np.ndarray
    timeline: list[tuple[float, str]]
    belief: BeliefLog | None = None


class TrialResult(NamedTuple):
    """What one trial did.

    Attributes:
        method: Strategy name.
        dr_mm: |e| [mm].
        theta_deg: Direction of e [deg].
        outcome: ``success``, ``fail``, ``timeout``, ``diverged`` or ``error``.
        reason: Why it ended so, in words.
        metrics: The paper's metrics.
        e_true_mm: The true displacement [mm], (2,).
        e_estimate_mm: The strategy's estimate [mm], or None.
        sim_time_s: Simulated time [s].
        wall_time_s: Wall time the trial took [s].
        log: The time series.
    """

    method: str
    dr_mm: float
    theta_deg: float
    outcome: str
    reason: str
    metrics: Metrics
    e_true_mm: np.ndarray
    e_estimate_mm: np.ndarray | None
    sim_time_s: float
    wall_time_s: float
    log: TrialLog

    def summary(self) -> dict[str, Any]:
        """The result as one flat JSON-able mapping, no time series (:func:`.storage.trial_summary`)."""
        return trial_summary(self)


class _Buffers:
    """Preallocated log arrays."""

    def __init__(self, n: int) -> None:
        self.n = 0
        self.t = np.zeros(n)
        self.tau = np.zeros((n, 7))
        self.q = np.zeros((n, 7))
        self.dq = np.zeros((n, 7))
        self.tau_ext = np.zeros((n, 7))
        self.position = np.zeros((n, 3))
        self.rotation = np.zeros((n, 9))  # of {P} in {W}, row by row
        self.state = np.zeros(n, dtype=np.int16)
        self.x_d = np.zeros((n, 3))
        self.wrench = np.zeros((n, 6))
        self.point = np.zeros((n, 3))

    def add(self, sim: Simulator, law: ControlLaw, state: int, cmd: Command) -> None:
        """Take one 1 ms step under ``law`` and log it (past the buffers' end: just step).

        A row: the reading the step started from, its torque, the true pose of {P} at its start,
        the FSM state and the command.
        """
        i = self.n
        if i >= len(self.t):
            sim.advance(law, 1)
            return
        self.t[i] = sim.read_into(self.q[i], self.dq[i], self.tau_ext[i])
        sim.advance(law, 1)
        sim.read_step_into(self.tau[i], self.position[i], self.rotation[i])
        self.state[i] = state
        self.x_d[i] = cmd.position_d_in_world
        self.wrench[i] = cmd.wrench_ff_in_world
        self.point[i] = cmd.point_ff_in_peg
        self.n += 1

    def freeze(self, timeline: list[tuple[float, str]], belief: BeliefLog | None) -> TrialLog:
        n = self.n
        rotations = self.rotation[:n].reshape(n, 3, 3)
        rpy = np.array([rpy_of(r) for r in rotations]).reshape(n, 3)  # once, not per step
        return TrialLog(
            self.t[:n], self.q[:n], self.dq[:n], self.tau_ext[:n], self.tau[:n], self.position[:n],
            rpy, self.state[:n], self.x_d[:n], self.wrench[:n], self.point[:n], list(timeline), belief,
        )  # fmt: skip


class _BeliefRecorder:
    """The strategy's belief at each change of its revision: each hypothesis set once, weights as float32."""

    def __init__(self) -> None:
        self.revision: int | None = None
        self.times: list[float] = []
        self.grids: list[int] = []
        self.points: list[np.ndarray] = []
        self.weights: list[np.ndarray] = []

    def add(self, time: float, snapshot: BeliefSnapshot) -> None:
        """Keep ``snapshot`` as in force from ``time`` [s], unless its revision is the one kept last."""
        if snapshot.revision == self.revision:
            return
        self.revision = snapshot.revision
        points = snapshot.points_xy_in_world
        grid = next(
            (g for g, p in enumerate(self.points) if p.shape == points.shape and np.array_equal(p, points)),
            None,
        )
        if grid is None:
            grid = len(self.points)
            self.points.append(np.array(points, dtype=np.float64))
        self.times.append(time)
        self.grids.append(grid)
        self.weights.append(np.array(snapshot.weights, dtype=np.float32))

    def freeze(self) -> BeliefLog | None:
        if not self.times:
            return None
        return BeliefLog(
            np.array(self.times),
            np.array(self.grids, dtype=np.int64),
            tuple(self.points),
            tuple(self.weights),
        )


class TrialRunner:
    """One experiment, advanced one 50 Hz FSM tick at a time.

    Args:
        config: The experiment.
        rig: A rig built for ``config.scene`` to reuse (a new one if None).
    """

    def __init__(self, config: TrialConfig, rig: Rig | None = None) -> None:
        self.wall_start = wallclock.perf_counter()
        self.config = config
        self.rig = rig = rig or Rig.build(config.scene, config.noise, config.seed, config.conditions)
        self.sim = sim = rig.sim
        self.e_true = config.displacement
        #: All the robot is told (the FSM and the strategy are built from it alone).
        self.knowledge = knowledge = robot_knowledge(config)
        rig.start_above(knowledge.p_hole_estimate_in_world, seed=config.seed)
        self.fsm = robot_fsm(knowledge, rig.dynamics)
        self.strategy = self.fsm.strategy
        self._state_index = {name: i for i, name in enumerate(state_names())}
        self.steps_per_tick = max(1, round(1.0 / (FSM_RATE * sim.timestep)))
        self.n_ticks = math.ceil(config.time_limit * FSM_RATE)
        self.buffers = _Buffers(self.n_ticks * self.steps_per_tick // config.log_every + 2)
        self._step = 0
        self._ticks = 0
        self._beliefs = _BeliefRecorder()
        self.outcome: Outcome | None = None
        self.reason = ""
        self._law: ControlLaw = self.rig.controller.write_torque

    @property
    def done(self) -> bool:
        """Whether the trial has ended."""
        return self.outcome is not None

    def tick(self) -> bool:
        """One FSM tick and the 1 ms steps until the next; returns whether the trial has ended."""
        if self.outcome is not None:
            return True
        sim, fsm, log_every, law = self.sim, self.fsm, self.config.log_every, self._law
        if self._ticks >= self.n_ticks:
            self._end(Outcome.TIMEOUT, f"time limit of {self.config.time_limit:g} s reached")
            return True
        self._ticks += 1
        try:
            command = fsm.update(sim.observe())
            belief = self.strategy.belief_snapshot()  # once a tick, not per 1 ms step; kept when changed
            if belief is not None:
                self._beliefs.add(sim.time, belief)
            if fsm.done:
                if fsm.state == State.FINISH:
                    self._end(*self._verify_insertion(fsm.reason))
                else:
                    self._end(Outcome.FAIL, fsm.reason)
                return True
            self.rig.controller.set_command(command)
            state_index = self._state_index.get(fsm.state)
            if state_index is None:
                raise PluginError(
                    f"strategy {self.config.method!r} entered phase {fsm.state!r}, which its registry entry "
                    f"does not declare (declared: {', '.join(STRATEGIES[self.config.method].phases)})"
                )
            buffers = self.buffers
            step, end = self._step, self._step + self.steps_per_tick
            while step < end:
                if step % log_every == 0:  # this step, logged
                    buffers.add(sim, law, state_index, command)
                    step += 1
                n = min(end, -(-step // log_every) * log_every) - step
                sim.advance(law, n)
                step += n
            self._step = end
            sim.check()
        except DivergenceError as exc:
            self._end(Outcome.DIVERGED, str(exc))
            return True
        return False

    def _verify_insertion(self, reason: str) -> tuple[Outcome, str]:
        """Success only if the simulation agrees: the robot's Finish is its belief, not the truth.

        Fully inserted means the true end face {P} is within ``success_margin`` of the hole's
        bottom, depth measured along the true hole's axis, and inside the hole: no farther from
        that axis than the hole's inscribed radius (a peg that fell off the plate's edge is as
        deep, but not in the hole). A Finish the truth does not bear out is a failure.
        """
        offset_in_world = self.sim.hole_position() - self.sim.peg_pose(fresh=True)[0]
        axis_in_world = self.sim.hole_axis()
        depth = float(axis_in_world @ offset_in_world)
        lateral = float(np.linalg.norm(offset_in_world - depth * axis_in_world))
        inscribed = min(self.config.scene.hole_footprint().half_size_xy)
        needed = self.config.scene.hole_depth - self.config.success_margin
        if depth < needed:
            return Outcome.FAIL, (
                f"the FSM reached Finish but the peg is only {depth * 1e3:.1f} mm deep (fully inserted: >= "
                f"{needed * 1e3:.1f} mm)"
            )
        if lateral > inscribed:
            return Outcome.FAIL, (
                f"the FSM reached Finish {depth * 1e3:.1f} mm below the hole's top but {lateral * 1e3:.1f} mm "
                f"from its axis, outside the hole (inside: <= {inscribed * 1e3:.1f} mm): the peg left the plate"
            )
        return Outcome.SUCCESS, reason

    def _end(self, outcome: Outcome, reason: str) -> None:
        self.outcome, self.reason = outcome, reason
        timeline = self.fsm.timeline
        if outcome != Outcome.SUCCESS and (not timeline or timeline[-1][1] != State.FAIL.value):
            timeline.append((round(self.sim.time, 6), State.FAIL.value))

    def result(self) -> TrialResult:
        """The result so far (call after :attr:`done`)."""
        config, sim = self.config, self.sim
        log = self.buffers.freeze(self.fsm.timeline, self._beliefs.freeze())
        e_hat = self.strategy.estimate()
        metrics = compute_metrics(
            log.t, log.position_peg_in_world, log.timeline, sim.time, self.e_true, e_hat
        )
        outcome = self.outcome or Outcome.ERROR
        return TrialResult(
            method=config.method,
            dr_mm=config.dr * 1e3,
            theta_deg=math.degrees(config.theta),
            outcome=outcome.value,
            reason=self.reason or "not finished",
            metrics=metrics,
            e_true_mm=self.e_true * 1e3,
            e_estimate_mm=None if e_hat is None else e_hat * 1e3,
            sim_time_s=sim.time,
            wall_time_s=wallclock.perf_counter() - self.wall_start,
            log=log,
        )


def run_trial(
    config: TrialConfig,
    rig: Rig | None = None,
    on_tick: Callable[[TrialRunner], None] | None = None,
) -> TrialResult:
    """Run one experiment to Finish, Fail, the time limit or divergence.

    Args:
        config: The experiment.
        rig: A rig built for ``config.scene`` to reuse (a new one if None).
        on_tick: Called after every FSM tick with the runner (for progress bars and videos).
    """
    runner = TrialRunner(config, rig)
    while not runner.tick():
        if on_tick is not None:
            on_tick(runner)
    return runner.result()
