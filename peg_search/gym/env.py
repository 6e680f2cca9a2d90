"""``peg_search/PegSearch-v0``: one trial as one Gymnasium episode, the agent in the search's place.

Every episode runs the FSM of every trial (:class:`~peg_search.experiment.trial.TrialRunner`) with
the agent's strategy (:class:`~peg_search.gym.agent.AgentSearch`) as its search: one
:meth:`PegSearchEnv.step` is one 50 Hz FSM tick and its twenty 1 ms control steps. The FSM runs
its Approach (down to contact, then the settle) and, once it sees the drop, Insert and Finish, as
in every trial; while it does, the action is ignored (``observation["searching"]`` is 0 after a
tick of its own states). In the search the action's command is what the impedance law follows
until the next tick (:mod:`peg_search.gym.agent`). ``docs/learning.md`` states the spaces, the
reward and the ends.

The observation is what the robot side sees and nothing else: the reading (q, dq, tau_ext, its
time), {P}'s pose, twist and the external wrench at {P} by the robot's own model of its arm from
that reading, the estimate p_hat it was told, and where the FSM is; never the true hole or any
simulator state (``tests/test_gym.py`` shows two worlds that differ only in the true hole giving
the same first observation).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any, cast

import gymnasium
import numpy as np
from gymnasium import spaces

from peg_search.cli.flags import CONDITION_FLAGS, trial_config
from peg_search.control.dynamics import Dynamics
from peg_search.control.fsm import State
from peg_search.control.knowledge import RobotKnowledge
from peg_search.control.sensing import Observation, estimate_wrench
from peg_search.errors import InvalidParameterError, PegSearchError, UnknownNameError
from peg_search.experiment.displacements import Displacement, paper_displacements, random_displacements
from peg_search.experiment.rig import Rig
from peg_search.experiment.sweep import SweepConfig, paper_dr_range
from peg_search.experiment.trial import TrialConfig, TrialResult, TrialRunner, robot_knowledge
from peg_search.gym.agent import ACTION_FIELDS, AGENT, AgentSearch, action_bounds
from peg_search.sim.robots import DEFAULT_ROBOT
from peg_search.validation import Bound, bound_of

__all__ = ["CONDITION_KEYWORDS", "RANDOMIZABLE", "PegSearchEnv"]

#: The reality conditions' keywords (each a ``trial`` flag without ``--``, dashes as underscores),
#: in the flags' units; the noise flags have keywords of their own.
CONDITION_KEYWORDS: dict[str, str] = {
    f.flag.lstrip("-").replace("-", "_"): f.flag
    for f in CONDITION_FLAGS
    if f.flag not in ("--q-noise", "--dq-noise", "--tau-noise")
}
#: The keywords that ``randomize`` may draw per reset (numbers, in the flags' units).
RANDOMIZABLE = (
    "clearance", "q_noise", "dq_noise", "tau_noise",
    *(k for k in CONDITION_KEYWORDS if k not in ("contact_solimp", "tau_ext", "latency_tuning")),
)  # fmt: skip
#: The env's own keywords besides the trial's.
_KEYWORDS = (
    "robot", "peg_shape", "peg_size", "peg_radius", "clearance", "time_limit", "retries", "preset", "q_noise",
    "dq_noise", "tau_noise", "randomize", "grid", "grid_seed", "grid_n", "radii", "angles", "control",
    "time_cost", "success_bonus", "render_mode",
)  # fmt: skip
#: The control modes: ``search``, the agent in the search's place (a whole-trial mode is not built).
CONTROLS = ("search",)
#: The FSM's own states: the agent's action is not used in them.
_FSM_STATES = frozenset(s.value for s in State)
#: The sweep's paper grid without ``radii`` and ``angles`` (the paper's 10 x 60).
_PAPER_GRID = (10, 60)
#: A random grid's draws without ``grid_n``.
_RANDOM_DRAWS = 600


def _keyword(flag: str) -> str:
    """The env keyword (or reset option) of a ``trial`` flag: ``--tau-noise`` -> ``tau_noise``."""
    return {"--n": "grid_n"}.get(flag, flag.lstrip("-").replace("-", "_"))


@contextmanager
def _as_keywords() -> Iterator[None]:
    """Re-raise the CLI layer's refusals naming the env's keyword instead of the flag."""
    try:
        yield
    except UnknownNameError as exc:
        if not exc.kind.startswith("--"):
            raise
        raise UnknownNameError(_keyword(exc.kind), exc.name, exc.known) from None
    except InvalidParameterError as exc:
        if not exc.name.startswith("--"):
            raise
        raise type(exc)(
            _keyword(exc.name), exc.value, exc.allowed, bound=exc.bound, owner=exc.owner
        ) from None


def _box(low: float, high: float, n: int) -> spaces.Box:
    return spaces.Box(low, high, (n,), np.float64)


class PegSearchEnv(gymnasium.Env[dict[str, np.ndarray], np.ndarray]):
    """One trial per episode; the agent acts in the search phase at the FSM's 50 Hz.

    Every keyword of the trial is the ``peg-search trial`` flag of that name, in its unit (mm,
    deg, s, N m, ...), and is checked as the CLI checks it: a bad value raises the package's
    :class:`~peg_search.errors.InvalidParameterError` or
    :class:`~peg_search.errors.UnknownNameError` naming the keyword.

    Args:
        robot: ``--robot``.
        peg_shape: ``--peg-shape``: ``round``, ``square`` or ``rect``.
        peg_size: ``--peg-size`` [mm]: a square's side, a rectangle's ``"WxL"``.
        peg_radius: ``--peg-radius`` [mm].
        clearance: ``--clearance`` [mm, diametral].
        time_limit: ``--time-limit`` [s]: the episode is truncated there.
        retries: ``--retries``: Resets after a failure.
        preset: ``--preset``: ``ideal`` or ``realistic``; the keywords below override it.
        q_noise: ``--q-noise`` [rad] (None: the preset's).
        dq_noise: ``--dq-noise`` [rad/s].
        tau_noise: ``--tau-noise`` [N m].
        randomize: Domain randomisation: a range (low, high) per keyword of :data:`RANDOMIZABLE`,
            in its unit; each reset draws every one uniformly from the env's seed
            (``sensor_delay`` rounded to whole ms). A drawn value replaces the keyword's.
        grid: Where a reset without ``dr`` and ``theta`` draws its case from: ``paper`` (the
            paper's grid, ``radii`` x ``angles``) or ``random`` (``grid_n`` draws of
            :func:`~peg_search.experiment.displacements.random_displacements` from ``grid_seed``),
            over the paper's dr range scaled to the peg.
        grid_seed: The random grid's seed (None: 0).
        grid_n: The random grid's draws (None: 600).
        radii: The paper grid's radii (None: 10).
        angles: The paper grid's angles (None: 60).
        control: ``search``: the agent acts in the search phase only (the one mode built).
        time_cost: The reward's cost of simulated time [1/s].
        success_bonus: The reward of a truth-checked Finish [-].
        render_mode: None (no rendering: ``peg-search video`` draws a recorded episode).
        **conditions: The reality conditions' flags (:data:`CONDITION_KEYWORDS`: ``joint_friction``,
            ``hole_tilt``, ``sensor_delay``, ``tau_ext``, ...), in their units.
    """

    metadata: dict[str, Any] = {"render_modes": [], "render_fps": 50}  # noqa: RUF012 (gymnasium's)

    def __init__(
        self,
        *,
        robot: str = DEFAULT_ROBOT,
        peg_shape: str = "round",
        peg_size: str | float | None = None,
        peg_radius: float = 10.0,
        clearance: float = 1.0,
        time_limit: float = 150.0,
        retries: int = 0,
        preset: str | None = None,
        q_noise: float | None = None,
        dq_noise: float | None = None,
        tau_noise: float | None = None,
        randomize: Mapping[str, tuple[float, float]] | None = None,
        grid: str = "paper",
        grid_seed: int | None = None,
        grid_n: int | None = None,
        radii: int | None = None,
        angles: int | None = None,
        control: str = "search",
        time_cost: float = 1.0,
        success_bonus: float = 1.0,
        render_mode: str | None = None,
        **conditions: Any,
    ) -> None:
        unknown = sorted(set(conditions) - set(CONDITION_KEYWORDS))
        if unknown:
            raise UnknownNameError("keyword", unknown[0], [*_KEYWORDS, *CONDITION_KEYWORDS])
        Bound(choices=CONTROLS, note="a whole-trial mode is not built: docs/learning.md").check(
            "control", control
        )
        if render_mode is not None:
            raise InvalidParameterError(
                "render_mode", render_mode, "None (record the episode, then peg-search video)"
            )
        Bound(low=0.0).check("time_cost", time_cost)
        Bound().check("success_bonus", success_bonus)
        self.render_mode = render_mode
        self.time_cost, self.success_bonus = float(time_cost), float(success_bonus)
        #: The trial's keywords as given (conditions included), before any randomisation.
        self.keywords: dict[str, Any] = {
            "robot": robot, "peg_shape": peg_shape, "peg_size": peg_size, "peg_radius": peg_radius,
            "clearance": clearance, "time_limit": time_limit, "retries": retries, "preset": preset,
            "q_noise": q_noise, "dq_noise": dq_noise, "tau_noise": tau_noise, **conditions,
        }  # fmt: skip
        self.randomize = self._checked_ranges(randomize or {})
        base = self._config(self.keywords, None)
        configs = [base]
        if self.randomize:  # every range's ends, all low and all high together: each is checked
            for end in (0, 1):
                configs.append(self._config({**self.keywords, **self._ends(end)}, None))
        self.scene = base.scene
        self.grid = self._grid(grid, grid_seed, grid_n, radii, angles)
        lows, highs = zip(*(action_bounds(robot_knowledge(c).geometry, c.fsm) for c in configs), strict=True)
        low, high = np.min(lows, axis=0), np.max(highs, axis=0)
        #: The action's bounds (low, high), each (len(ACTION_FIELDS),), in the fields' units.
        self.action_bounds: tuple[np.ndarray, np.ndarray] = (low, high)
        self.action_space = spaces.Box(low, high, (len(ACTION_FIELDS),), np.float64)
        limit = float(time_limit) + 1.0
        observation_space = spaces.Dict({
            "time": _box(0.0, limit, 1), "search_time": _box(0.0, limit, 1), "searching": _box(0.0, 1.0, 1),
            "q": _box(-2.0 * math.pi, 2.0 * math.pi, 7), "dq": _box(-20.0, 20.0, 7),
            "tau_ext": _box(-1000.0, 1000.0, 7), "position_peg": _box(-3.0, 3.0, 3),
            "rotation_peg": _box(-1.0, 1.0, 9), "twist_peg": _box(-10.0, 10.0, 6),
            "wrench_peg": _box(-2000.0, 2000.0, 6), "p_hat": _box(-3.0, 3.0, 3),
        })  # fmt: skip
        self.observation_space = cast("spaces.Space[dict[str, np.ndarray]]", observation_space)
        #: Each observation's slice of one flat vector in :data:`OBSERVATION_ORDER`, and its bounds.
        self._parts, self._low, self._high = _flat_layout(observation_space)
        self._runner: TrialRunner | None = None
        self._agent: AgentSearch | None = None
        self._rig: tuple[tuple[Any, ...], Rig, Dynamics] | None = None
        self._result: TrialResult | None = None
        self._drawn: dict[str, float] = {}

    # --- the configuration ------------------------------------------------------------------------

    def _checked_ranges(self, randomize: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
        ranges = {}
        for key in sorted(randomize):
            if key not in RANDOMIZABLE:
                raise UnknownNameError("randomize keyword", key, RANDOMIZABLE)
            value = randomize[key]
            try:
                low, high = (float(v) for v in value)
            except (TypeError, ValueError):
                raise InvalidParameterError(
                    f"randomize[{key!r}]", value, "a range (low, high) of two numbers"
                ) from None
            if not (math.isfinite(low) and math.isfinite(high) and low <= high):
                raise InvalidParameterError(
                    f"randomize[{key!r}]", value, "a range (low, high) of finite numbers, low <= high"
                )
            ranges[key] = (low, high)
        return ranges

    def _ends(self, end: int) -> dict[str, float]:
        return {k: self._rounded(k, r[end]) for k, r in self.randomize.items()}

    @staticmethod
    def _rounded(key: str, value: float) -> float:
        """``sensor_delay`` to whole ms (the simulator's steps); every other value as drawn."""
        return float(round(value)) if key == "sensor_delay" else value

    def _config(self, keywords: Mapping[str, Any], case: tuple[float, float, int] | None) -> TrialConfig:
        """The trial of ``keywords`` at ``case`` (dr [mm], theta [deg], seed); None: any valid case."""
        k = dict(keywords)
        condition_options = {"--preset": k.pop("preset")}
        condition_options |= {
            CONDITION_KEYWORDS[name]: k.pop(name) for name in list(k) if name in CONDITION_KEYWORDS
        }
        size = k.pop("peg_size")
        delay = condition_options.get("--sensor-delay")
        if delay is not None and (not isinstance(delay, int | float) or delay != round(delay)):
            raise InvalidParameterError(
                "sensor_delay", delay, "a whole number of ms >= 0 (the simulator's 1 ms steps)"
            )
        dr, theta, seed = case if case is not None else (0.5 * float(k["clearance"]) / 4.0, 0.0, 0)
        with _as_keywords():
            return trial_config(
                method=AGENT, dr_mm=dr, theta_deg=theta, seed=seed, clearance_mm=k["clearance"],
                peg_radius_mm=k["peg_radius"], time_limit_s=k["time_limit"], retries=k["retries"],
                q_noise=k["q_noise"], dq_noise=k["dq_noise"], tau_noise=k["tau_noise"],
                condition_options=condition_options, robot=k["robot"], peg_shape_name=k["peg_shape"],
                peg_size=None if size is None else str(size),
            )  # fmt: skip

    def _grid(
        self, grid: str, grid_seed: int | None, grid_n: int | None, radii: int | None, angles: int | None
    ) -> list[Displacement]:
        Bound(choices=("paper", "random")).check("grid", grid)
        other = (
            {"grid_seed": grid_seed, "grid_n": grid_n}
            if grid == "paper"
            else {"radii": radii, "angles": angles}
        )
        for name, value in other.items():
            if value is not None:
                raise InvalidParameterError(name, value, f"nothing with grid={grid!r}")
        dr_min, dr_max = paper_dr_range(self.scene)
        if grid == "paper":
            radii, angles = (
                (_PAPER_GRID[0] if radii is None else radii),
                (_PAPER_GRID[1] if angles is None else angles),
            )
            for name, value in (("radii", radii), ("angles", angles)):
                (bound_of(SweepConfig, name) or Bound()).check(name, value)
            return paper_displacements(radii, angles, dr_min, dr_max)
        n = _RANDOM_DRAWS if grid_n is None else grid_n
        (bound_of(SweepConfig, "grid_seed") or Bound(low=0, integer=True)).check("grid_seed", grid_seed or 0)
        Bound(low=1, integer=True).check("grid_n", n)
        return random_displacements(grid_seed or 0, n, dr_min, dr_max)

    # --- the cases --------------------------------------------------------------------------------

    def paper_cases(
        self, radii: int = _PAPER_GRID[0], angles: int = _PAPER_GRID[1], seed: int = 0
    ) -> Iterator[dict[str, Any]]:
        """The paper's grid as reset options ``{"dr": mm, "theta": deg, "seed": s}``, radius by radius.

        Over the paper's dr range scaled to the peg (:func:`~peg_search.experiment.sweep.paper_dr_range`),
        every case with the trial seed ``seed``, as ``peg-search sweep`` runs them.
        """
        dr_min, dr_max = paper_dr_range(self.scene)
        yield from _options(paper_displacements(radii, angles, dr_min, dr_max, seed))

    def held_out_cases(self, seed: int = 0, n: int = _RANDOM_DRAWS) -> Iterator[dict[str, Any]]:
        """A held-out set as reset options: ``peg-search sweep --grid random --grid-seed SEED --n N``'s cases.

        Draws uniform over the area of the paper's annulus, each with its own trial seed
        (:func:`~peg_search.experiment.displacements.random_displacements`); train on another seed.
        """
        dr_min, dr_max = paper_dr_range(self.scene)
        yield from _options(random_displacements(seed, n, dr_min, dr_max))

    # --- the robot's side, as public as the strategies have it ------------------------------------

    @property
    def knowledge(self) -> RobotKnowledge:
        """What the robot is told for this episode (the FSM and the agent's strategy are built from it)."""
        return self._running().knowledge

    @property
    def robot_dynamics(self) -> Dynamics:
        """The robot's own model of its arm (kinematics and Jacobians of q), apart from the law's."""
        self._running()
        assert self._rig is not None
        return self._rig[2]

    @property
    def trial_config(self) -> TrialConfig:
        """The episode's trial: the experiment's side, the true hole included (for records, not agents)."""
        return self._running().config

    @property
    def randomized(self) -> dict[str, float]:
        """This episode's draws of ``randomize``, by keyword, in the keywords' units."""
        self._running()
        return dict(self._drawn)

    def result(self) -> TrialResult:
        """The episode's trial result once it has ended (log, metrics, outcome: for records)."""
        if self._result is None:
            raise PegSearchError("the episode has not ended")
        return self._result

    def _running(self) -> TrialRunner:
        if self._runner is None:
            raise PegSearchError("call reset() first")
        return self._runner

    # --- the episode ------------------------------------------------------------------------------

    def _case(self, options: Mapping[str, Any]) -> tuple[float, float, int]:
        """(dr [mm], theta [deg], trial seed) from the reset options, or drawn from the grid."""
        unknown = sorted(set(options) - {"dr", "theta", "seed"})
        if unknown:
            raise UnknownNameError("reset option", unknown[0], ("dr", "theta", "seed"))
        if ("dr" in options) != ("theta" in options):
            raise InvalidParameterError("options", dict(options), "both dr [mm] and theta [deg], or neither")
        rng = self.np_random
        if "dr" in options:
            dr, theta = float(options["dr"]), float(options["theta"])
        else:
            case = self.grid[int(rng.integers(len(self.grid)))]
            dr, theta = case.dr * 1e3, math.degrees(case.theta)
        seed = options.get("seed")
        return dr, theta, int(rng.integers(2**31)) if seed is None else seed

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start a trial: the arm at rest above p_hat, before the Approach.

        Args:
            seed: Seeds the env's generator (cases from the grid, trial seeds, randomisation).
            options: ``dr`` [mm] and ``theta`` [deg] for a fixed case, and ``seed``, the trial's
                (its noise, bias and model-error signs); without them a case of the grid and a
                seed from the env's generator.
        """
        super().reset(seed=seed)
        case = self._case(options or {})
        rng = self.np_random
        self._drawn = {
            k: self._rounded(k, float(rng.uniform(low, high))) for k, (low, high) in self.randomize.items()
        }
        config = self._config({**self.keywords, **self._drawn}, case)
        key = (config.scene, config.noise, config.conditions, config.seed)
        if self._rig is None or self._rig[0] != key:
            rig = Rig.build(config.scene, config.noise, config.seed, config.conditions)
            self._rig = (key, rig, Dynamics(rig.dynamics.model))
        self._runner = runner = TrialRunner(config, self._rig[1])
        if not isinstance(runner.strategy, AgentSearch):
            raise PegSearchError(f"the trial's strategy is {type(runner.strategy).__name__}, not the agent's")
        self._agent = runner.strategy
        self._result = None
        return self._observation(), self._info()

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """One FSM tick with ``action`` (clipped to the space) as the search's command.

        Returns:
            (observation, reward, terminated, truncated, info): reward -time_cost per simulated
            second; at the end +success_bonus for a truth-checked Finish, and for any other
            termination (Fail, a Finish the truth refutes, divergence) the cost of the rest of the
            time limit; truncated at the time limit. The final ``info`` carries ``outcome``,
            ``reason``, ``success``, ``metrics`` (the paper's), ``case`` and ``randomized``.
        """
        runner, agent = self._running(), self._agent
        if runner.done:
            raise PegSearchError("the episode has ended: call reset()")
        assert agent is not None
        values = np.asarray(action, dtype=np.float64)
        low, high = self.action_bounds
        if values.shape != low.shape or not np.isfinite(values).all():
            raise InvalidParameterError("action", action, f"finite numbers of shape {low.shape}")
        agent.act(np.clip(values, low, high))
        sim = runner.sim
        start = sim.time
        ended = runner.tick()
        reward = -self.time_cost * (sim.time - start)
        observation, info = self._observation(), self._info()
        if not ended:
            return observation, reward, False, False, info
        self._result = result = runner.result()
        truncated = result.outcome == "timeout"
        if result.outcome == "success":
            reward += self.success_bonus
        elif not truncated:
            reward -= self.time_cost * max(0.0, runner.config.time_limit - sim.time)
        info |= {
            "outcome": result.outcome, "reason": result.reason, "success": result.outcome == "success",
            "metrics": result.metrics._asdict(),
            "case": {"dr_mm": result.dr_mm, "theta_deg": result.theta_deg, "seed": runner.config.seed},
            "randomized": dict(self._drawn),
        }  # fmt: skip
        return observation, reward, not truncated, truncated, info

    def _searching(self) -> bool:
        return self._running().fsm.state not in _FSM_STATES

    def _info(self) -> dict[str, Any]:
        return {"state": self._running().fsm.state, "searching": self._searching()}

    def _observation(self) -> dict[str, np.ndarray]:
        """What the robot side sees now: the reading the next tick's FSM gets, and what follows from it.

        The simulator hands out the same reading to every call at one simulated time, so this is
        the very observation of the next tick (noise and delay included), with no draw of its own.
        """
        runner = self._running()
        assert self._rig is not None and self._agent is not None
        reading: Observation = runner.sim.observe()
        kin = self._rig[2].peg_kinematics(reading.q, reading.dq)
        start = self._agent.search_start
        flat = np.concatenate((
            (reading.time, 0.0 if start is None else reading.time - start, 1.0 if self._searching() else 0.0),
            reading.q, reading.dq, reading.tau_ext, kin.position_peg_in_world,
            kin.rotation_peg_to_world.reshape(9), kin.twist_peg_in_world,
            estimate_wrench(kin.jacobian_peg_in_world, reading.tau_ext), runner.knowledge.p_hole_estimate_in_world,
        ))  # fmt: skip
        np.clip(flat, self._low, self._high, out=flat)
        return {name: flat[part] for name, part in self._parts}


#: The observation's entries in the order :meth:`PegSearchEnv._observation` builds them.
OBSERVATION_ORDER = (
    "time", "search_time", "searching", "q", "dq", "tau_ext", "position_peg", "rotation_peg", "twist_peg",
    "wrench_peg", "p_hat",
)  # fmt: skip


def _flat_layout(space: spaces.Dict) -> tuple[list[tuple[str, slice]], np.ndarray, np.ndarray]:
    """Each entry's slice in the flat vector of :data:`OBSERVATION_ORDER`, and the vector's bounds."""
    parts, lows, highs, at = [], [], [], 0
    for name in OBSERVATION_ORDER:
        box = space[name]
        assert isinstance(box, spaces.Box)
        parts.append((name, slice(at, at + box.shape[0])))
        lows.append(box.low)
        highs.append(box.high)
        at += box.shape[0]
    return parts, np.concatenate(lows), np.concatenate(highs)


def _options(cases: list[Displacement]) -> Iterator[dict[str, Any]]:
    for case in cases:
        yield {"dr": case.dr * 1e3, "theta": math.degrees(case.theta), "seed": case.seed}
