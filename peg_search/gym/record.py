"""Episodes kept in the project's own formats, so that ``plot``, ``video`` and ``report`` read them.

:class:`EpisodeRecorder` writes each finished episode as a trial folder (``log.npz`` and
``trial.json``, :func:`~peg_search.experiment.storage.save_trial`): ``peg-search plot`` and
``peg-search video`` draw it as any trial. :func:`evaluate` runs a policy over a list of cases into
a sweep's store (``results.sqlite``, a row per episode keyed (label, case index, 0), as a random
grid's sweep keys its draws) with each episode's folder under ``logs/``: ``peg-search report``
prints its Table I beside any other policy evaluated into the same folder, and ``peg-search plot``
its polar maps.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from peg_search.errors import InvalidParameterError
from peg_search.experiment.storage import (
    ResultsStore,
    TrialRow,
    check_trial_folder,
    log_folder,
    save_trial,
    trial_parameters,
    versions,
)
from peg_search.experiment.trial import TrialConfig, TrialResult
from peg_search.gym.agent import AgentConfig
from peg_search.gym.env import PegSearchEnv

__all__ = ["EpisodeRecorder", "evaluate", "run_episode"]

#: An episode's policy: observation in, action out.
Policy = Callable[[dict[str, np.ndarray]], np.ndarray]


def _recorded_config(env: PegSearchEnv, label: str) -> TrialConfig:
    """The episode's trial as it is stored: the agent's config names who acted."""
    return dataclasses.replace(env.trial_config, strategy=AgentConfig(policy=label))


class EpisodeRecorder(
    gymnasium.Wrapper[dict[str, np.ndarray], np.ndarray, dict[str, np.ndarray], np.ndarray]
):
    """Save every episode that ends (terminated or truncated) as a trial folder.

    Episode k goes to ``folder/episode-NNNN``, the first such name not taken: nothing is
    overwritten.

    Args:
        env: The environment (a :class:`~peg_search.gym.env.PegSearchEnv`, wrapped or not).
        folder: Where the episodes' folders go.
        label: Who acts, for the record (``trial.json``'s ``strategy.policy``).
    """

    def __init__(self, env: gymnasium.Env[Any, Any], folder: Path, label: str = "agent") -> None:
        super().__init__(env)
        if not isinstance(env.unwrapped, PegSearchEnv):
            raise InvalidParameterError("env", type(env.unwrapped).__name__, "a PegSearchEnv, wrapped or not")
        self.folder, self.label = Path(folder), label
        #: The folders written, in order.
        self.saved: list[Path] = []

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], Any, bool, bool, dict[str, Any]]:
        """Step the environment; save the episode when it ends (its folder in ``info["trial_folder"]``)."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            env = self.env.unwrapped
            assert isinstance(env, PegSearchEnv)
            k = len(self.saved)
            while (self.folder / f"episode-{k:04d}").exists():
                k += 1
            path = self.folder / f"episode-{k:04d}"
            self.saved.append(save_trial(env.result(), _recorded_config(env, self.label), path))
            info = {**info, "trial_folder": str(path)}
        return observation, reward, terminated, truncated, info


def run_episode(env: PegSearchEnv, policy: Policy, options: Mapping[str, Any] | None = None,
                seed: int | None = None) -> TrialResult:  # fmt: skip
    """Run one episode of ``policy`` from a reset with ``options``; returns the trial's result."""
    observation, _ = env.reset(seed=seed, options=dict(options) if options is not None else None)
    while True:
        observation, _, terminated, truncated, _ = env.step(policy(observation))
        if terminated or truncated:
            return env.result()


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=lambda x: list(x) if isinstance(x, tuple) else str(x)))


def evaluate(
    policy: Policy,
    env: PegSearchEnv,
    cases: Iterable[Mapping[str, Any]],
    out: Path,
    label: str,
    logs: bool = True,
) -> ResultsStore:
    """Run ``policy`` once per case into a sweep's store in ``out``; rerun to resume.

    The store's parameters are the environment's keywords and the cases: policies evaluated with
    the same ones share a folder (one row set per ``label``), and a folder of other ones is
    refused (:class:`~peg_search.experiment.storage.StoreError`).

    Args:
        policy: Observation in, action out (an :class:`~peg_search.gym.expert.ExpertPolicy`, a
            learned policy's ``predict``, ...).
        env: The environment (``env.unwrapped``).
        cases: Reset options, each with ``dr``, ``theta`` and ``seed`` (``env.paper_cases()``,
            ``env.held_out_cases(seed, n)``).
        out: The store's folder.
        label: The policy's name in Table I (the rows' ``method``).
        logs: Write each episode's trial folder under ``out/logs/LABEL/`` too.

    Returns:
        The store (open).
    """
    cases = [dict(c) for c in cases]
    for case in cases:
        if not {"dr", "theta", "seed"} <= set(case):
            raise InvalidParameterError("cases", case, "reset options with dr [mm], theta [deg] and seed")
    params = _jsonable({"environment": env.keywords, "randomize": env.randomize, "cases": cases})
    params_hash = hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:16]
    store = ResultsStore(out)
    store.claim(params, params_hash)
    done = store.done()
    recorded = json.dumps(versions())
    for k, case in enumerate(cases):
        if (label, k, 0) in done:
            continue
        result = run_episode(env, policy, case)
        row = TrialRow.from_result(result, i_r=k, i_theta=0, params_hash=params_hash, seed=int(case["seed"]),
                                   versions=recorded)  # fmt: skip
        row = dataclasses.replace(row, method=label)
        if logs:
            folder = log_folder(Path(out), label, k, 0)
            config = _recorded_config(env, label)
            check_trial_folder(folder, trial_parameters(config))
            save_trial(result, config, folder)
            row = dataclasses.replace(row, log_dir=str(folder))
        store.add(row)
    return store
