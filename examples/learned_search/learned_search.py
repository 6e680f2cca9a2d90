"""A learned search on ``peg_search/PegSearch-v0``: train PPO, then meet tilt, belief and spiral on held-out cases.

Three subcommands (``docs/learning.md``, "A learned baseline", gives the budget and the results):

.. code-block:: bash

    pip install torch==2.13.0 && pip install -e examples/learned_search   # torch's CPU build first
    python examples/learned_search/learned_search.py train --out runs/learned --budget-s 1200
    python examples/learned_search/learned_search.py curve --out runs/learned --png docs/figures/learned_search_curve.png
    python examples/learned_search/learned_search.py evaluate --out runs/learned --n 20 --methods learned --time-limit 30
    python examples/learned_search/learned_search.py evaluate --out runs/learned --n 20 --methods tilt,belief,spiral \\
        --experts native --time-limit 150 --within 30

The learning problem is made small, in this file and not in the package (:class:`Reduced`): the
agent moves the press's setpoint on the plate in polar coordinates about p_hat (a radius to head
for within the annulus where the task's holes lie, a speed around p_hat) and chooses how hard it
presses, everything else held as the spiral's command holds it (the FSM's press gains, the peg
pointing straight down, no moment, no give-up):

.. math::

    \\rho^* = \\rho_{lo} + \\tfrac{1 + a_1}{2} (\\rho_{hi} - \\rho_{lo}), \\quad
    \\rho_{k+1} = \\rho_k + \\operatorname{clip}(\\rho^* - \\rho_k, \\pm v_{max} \\Delta t), \\quad
    \\varphi_{k+1} = \\varphi_k + \\frac{v_{max} a_2 \\Delta t}{\\max(\\rho_{k+1}, \\rho_{lo})}

    x_d = \\hat p + \\rho_{k+1} (\\cos\\varphi_{k+1}, \\sin\\varphi_{k+1}), \\quad
    v_d = (x_{d,k+1} - x_{d,k}) / \\Delta t, \\quad
    f_z = -\\left(f_{min} + \\tfrac{1 + a_3}{2} (f_{max} - f_{min})\\right)

with a in [-1, 1]^3, Δt = 20 ms (the FSM's tick), [ρ_lo, ρ_hi] the paper's displacement range
1 mm wider each side (what the robot is told of the task: every hole lies within it), and the
setpoint starting where the peg is when the search begins. A constant action is a circle about
p_hat; a spiral is a₁ growing with the search's time. The observation is one vector of what the
robot sees, scaled to about [-1, 1]: {P}'s position relative to p_hat, the setpoint's offset and
radius, the peg axis's tilt, the external wrench at {P} from tau_ext, {P}'s horizontal speed, the
search's time and the previous action (:data:`FEATURES`). Never the true hole.

The reward is the env's (``time_cost`` 1 per s, so -0.02 a tick; a truth-checked success pays
``success_bonus``, set to 10 here, :data:`SUCCESS_BONUS`; any other termination costs the rest of
the time limit), with two documented changes, both from what the robot sees: the ticks the FSM drives after the
drop (Insert, Finish) are run inside one agent step and their time is not charged to the agent,
which cannot act in them (charging them would make a success cost more than searching on); and a
coverage bonus of :data:`COVERAGE_BONUS` for each 1 mm cell of the plate that {P}'s centre (by
forward kinematics) enters for the first time in the episode, counted only in the annulus where
the task's holes lie around p_hat (the paper's displacement range, 1 mm wider each side): about
7 in all, below the success bonus, so that a policy that sweeps new ground is told so before it
ever finds the hole. Neither reads the true hole.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import peg_search.gym
from peg_search.experiment.report import wilson_interval
from peg_search.experiment.storage import TrialRow
from peg_search.experiment.trial import run_trial
from peg_search.gym import ACTION_FIELDS, ExpertPolicy, PegSearchEnv, evaluate

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the plugin's package, installed or not
from learned_strategy import TRAIN_TIME_LIMIT, PolarSetpoint, annulus

#: Each action field's index in the env's action.
FIELD = {f.name: i for i, f in enumerate(ACTION_FIELDS)}
#: The success bonus of training episodes (the env's default is 1).
SUCCESS_BONUS = 10.0
#: The coverage bonus: its cell's side [m], and its reward per cell first visited [-].
COVERAGE_CELL, COVERAGE_BONUS = 0.001, 0.01
#: The project's held-out grid seed (training draws its cases from grid seed 0).
HELD_OUT_SEED = 2026
#: The experts the learned policy meets.
EXPERTS = ("tilt", "belief", "spiral")
LEARNED = "learned"


class Reduced(PolarSetpoint):
    """The example's small problem over the env's: 3 normalised numbers in, one scaled vector out.

    One per episode stream (it keeps the setpoint's offset and the previous action); it notices a
    new search by ``observation["searching"]`` turning 1. Its maps are :class:`PolarSetpoint`'s,
    which the ``learned`` strategy (``learned_strategy``) calls with the same readings.

    Args:
        env: The environment (``env.unwrapped``).
        time_scale: The search time's scale [s] in the observation.
    """

    def __init__(self, env: PegSearchEnv, time_scale: float = TRAIN_TIME_LIMIT) -> None:
        super().__init__(annulus(env.scene.peg_half_width), time_scale)
        self.env = env

    @staticmethod
    def is_searching(observation: dict[str, np.ndarray]) -> bool:
        """Whether the next action counts (the FSM is in the search)."""
        return bool(observation["searching"][0] >= 0.5)

    def _peg_offset(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return observation["position_peg"][:2] - observation["p_hat"][:2]

    def features(self, observation: dict[str, np.ndarray]) -> np.ndarray:  # type: ignore[override]
        """The scaled observation vector (:data:`FEATURES`), float32, in [-5, 5]."""
        o = observation
        return super().features(o["position_peg"], o["rotation_peg"], o["wrench_peg"], o["twist_peg"],
                                float(o["search_time"][0]), o["p_hat"])  # fmt: skip

    def action(self, reduced: np.ndarray | None, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The env's action for ``reduced`` (None: a hold at the press force where the peg is).

        Outside the search (``searching`` 0) the action is a hold whatever ``reduced`` is; the
        first action of a search starts the setpoint where the peg is.
        """
        knowledge = self.env.knowledge
        gains = knowledge.fsm.press_gains
        full = np.zeros(len(ACTION_FIELDS))
        full[FIELD["tilt_stiffness"]] = gains.stiffness_rotation[0]
        full[FIELD["tilt_damping"]] = gains.damping_rotation_in_tool[0]
        if not self.is_searching(observation) or reduced is None:
            self.stop()
            full[FIELD["offset_x"] : FIELD["offset_y"] + 1] = self._peg_offset(observation)
            full[FIELD["force_z"]] = -knowledge.fsm.press_force
            return full
        offset, velocity, force_z = self.advance(reduced, self._peg_offset(observation))
        full[FIELD["offset_x"] : FIELD["offset_y"] + 1] = offset
        full[FIELD["velocity_x"] : FIELD["velocity_y"] + 1] = velocity
        full[FIELD["force_z"]] = force_z
        return full


class ReducedEnv(gym.Env[np.ndarray, np.ndarray]):
    """The env with :class:`Reduced` in front: one agent step per search tick, the FSM's ticks run inside.

    ``reset`` runs the Approach with holds; a ``step`` that leaves the FSM driving (the drop:
    Insert, Finish) runs it to the end, or to the next search, inside the same step, and does not
    charge its time. Each finished episode is appended to ``log`` (a CSV) if given.

    Args:
        log: The training log's path, or None.
        **keywords: The env's keywords (``gym.make("peg_search/PegSearch-v0", **keywords)``).
    """

    def __init__(self, log: Path | None = None, **keywords: Any) -> None:
        self.inner = gym.make(peg_search.gym.ENV_ID, **keywords).unwrapped
        assert isinstance(self.inner, PegSearchEnv)
        self.reduced = Reduced(self.inner, float(keywords.get("time_limit", TRAIN_TIME_LIMIT)))
        self.observation_space = spaces.Box(-5.0, 5.0, (Reduced.size,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.log = log
        self.started = time.monotonic()
        self.steps = self.ticks = self.episodes = 0
        self._observation: dict[str, np.ndarray] = {}
        self._return = 0.0
        self._annulus = self.reduced.annulus
        self._visited: set[tuple[int, int]] = set()

    def _coverage(self, observation: dict[str, np.ndarray]) -> float:
        """The bonus for {P}'s centre entering a cell of the annulus first this episode."""
        offset = observation["position_peg"][:2] - observation["p_hat"][:2]
        if not self._annulus[0] <= float(np.linalg.norm(offset)) <= self._annulus[1]:
            return 0.0
        cell = (math.floor(offset[0] / COVERAGE_CELL), math.floor(offset[1] / COVERAGE_CELL))
        if cell in self._visited:
            return 0.0
        self._visited.add(cell)
        return COVERAGE_BONUS

    def _tick(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        self.ticks += 1
        return self.inner.step(action)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env and run its Approach; the first observation is the search's."""
        super().reset(seed=seed)
        observation, info = self.inner.reset(seed=seed, options=options)
        while not Reduced.is_searching(observation):
            observation, _, terminated, truncated, info = self._tick(self.reduced.action(None, observation))
            if terminated or truncated:  # ended in the Approach: start again
                observation, info = self.inner.reset(options=options)
        self._observation, self._return = observation, 0.0
        self._visited = set()
        return self.reduced.features(observation), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One search tick with ``action``, and any FSM ticks after it."""
        self.steps += 1
        observation, reward, terminated, truncated, info = self._tick(
            self.reduced.action(action, self._observation)
        )
        while not (terminated or truncated) and not Reduced.is_searching(observation):
            before = float(observation["time"][0])
            observation, fsm_reward, terminated, truncated, info = self._tick(
                self.reduced.action(None, observation)
            )
            charged = self.inner.time_cost * (float(observation["time"][0]) - before)
            reward += float(fsm_reward) + charged  # the FSM's tick: its time is not the agent's
        if Reduced.is_searching(observation):
            reward += self._coverage(observation)
        self._observation = observation
        self._return += float(reward)
        if terminated or truncated:
            self._write(info)
        return self.reduced.features(observation), float(reward), terminated, truncated, info

    def _write(self, info: dict[str, Any]) -> None:
        self.episodes += 1
        if self.log is None:
            return
        fresh = not self.log.exists()
        with self.log.open("a", newline="") as f:
            writer = csv.writer(f)
            if fresh:
                writer.writerow(["episode", "wall_s", "agent_steps", "env_steps", "return", "success",
                                 "search_time_s", "dr_mm", "theta_deg"])  # fmt: skip
            t_s = info["metrics"].get("search_time_s")
            writer.writerow([
                self.episodes, f"{time.monotonic() - self.started:.1f}", self.steps, self.ticks,
                f"{self._return:.3f}", int(info["success"]), "" if t_s is None else f"{t_s:.2f}",
                f"{info['case']['dr_mm']:.2f}", f"{info['case']['theta_deg']:.1f}",
            ])  # fmt: skip


class LearnedPolicy:
    """A trained model as the env's ``obs -> action`` (for :func:`peg_search.gym.evaluate`).

    Args:
        model: A Stable-Baselines3 model (its ``predict``).
        env: The environment (``env.unwrapped``).
        time_scale: The search time's scale the model was trained with [s].
    """

    def __init__(self, model: Any, env: PegSearchEnv, time_scale: float = TRAIN_TIME_LIMIT) -> None:
        self.model, self.reduced = model, Reduced(env, time_scale)

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The model's deterministic action in the search; a hold outside it."""
        if not Reduced.is_searching(observation):
            return self.reduced.action(None, observation)
        features = self.reduced.features(observation)
        reduced, _ = self.model.predict(features, deterministic=True)
        return self.reduced.action(reduced, observation)


# --- train ----------------------------------------------------------------------------------------


def train(args: argparse.Namespace) -> Path:
    """Train PPO for ``--budget-s`` of wall time (or ``--steps`` agent steps, whichever ends first)."""
    if args.grid_seed == HELD_OUT_SEED:
        raise SystemExit(f"--grid-seed {HELD_OUT_SEED} is the project's held-out set: train on another seed")
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)  # one process on one core: the machine is shared
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "train.csv"
    if log.exists():
        log.unlink()
    env = ReducedEnv(log=log, time_limit=args.time_limit, grid="random", grid_seed=args.grid_seed,
                     success_bonus=SUCCESS_BONUS)  # fmt: skip
    env.reset(seed=args.seed)
    model = PPO(
        "MlpPolicy", env, n_steps=args.n_steps, batch_size=min(256, args.n_steps), n_epochs=5,
        learning_rate=3e-4, gamma=0.995, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0,
        policy_kwargs={"net_arch": [64, 64], "log_std_init": 0.0}, seed=args.seed, device="cpu", verbose=0,
    )  # fmt: skip
    started = time.monotonic()

    class Budget(BaseCallback):
        def _on_step(self) -> bool:
            return time.monotonic() - started < args.budget_s

    model.learn(total_timesteps=args.steps, callback=Budget())
    wall = time.monotonic() - started
    path = out / "model.zip"
    model.save(path)
    budget = {
        "algorithm": "PPO", "wall_s": round(wall, 1), "budget_s": args.budget_s, "agent_steps": env.steps,
        "env_steps": env.ticks, "episodes": env.episodes, "time_limit_s": args.time_limit,
        "grid_seed": args.grid_seed, "seed": args.seed, "n_steps": args.n_steps, "torch_threads": 1,
    }  # fmt: skip
    (out / "train.json").write_text(json.dumps(budget, indent=2) + "\n")
    print(json.dumps(budget))
    return path


# --- the learning curve ---------------------------------------------------------------------------


def curve(args: argparse.Namespace) -> Path:
    """Plot the training log: success rate and return over episodes, against agent steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(args.out)
    with (out / "train.csv").open() as f:
        rows = list(csv.DictReader(f))
    steps = np.array([int(r["agent_steps"]) for r in rows])
    success = np.array([int(r["success"]) for r in rows], dtype=float)
    returns = np.array([float(r["return"]) for r in rows])
    window = max(1, min(args.window, len(rows)))
    kernel = np.ones(window) / window
    rate = np.convolve(success, kernel, mode="valid")
    mean_return = np.convolve(returns, kernel, mode="valid")
    info = json.loads((out / "train.json").read_text()) if (out / "train.json").exists() else {}
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
    top.plot(steps, success, "|", color="#9e9e9e", markersize=4, label="episode (1: success)")
    top.plot(steps[window - 1 :], rate, color="#00897b", label=f"success rate, last {window} episodes")
    top.set_ylabel("success")
    top.set_ylim(-0.05, 1.05)
    top.legend(loc="upper left", fontsize=8)
    bottom.plot(steps, returns, ".", color="#9e9e9e", markersize=2, label="episode return")
    bottom.plot(steps[window - 1 :], mean_return, color="#3949ab", label=f"mean of last {window}")
    bottom.set_xlabel("agent steps (search ticks, 20 ms each)")
    bottom.set_ylabel("return")
    bottom.legend(loc="lower right", fontsize=8)
    title = "PPO on peg_search/PegSearch-v0, ideal world, training grid seed 0"
    if info:
        title += (f"\n{info['wall_s'] / 60:.1f} min wall on one core, {info['agent_steps']} agent steps "
                  f"({info['env_steps']} env steps), {info['episodes']} episodes of {info['time_limit_s']:g} s")  # fmt: skip
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    png = Path(args.png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    print(png)
    return png


# --- evaluate -------------------------------------------------------------------------------------


def summary(rows: Sequence[dict[str, Any]], within: float | None = None) -> dict[str, Any]:
    """n, successes, the 95 % Wilson interval and the median T_s of the successes.

    Args:
        rows: The store's rows of one method.
        within: Count only the successes whose trial ended within this [s] (the same trials,
            as if their time limit were this), or None.
    """
    n = len(rows)
    won = [r for r in rows if r["success"] and (within is None or float(r["sim_time_s"]) <= within)]
    low, high = wilson_interval(len(won), n)
    times = [float(r["search_time_s"]) for r in won if r["search_time_s"] is not None]
    median = float(np.median(times)) if times else None
    return {"n": n, "successes": len(won), "wilson95": [round(low, 3), round(high, 3)],
            "median_search_time_s": None if median is None else round(median, 2)}  # fmt: skip


def native_rows(method: str, env: PegSearchEnv, cases: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Run a built-in strategy natively (``run_trial``) on the env's trial of each case: its rows.

    The trial is the env's for the case (``env.trial_config`` after a reset with it: the same
    scene, conditions, case and seed) with the strategy in the agent's place, as ``peg-search
    sweep --grid random`` runs it; for a world whose expert commands the action cannot say
    (:class:`~peg_search.gym.UnrepresentableCommandError`).
    """
    rows = []
    for k, case in enumerate(cases):
        env.reset(options=case)
        config = dataclasses.replace(env.trial_config, method=method, strategy=None)
        row = TrialRow.from_result(run_trial(config), i_r=k, i_theta=0, params_hash="native",
                                   seed=int(case["seed"]))  # fmt: skip
        rows.append(dataclasses.asdict(row))
    return rows


def evaluate_all(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Run the learned policy and the experts on the held-out cases, each world into its own store."""
    methods = args.methods.split(",")
    model = None
    if LEARNED in methods:
        import torch
        from stable_baselines3 import PPO

        torch.set_num_threads(1)
        model = PPO.load(Path(args.out) / "model.zip", device="cpu")
    table = []
    for world in args.worlds.split(","):
        env = gym.make(peg_search.gym.ENV_ID, preset=world, time_limit=args.time_limit).unwrapped
        assert isinstance(env, PegSearchEnv)
        cases = list(env.held_out_cases(args.seed, args.n))
        folder = Path(args.out) / f"eval-{world}-{args.time_limit:g}s"
        for method in methods:
            started = time.monotonic()
            native = method != LEARNED and args.experts == "native"
            if native:
                rows = native_rows(method, env, cases)
            else:
                policy: Callable[[dict[str, np.ndarray]], np.ndarray]
                if method == LEARNED:
                    policy = LearnedPolicy(model, env, args.train_time_limit)
                else:
                    policy = ExpertPolicy(method, env)
                store = evaluate(policy, env, cases, folder, label=method, logs=args.logs)
                rows = store.rows([method])
                store.close()
            row = {"world": world, "method": method, "path": "native" if native else "env",
                   "time_limit_s": args.time_limit, **summary(rows),
                   "wall_s": round(time.monotonic() - started, 1)}  # fmt: skip
            if args.within is not None:
                row[f"within_{args.within:g}s"] = summary(rows, args.within)
            print(json.dumps(row), flush=True)
            table.append(row)
    worlds = args.worlds.replace(",", "-")
    name = f"evaluation-{'-'.join(methods)}-{worlds}-{args.time_limit:g}s.json"
    (Path(args.out) / name).write_text(json.dumps(table, indent=2) + "\n")
    return table


def main(argv: Sequence[str] | None = None) -> int:
    """The command line: ``train``, ``curve``, ``evaluate``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("train", help="train PPO for a wall-time budget")
    p.add_argument("--out", default="runs/learned", help="folder for model.zip, train.csv, train.json")
    p.add_argument("--budget-s", type=float, default=1200.0, help="wall-time budget [s] (20 min)")
    p.add_argument("--steps", type=int, default=10_000_000, help="agent steps at most")
    p.add_argument("--time-limit", type=float, default=TRAIN_TIME_LIMIT, help="episode time limit [s]")
    p.add_argument("--grid-seed", type=int, default=0, help="the training grid's seed (not 2026)")
    p.add_argument("--seed", type=int, default=0, help="PPO's and the env's seed")
    p.add_argument("--n-steps", type=int, default=2048, help="PPO's rollout length")
    p.set_defaults(run=train)
    p = sub.add_parser("curve", help="plot the training log")
    p.add_argument("--out", default="runs/learned")
    p.add_argument("--png", default="runs/learned/curve.png")
    p.add_argument("--window", type=int, default=25, help="episodes in the moving average")
    p.set_defaults(run=curve)
    p = sub.add_parser("evaluate", help="the learned policy and the experts on held-out cases")
    p.add_argument("--out", default="runs/learned", help="the training's folder (model.zip)")
    p.add_argument("--n", type=int, default=20, help="held-out cases per method per world")
    p.add_argument("--seed", type=int, default=HELD_OUT_SEED, help="the held-out grid's seed")
    p.add_argument("--worlds", default="ideal,realistic", help="presets, comma-separated")
    p.add_argument("--methods", default=",".join((LEARNED, *EXPERTS)), help="comma-separated")
    p.add_argument("--time-limit", type=float, default=150.0, help="episode time limit [s] (the paper's)")
    p.add_argument("--train-time-limit", type=float, default=TRAIN_TIME_LIMIT,
                   help="the training's time limit [s] (the search time's scale)")  # fmt: skip
    p.add_argument("--within", type=float, default=None,
                   help="also count the successes that ended within this [s] (the same trials)")  # fmt: skip
    p.add_argument("--experts", choices=("env", "native"), default="env",
                   help="the experts through the env (ExpertPolicy) or natively (run_trial)")  # fmt: skip
    p.add_argument("--logs", action="store_true", help="write each episode's trial folder too")
    p.set_defaults(run=evaluate_all)
    args = parser.parse_args(argv)
    args.run(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
