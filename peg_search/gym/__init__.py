"""A Gymnasium environment on the trial's own protocol: ``peg_search/PegSearch-v0`` (``docs/learning.md``).

Importing this package (it needs the ``gym`` extra, ``pip install -e ".[gym]"``) registers the
environment with Gymnasium and the agent's search strategy (``agent``) with the strategy registry:

.. code-block:: python

    import gymnasium as gym
    import peg_search.gym

    env = gym.make("peg_search/PegSearch-v0", preset="realistic")
    expert = peg_search.gym.ExpertPolicy("belief", env.unwrapped)
    observation, info = env.reset(seed=0, options={"dr": 6.6, "theta": -137.0})
"""

from __future__ import annotations

import gymnasium

from peg_search.gym.agent import ACTION_FIELDS, AgentConfig, AgentSearch, UnrepresentableCommandError
from peg_search.gym.env import CONDITION_KEYWORDS, RANDOMIZABLE, PegSearchEnv
from peg_search.gym.expert import ExpertPolicy
from peg_search.gym.record import EpisodeRecorder, evaluate, run_episode

__all__ = [
    "ACTION_FIELDS",
    "CONDITION_KEYWORDS",
    "ENV_ID",
    "RANDOMIZABLE",
    "AgentConfig",
    "AgentSearch",
    "EpisodeRecorder",
    "ExpertPolicy",
    "PegSearchEnv",
    "UnrepresentableCommandError",
    "evaluate",
    "run_episode",
]

#: The environment's Gymnasium id.
ENV_ID = "peg_search/PegSearch-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="peg_search.gym.env:PegSearchEnv")
