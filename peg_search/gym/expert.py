"""A registered search strategy as a policy of the environment: observation in, action out.

:class:`ExpertPolicy` keeps its own FSM and strategy (built, as every trial's, from the
:class:`~peg_search.control.knowledge.RobotKnowledge` the environment tells the robot, and the
robot's own model of its arm) and feeds them every observation the environment hands out; the two
FSMs see the same readings, so they stay in the same state, tick by tick. In the search, the
strategy's command becomes the action (:func:`~peg_search.gym.agent.action_of`); in the FSM's own
states the action is a hold (the environment does not use it). It sees nothing else: no simulator,
no true hole.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from peg_search.cli.flags import trial_config
from peg_search.control.dynamics import Dynamics, PegKinematics
from peg_search.control.fsm import InsertionFsm
from peg_search.control.knowledge import RobotKnowledge
from peg_search.control.sensing import Observation
from peg_search.errors import InvalidParameterError, UnknownNameError
from peg_search.experiment.trial import check_strategy_for_scene, robot_fsm
from peg_search.gym.agent import AGENT, action_of, hold_action
from peg_search.gym.env import PegSearchEnv, _as_keywords
from peg_search.strategies import STRATEGIES, BeliefSnapshot, SearchAction, SearchContext, SearchStrategy

__all__ = ["ExpertPolicy", "observation_reading"]


def observation_reading(observation: dict[str, np.ndarray]) -> Observation:
    """The proprioceptive reading inside an environment's observation."""
    return Observation(
        float(observation["time"][0]), observation["q"], observation["dq"], observation["tau_ext"]
    )


class _Watched(SearchStrategy):
    """A strategy that keeps the context it was started with and its last answer, otherwise itself."""

    name: ClassVar[str] = "watched"

    def __init__(self, inner: SearchStrategy) -> None:
        self.inner = inner
        self.context: SearchContext | None = None
        self.last: tuple[float, SearchAction] | None = None  # (trial time, answer)

    def start(self, context: SearchContext) -> None:
        self.context = context
        self.inner.start(context)

    def step(self, time: float, observation: Observation, kinematics: PegKinematics) -> SearchAction:
        action = self.inner.step(time, observation, kinematics)
        self.last = (observation.time, action)
        return action

    def estimate(self) -> np.ndarray | None:
        return self.inner.estimate()

    def belief_snapshot(self) -> BeliefSnapshot | None:
        return self.inner.belief_snapshot()


class ExpertPolicy:
    """A registered strategy (``tilt``, ``belief``, ``spiral``, ``lissajous`` or a plugin's) as ``obs -> action``.

    Call it with each observation of an episode, from the reset's on (it notices a new episode by
    the environment's new knowledge); it returns the action its strategy's command is.

    Args:
        method: The strategy's registry name.
        env: The environment (``env.unwrapped``), whose public knowledge it reads each episode.
        config: The strategy's config (None: from ``options``, else its defaults).
        **options: The strategy's ``trial`` flags without ``--`` (dashes as underscores), in their
            units, e.g. ``spiral_speed=2.0``, ``spiral_pitch=0.6``; checked as the CLI checks them.

    Raises:
        UnknownNameError: ``method`` is not registered, or an option is not one of its flags.
        InvalidParameterError: An option's value, or the config for the env's geometry (tilt and a
            square peg), is refused.
    """

    def __init__(self, method: str, env: PegSearchEnv, config: Any = None, **options: Any) -> None:
        entry = STRATEGIES.entry(method)
        if method == AGENT:
            raise InvalidParameterError("method", method, "a strategy that decides (not the agent's own)")
        if not isinstance(env, PegSearchEnv):
            raise InvalidParameterError("env", type(env).__name__, "a PegSearchEnv (pass env.unwrapped)")
        self.method, self.env = method, env
        if config is None:
            flags = {o.flag.lstrip("-").replace("-", "_"): o.flag for o in entry.options}
            unknown = sorted(set(options) - set(flags))
            if unknown:
                raise UnknownNameError(f"option of {method}", unknown[0], flags)
            with _as_keywords():
                config = trial_config(
                    method=method, strategy_options={flags[k]: v for k, v in options.items()}
                ).strategy
        check_strategy_for_scene(config, env.scene)
        self.config = config
        self._knowledge: RobotKnowledge | None = None
        self._fsm: InsertionFsm | None = None
        self._strategy: _Watched | None = None
        self._dynamics: Dynamics | None = None

    @property
    def strategy(self) -> SearchStrategy | None:
        """This episode's strategy (its estimate, its belief), once an episode began."""
        return None if self._strategy is None else self._strategy.inner

    def _begin(self, knowledge: RobotKnowledge) -> None:
        dynamics = self.env.robot_dynamics
        if self._dynamics is None or self._dynamics.model is not dynamics.model:
            self._dynamics = Dynamics(dynamics.model)  # its own data: nothing shared with the env
        mine = dataclasses.replace(knowledge, method=self.method, strategy=self.config)
        self._fsm = fsm = robot_fsm(mine, self._dynamics)
        self._strategy = _Watched(fsm.strategy)
        fsm.strategy = self._strategy  # before any tick: the FSM starts it when the search begins
        self._knowledge = knowledge

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The action for ``observation``: the strategy's command if its FSM searches at this tick."""
        knowledge = self.env.knowledge
        if knowledge is not self._knowledge:
            self._begin(knowledge)
        fsm, watched = self._fsm, self._strategy
        assert fsm is not None and watched is not None
        reading = observation_reading(observation)
        fsm.update(reading)
        low_high = self.env.action_bounds
        if watched.last is None or watched.last[0] != reading.time or watched.context is None:
            return hold_action(watched.context, knowledge.fsm.press_force, knowledge.fsm.press_gains)
        answer = watched.last[1]
        return action_of(answer.command, watched.context, answer.failure is not None, low_high)
