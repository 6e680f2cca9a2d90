"""The agent's search strategy and its action: one bounded vector in physical units, one command.

The environment's trial runs the FSM as every trial does; its search strategy is
:class:`AgentSearch`, whose :meth:`~AgentSearch.step` returns the command of the agent's latest
action. An action is the search command every built-in strategy gives (a press on the plate,
``SearchContext.press_at``, or a push on the peg's rim with lowered roll and pitch stiffness), as
one vector of :data:`ACTION_FIELDS`:

.. math::

    x_d = \\hat p + (o_x, o_y, z_0 - \\hat p_z), \\quad v_d = (v_x, v_y, 0, 0, 0, 0), \\quad
    F = (f_x, f_y, f_z, m_x, m_y, m_z) \\text{ at } {}^P a, \\quad
    \\varphi_d = \\varphi_{down} + (\\delta\\phi, \\delta\\theta, \\delta\\psi)

with p_hat the estimate the robot is told, z_0 the height of {P} when the search began (the
press's vertical stiffness is zero: the force presses, as in every strategy), and the gains the
FSM's press gains with roll and pitch stiffness and damping replaced by the action's. A
``give_up`` of 0.5 or more ends the search as the strategies' failures do (Fail, or Reset while
retries remain). :func:`command_of` turns an action into its command, :func:`action_of` a
strategy's command back into the action (for :class:`~peg_search.gym.expert.ExpertPolicy`), and
:func:`action_bounds` gives each field's bounds for a geometry.

Nothing here reads the simulator: the strategy sees what every strategy sees
(``tests/test_honesty.py`` holds the same rule for ``strategies/``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from peg_search.control.dynamics import PegKinematics
from peg_search.control.fsm import FsmConfig
from peg_search.control.impedance import PEG_DOWN_RPY, Command, ImpedanceGains, wrap_angle
from peg_search.control.knowledge import NominalGeometry
from peg_search.control.sensing import Observation
from peg_search.errors import PegSearchError
from peg_search.strategies import STRATEGIES, SearchAction, SearchContext, SearchStrategy, StrategyEntry
from peg_search.strategies.base import MAX_PATH_SPEED

__all__ = [
    "ACTION_FIELDS",
    "AGENT",
    "AgentConfig",
    "AgentSearch",
    "UnrepresentableCommandError",
    "action_bounds",
    "action_of",
    "command_of",
    "hold_action",
]

#: The registry name of the agent's strategy, and its FSM phase.
AGENT, AGENT_PHASE = "agent", "Agent"


class ActionField(NamedTuple):
    """One component of the action vector.

    Attributes:
        name: Its name.
        unit: Its unit.
        doc: What it sets.
    """

    name: str
    unit: str
    doc: str


#: The action's components, in order.
ACTION_FIELDS: tuple[ActionField, ...] = (
    ActionField("offset_x", "m", "x_d - p_hat along {W}'s x: where {P} is held on the plate"),
    ActionField("offset_y", "m", "x_d - p_hat along {W}'s y"),
    ActionField("velocity_x", "m/s", "v_d along x: the setpoint's feed-forward velocity"),
    ActionField("velocity_y", "m/s", "v_d along y"),
    ActionField("force_x", "N", "feed-forward force on the peg at {a}, in {W}"),
    ActionField("force_y", "N", "feed-forward force along y"),
    ActionField("force_z", "N", "feed-forward force along z (negative: pressing down)"),
    ActionField("moment_x", "N m", "feed-forward moment about {W}'s x"),
    ActionField("moment_y", "N m", "feed-forward moment about y"),
    ActionField("moment_z", "N m", "feed-forward moment about z"),
    ActionField("point_x", "m", "{a}, where the force acts, in {P} (a rim point for a push)"),
    ActionField("point_y", "m", "{a} along {P}'s y"),
    ActionField("point_z", "m", "{a} along {P}'s z (the peg's axis)"),
    ActionField("tilt_stiffness", "N m/rad", "K_p of roll and pitch (the press's: stiff; a push's: low)"),
    ActionField("tilt_damping", "N m s/rad", "K_d about {P}'s x and y"),
    ActionField("roll", "rad", "roll of the orientation setpoint from the peg pointing straight down"),
    ActionField("pitch", "rad", "pitch of the setpoint from pointing down"),
    ActionField("yaw", "rad", "yaw of the setpoint from pointing down"),
    ActionField("give_up", "-", "0.5 or more: the search fails (Fail, or Reset while retries remain)"),
)
_INDEX = {f.name: i for i, f in enumerate(ACTION_FIELDS)}
_OFFSET, _VELOCITY, _WRENCH, _POINT = slice(0, 2), slice(2, 4), slice(4, 10), slice(10, 13)
_STIFFNESS, _DAMPING, _RPY, _GIVE_UP = 13, 14, slice(15, 18), 18

#: Margin of the setpoint's reach beyond the peg's and the hole's circumscribed radii [m].
REACH_MARGIN = 0.005
#: Largest feed-forward speed of the setpoint [m/s]: the fastest any strategy may drag the peg
#: (``strategies.base.MAX_PATH_SPEED``, which spiral's and Lissajous's configs are checked against;
#: belief's Move peaks at 0.04 m/s, tilt's at its ``move_speed``, 5 mm/s).
MAX_SPEED = MAX_PATH_SPEED
#: Largest downward feed-forward force [N]: belief's push at its config's ceiling (``force`` at
#: most 200 N; its default boost ramps to 100 N, tilt's rim force is 15 N, a seat 15 N) with room
#: for the tare of the model's error (belief's ``tare`` subtracts the free-air wrench).
MAX_PUSH = 250.0
#: Largest lateral and upward feed-forward force [N]: no strategy commands one but the tare (the
#: free-air wrench of a wrong model taken off), well below this.
MAX_LATERAL_FORCE = MAX_LIFT = 30.0
#: Largest feed-forward moment [N m]: likewise only the tare's (its moment, and its force's about {a}).
MAX_MOMENT = 5.0
#: Largest turn of the orientation setpoint from pointing down, per angle [rad]: every orientation.
#: Tilt, spiral, Lissajous, the blind paths and the FSM hold the peg pointing down (``rpy_d`` of the
#: context), but belief's flush seat then holds the orientation the face settled in
#: (``rpy_of`` of the measured pose), which no constant bounds: a face tipped at a hole's edge
#: under the realistic preset held pitch -0.224 rad. So roll and yaw span what ``wrap_angle``
#: returns, [-pi, pi), and pitch what ``rpy_of`` returns, [-pi/2, pi/2].
MAX_ROLL = MAX_YAW = math.pi
MAX_PITCH = 0.5 * math.pi


def _outer_radius(geometry: NominalGeometry, footprint_of: str) -> float:
    """The circumscribed radius of the peg's or the hole's nominal cross-section [m]."""
    footprint = getattr(geometry, f"{footprint_of}_footprint")
    if footprint is None:
        return float(getattr(geometry, f"{footprint_of}_radius"))
    return float(np.max(np.linalg.norm(footprint.vertices_xy, axis=1)))


def action_bounds(geometry: NominalGeometry, fsm: FsmConfig) -> tuple[np.ndarray, np.ndarray]:
    """The bounds (low, high) of every action component, from what the robot is told.

    The setpoint's offset reaches the peg's and the hole's circumscribed radii plus
    :data:`REACH_MARGIN` from p_hat (every hole whose face the peg can touch at the start lies
    within their sum; the built-in strategies stay inside it, tilt's overshoot included); {a} lies
    within the peg's circumscribed radius; roll and pitch stiffness and damping reach the press
    gains' (stiff, ``fsm.press_gains``) from zero; the orientation's turn spans every orientation
    (:data:`MAX_PITCH`: belief's flush seat holds the pose the face settled in).

    Args:
        geometry: The nominal geometry.
        fsm: The FSM's parameters (its press gains).
    """
    reach = _outer_radius(geometry, "peg") + _outer_radius(geometry, "hole") + REACH_MARGIN
    rim = _outer_radius(geometry, "peg")
    gains = fsm.press_gains
    high = np.array([
        reach, reach, MAX_SPEED, MAX_SPEED, MAX_LATERAL_FORCE, MAX_LATERAL_FORCE, MAX_LIFT,
        MAX_MOMENT, MAX_MOMENT, MAX_MOMENT, rim, rim, rim, gains.stiffness_rotation[0],
        gains.damping_rotation_in_tool[0], MAX_ROLL, MAX_PITCH, MAX_YAW, 1.0,
    ])  # fmt: skip
    low = -high
    low[_INDEX["force_z"]] = -MAX_PUSH
    low[[_STIFFNESS, _DAMPING, _GIVE_UP]] = 0.0
    return low, high


def hold_action(context: SearchContext | None, press_force: float, gains: ImpedanceGains) -> np.ndarray:
    """The action that presses where the search began (or at p_hat, without a context), as the FSM's settle does.

    Args:
        context: The search's context, or None before the search.
        press_force: The downward force [N].
        gains: The press gains.
    """
    action = np.zeros(len(ACTION_FIELDS))
    if context is not None:
        action[_OFFSET] = context.position_start_in_world[:2] - context.p_hole_estimate_in_world[:2]
    action[_INDEX["force_z"]] = -press_force
    action[_STIFFNESS] = gains.stiffness_rotation[0]
    action[_DAMPING] = gains.damping_rotation_in_tool[0]
    return action


class _GainsCache:
    """The press gains with one roll-pitch stiffness and damping, made once per distinct pair."""

    def __init__(self, press: ImpedanceGains) -> None:
        self.press = press
        self._key: tuple[float, float] | None = None
        self._gains = press

    def __call__(self, stiffness: float, damping: float) -> ImpedanceGains:
        if self._key != (stiffness, damping):
            p = self.press
            self._gains = dataclasses.replace(
                p,
                stiffness_rotation=(stiffness, stiffness, p.stiffness_rotation[2]),
                damping_rotation_in_tool=(damping, damping, p.damping_rotation_in_tool[2]),
            )
            self._key = (stiffness, damping)
        return self._gains


def command_of(action: np.ndarray, context: SearchContext, gains: _GainsCache | None = None) -> Command:
    """The impedance command of ``action`` in the search begun with ``context``.

    Args:
        action: The action, shape (len(ACTION_FIELDS),), in the units of :data:`ACTION_FIELDS`.
        context: The search's context (p_hat, the start, the press gains).
        gains: A cache of gains to reuse (None: made for this call).
    """
    gains = gains or _GainsCache(context.press_gains)
    p_hat = context.p_hole_estimate_in_world
    position = np.array([p_hat[0] + action[0], p_hat[1] + action[1], context.position_start_in_world[2]])
    twist = np.zeros(6)
    twist[:2] = action[_VELOCITY]
    return Command(
        position,
        PEG_DOWN_RPY + action[_RPY],
        gains(float(action[_STIFFNESS]), float(action[_DAMPING])),
        twist_d_in_world=twist,
        wrench_ff_in_world=action[_WRENCH],
        point_ff_in_peg=action[_POINT],
    )


class UnrepresentableCommandError(PegSearchError):
    """A strategy's command has no action: it sets something the action cannot (named in the message)."""


def action_of(
    command: Command, context: SearchContext, give_up: bool, bounds: tuple[np.ndarray, np.ndarray]
) -> np.ndarray:
    """The action whose command (:func:`command_of`) is ``command``, to rounding.

    Args:
        command: A search strategy's command.
        context: Its search's context.
        give_up: Whether the strategy gave up with it.
        bounds: The action's bounds (:func:`action_bounds`).

    Raises:
        UnrepresentableCommandError: The command holds {P} at another height than the search's
            start, moves the setpoint vertically or turns it, changes gains other than roll's and
            pitch's (or those two differently), sets a posture, or a component lies outside the
            bounds; the message names what.
    """
    press = context.press_gains
    k, d = command.gains.stiffness_rotation[0], command.gains.damping_rotation_in_tool[0]
    if command.gains != _GainsCache(press)(k, d):
        raise UnrepresentableCommandError(
            f"the command's gains {command.gains} differ from the press gains in more than one roll and pitch "
            "stiffness and damping"
        )
    if command.position_d_in_world[2] != context.position_start_in_world[2]:
        raise UnrepresentableCommandError(
            f"the command holds {{P}} at z = {command.position_d_in_world[2]:.6f} m, not at the search's start "
            f"height {context.position_start_in_world[2]:.6f} m"
        )
    if np.any(command.twist_d_in_world[2:] != 0.0) or command.q_null is not None:
        raise UnrepresentableCommandError(
            "the command moves the setpoint vertically, turns it, or sets a posture"
        )
    action = np.empty(len(ACTION_FIELDS))
    action[_OFFSET] = command.position_d_in_world[:2] - context.p_hole_estimate_in_world[:2]
    action[_VELOCITY] = command.twist_d_in_world[:2]
    action[_WRENCH] = command.wrench_ff_in_world
    action[_POINT] = command.point_ff_in_peg
    action[_STIFFNESS], action[_DAMPING] = k, d
    action[_RPY] = wrap_angle(command.rpy_d - PEG_DOWN_RPY)
    action[_GIVE_UP] = 1.0 if give_up else 0.0
    low, high = bounds
    slack = 1e-9 * np.maximum(
        1.0, np.abs(high - low)
    )  # rounding, e.g. a blend of gains ending at the press's
    outside = np.flatnonzero((action < low - slack) | (action > high + slack))
    if outside.size:
        i = int(outside[0])
        f = ACTION_FIELDS[i]
        raise UnrepresentableCommandError(
            f"the command's {f.name} = {action[i]:.6g} {f.unit} lies outside the action's bounds "
            f"[{low[i]:.6g}, {high[i]:.6g}]"
        )
    return np.clip(action, low, high)


@dataclass(frozen=True)
class AgentConfig:
    """The agent's strategy's config: nothing that changes what it does.

    Attributes:
        policy: Who chose the actions, for the record (``trial.json``), e.g. ``"belief expert"``.
    """

    policy: str = "agent"


class AgentSearch(SearchStrategy):
    """The search strategy whose commands are an outside agent's actions (:mod:`peg_search.gym`).

    :meth:`act` sets the action; each :meth:`step` returns its command, or the FSM's settle press
    (:func:`hold_action`) until the first action. It decides nothing and reads nothing but the
    context it is started with.

    Args:
        config: Its config (a label).
    """

    name: ClassVar[str] = AGENT

    def __init__(self, config: AgentConfig | None = None) -> None:
        self.config = config or AgentConfig()
        self.context: SearchContext | None = None
        self._action: np.ndarray | None = None
        self._gains: _GainsCache | None = None
        #: The trial time when the search began [s], once it has (the FSM's time argument is
        #: counted from it).
        self.search_start: float | None = None

    def act(self, action: np.ndarray) -> None:
        """Set the action for the next :meth:`step` (and every one after, until the next)."""
        self._action = action

    def start(self, context: SearchContext) -> None:
        """Begin a search (again, after a Reset) from ``context``."""
        self.context = context
        self._gains = _GainsCache(context.press_gains)
        self.search_start = None

    def step(self, time: float, observation: Observation, kinematics: PegKinematics) -> SearchAction:
        """The command of the latest action; a failure once it gives up."""
        context = self.context
        if context is None or self._gains is None:
            raise PegSearchError("the agent's strategy stepped before its start")
        if self.search_start is None:
            self.search_start = observation.time - time
        action = self._action
        if action is None:
            return SearchAction(AGENT_PHASE, context.press_at(context.position_start_in_world[:2]))
        failure = "the agent gave up" if action[_GIVE_UP] >= 0.5 else None
        return SearchAction(AGENT_PHASE, command_of(action, context, self._gains), failure)


if AGENT not in STRATEGIES:
    STRATEGIES.add(
        StrategyEntry(
            name=AGENT,
            factory=AgentSearch,
            config_type=AgentConfig,
            phases={AGENT_PHASE: "#00897b"},
            summary="an outside agent's actions through peg_search.gym (docs/learning.md)",
        )
    )
