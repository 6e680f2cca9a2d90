"""examples/learned_search: a few PPO steps save a model, and one held-out episode gives a result row."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "learned_search" / "learned_search.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("learned_search_example", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_training_saves_a_model_and_an_evaluation_gives_a_row(example, tmp_path):
    """Train for 32 agent steps (rollouts of 16), then evaluate the model on one held-out case."""
    out = tmp_path / "learned"
    assert (
        example.main(["train", "--out", str(out), "--steps", "32", "--n-steps", "16", "--time-limit", "5"])
        == 0
    )
    assert (out / "model.zip").stat().st_size > 0
    budget = json.loads((out / "train.json").read_text())
    assert budget["algorithm"] == "PPO" and budget["agent_steps"] >= 32
    assert budget["env_steps"] > budget["agent_steps"]  # the Approach's ticks run inside reset
    args = ["evaluate", "--out", str(out), "--n", "1", "--worlds", "ideal", "--methods", "learned",
            "--time-limit", "5", "--train-time-limit", "5"]  # fmt: skip
    assert example.main(args) == 0
    (row,) = json.loads((out / "evaluation-learned-ideal-5s.json").read_text())
    assert row["world"] == "ideal" and row["method"] == "learned" and row["n"] == 1
    assert 0 <= row["successes"] <= 1 and 0.0 <= row["wilson95"][0] <= row["wilson95"][1] <= 1.0


def test_the_reduced_action_holds_outside_the_search_and_stays_in_reach(example):
    """Outside the search the action is the FSM's press where the peg is; in it the setpoint stays in R."""
    env = example.ReducedEnv(time_limit=5.0, grid="random", grid_seed=0)
    features, _ = env.reset(seed=1)
    assert features.shape == (example.Reduced.size,) and np.isfinite(features).all()
    assert env.reduced.searching is False  # no action yet: the reset ran the Approach with holds
    for _ in range(60):  # full speed outwards: the setpoint stops at the reach
        features, _, terminated, truncated, _ = env.step(np.array([1.0, 0.0, -1.0], np.float32))
        if terminated or truncated:
            break
        assert np.linalg.norm(env.reduced.offset) <= env.reduced.reach + 1e-12
    assert env.observation_space.contains(features)
    assert env.inner.action_space.contains(env.reduced.action(np.ones(3), env._observation))
