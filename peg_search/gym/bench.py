"""The environment's cost: one ``env.step`` against the trial's own tick, on the same trajectory.

``python -m peg_search.gym.bench`` runs a spiral episode through the environment once with
:class:`~peg_search.gym.expert.ExpertPolicy` to record its actions, then, ``repeats`` times,
replays those actions through :meth:`PegSearchEnv.step` (the policy not timed), timing each step
and the trial's tick inside it (:meth:`~peg_search.experiment.trial.TrialRunner.tick`: the FSM and
the agent's command, then the twenty 1 ms control steps: sensing, the impedance law, logging,
``mj_step``); the rest of the step is the environment's own (the observation, the action). Beside
it, tick by tick so that both meet the same load, the same trial runs natively with the spiral
strategy in the FSM, on the same trajectory. It prints the least mean cost of each per tick over
the repeats (the machine's other load only adds) and the median over the repeats of the ratios.
It prints figures; it is never a timed test.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np

from peg_search.experiment.trial import TrialConfig, TrialRunner
from peg_search.gym.env import PegSearchEnv
from peg_search.gym.expert import ExpertPolicy

__all__ = ["run_env_benchmark"]


def _record(env: PegSearchEnv, options: dict[str, Any]) -> list[np.ndarray]:
    policy = ExpertPolicy("spiral", env)
    observation, _ = env.reset(seed=0, options=options)
    actions = []
    while True:
        action = policy(observation)
        actions.append(action)
        observation, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            return actions


def _time_both(
    env: PegSearchEnv, options: dict[str, Any], actions: list[np.ndarray], config: TrialConfig
) -> tuple[float, float, float]:
    """Wall times [s]: the env's steps, the ticks inside them, and the native trial's ticks.

    The env's steps and the native ticks alternate tick by tick, so that both meet the same load
    from the machine's other work, moment by moment.
    """
    env.reset(seed=0, options=options)
    inside = env._running()
    tick = inside.tick
    in_ticks = 0.0

    def timed_tick() -> bool:
        nonlocal in_ticks
        start = time.perf_counter()
        ended = tick()
        in_ticks += time.perf_counter() - start
        return ended

    inside.tick = timed_tick  # type: ignore[method-assign]
    runner = TrialRunner(config)
    env_total = native_total = 0.0
    for action in actions:
        start = time.perf_counter()
        env.step(action)
        middle = time.perf_counter()
        runner.tick()
        native_total += time.perf_counter() - middle
        env_total += middle - start
    return env_total, in_ticks, native_total


def run_env_benchmark(repeats: int = 5, dr_mm: float = 3.0, theta_deg: float = -60.0) -> dict[str, Any]:
    """Time env steps against the native trial's ticks over one spiral trial.

    Args:
        repeats: Interleaved repeats of each timing [-].
        dr_mm: The case's dr [mm].
        theta_deg: Its theta [deg].

    Returns:
        ``ticks``, ``outcome``; ``env_step_us``, ``tick_inside_us`` (the trial's tick inside the
        env's step) and ``native_tick_us`` (the native trial's tick), each the least mean over the
        repeats [us]; ``ratio``, the median over the repeats of the env's steps' time over their
        own ticks' (``ratios``, each repeat's, sorted), and ``ratio_native``, over the native
        trial's ticks' (``ratios_native``).
    """
    env = PegSearchEnv()
    options = {"dr": dr_mm, "theta": theta_deg, "seed": 0}
    actions = _record(env, options)
    outcome = env.result().outcome
    config = TrialConfig(method="spiral", dr=dr_mm * 1e-3, theta=math.radians(theta_deg))
    times = [_time_both(env, options, actions, config) for _ in range(repeats)]
    n = len(actions)
    inside = sorted(e / t for e, t, _ in times)
    native = sorted(e / t for e, _, t in times)
    return {
        "ticks": n, "outcome": outcome, "env_step_us": 1e6 * min(e for e, _, _ in times) / n,
        "tick_inside_us": 1e6 * min(t for _, t, _ in times) / n,
        "native_tick_us": 1e6 * min(t for _, _, t in times) / n,
        "ratio": float(np.median(inside)), "ratios": inside,
        "ratio_native": float(np.median(native)), "ratios_native": native,
    }  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    """Print the benchmark's figures (``--json``: one JSON line)."""
    parser = argparse.ArgumentParser(
        prog="python -m peg_search.gym.bench", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    figures = run_env_benchmark(args.repeats)
    if args.json:
        print(json.dumps(figures))
        return

    def listed(ratios: list[float]) -> str:
        return ", ".join(f"{r:.3f}" for r in ratios)

    print(
        f"spiral trial, {figures['ticks']} ticks ({figures['outcome']}), medians of {args.repeats} repeats:\n"
        f"  env.step {figures['env_step_us']:.0f} us over its own tick {figures['tick_inside_us']:.0f} us: "
        f"{figures['ratio']:.3f}x ({listed(figures['ratios'])})\n"
        f"  env.step over the native trial's tick {figures['native_tick_us']:.0f} us (alternated): "
        f"{figures['ratio_native']:.3f}x ({listed(figures['ratios_native'])})"
    )


if __name__ == "__main__":
    main()
