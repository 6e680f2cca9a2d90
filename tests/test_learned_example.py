"""examples/learned_search: a few PPO steps save a model, an evaluation gives a row, and the plugin runs it as `learned`."""

from __future__ import annotations

import importlib.util
import json
import subprocess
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


# --- the plugin: a saved policy as the strategy ``learned`` -------------------------------------

PLUGIN = ROOT / "examples" / "learned_search"


@pytest.fixture(scope="module")
def learned_plugin() -> None:
    """examples/learned_search installed (editable, as conftest installs the raster plugin) and registered."""
    import importlib
    import importlib.metadata
    import site
    import subprocess
    import sysconfig

    from peg_search.strategies import STRATEGIES

    try:
        importlib.metadata.distribution("peg-search-learned")
    except importlib.metadata.PackageNotFoundError:
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "-e", str(PLUGIN)],
                       check=True, capture_output=True)  # fmt: skip
        importlib.invalidate_caches()
        site.addsitedir(sysconfig.get_paths()["purelib"])  # run the new .pth of the editable install
    STRATEGIES.refresh()


@pytest.fixture(scope="module")
def tiny_model(example, tmp_path_factory) -> Path:
    """A model of 32 PPO steps (rollouts of 16, episodes of 5 s)."""
    out = tmp_path_factory.mktemp("learned")
    args = ["train", "--out", str(out), "--steps", "32", "--n-steps", "16", "--time-limit", "5"]
    assert example.main(args) == 0
    return out / "model.zip"


def test_the_plugin_runs_a_trial_from_the_command_line(learned_plugin, tiny_model, tmp_path):
    """A fresh peg-search process finds ``learned`` by its entry point and runs the saved model."""
    out = subprocess.run(
        [sys.executable, "-c", "from peg_search.cli import run; run()", "trial", "--method", "learned",
         "--learned-model", str(tiny_model), "--learned-time-scale", "5", "--dr", "10", "--theta", "30",
         "--time-limit", "6", "--out", str(tmp_path / "t"), "--json"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    saved = json.loads((tmp_path / "t" / "trial.json").read_text())
    assert saved["config"]["method"] == "learned" and saved["result"]["method"] == "learned"
    assert saved["config"]["strategy"]["model"] == str(tiny_model)


def test_the_strategy_gives_the_policy_what_the_wrapper_gives_it(example, learned_plugin, tiny_model):
    """The same trial through the env (the wrapper's observation) and natively: the same inputs, tick by tick."""
    import dataclasses

    import gymnasium as gym
    import learned_strategy

    import peg_search.gym
    from peg_search.experiment.trial import run_trial

    model = learned_strategy._load(str(tiny_model))
    seen: list[np.ndarray] = []
    predict = model.predict

    def recording(features, deterministic=False):
        assert deterministic
        seen.append(np.array(features))
        return predict(features, deterministic=deterministic)

    model.predict = recording
    try:
        env = gym.make(peg_search.gym.ENV_ID, time_limit=5.0).unwrapped
        policy = example.LearnedPolicy(model, env, time_scale=5.0)
        observation, _ = env.reset(options={"dr": 10.0, "theta": 30.0})
        while True:
            observation, _, terminated, truncated, _ = env.step(policy(observation))
            if terminated or truncated:
                break
        through_env, seen[:] = list(seen), []
        config = learned_strategy.LearnedConfig(model=str(tiny_model), time_scale=5.0)
        run_trial(dataclasses.replace(env.trial_config, method="learned", strategy=config))
    finally:
        model.predict = predict
    assert len(seen) > 30 and len(through_env) >= len(seen)
    for k, (a, b) in enumerate(zip(through_env, seen, strict=False)):
        assert np.array_equal(a, b), k


def test_the_plugin_sees_what_a_strategy_sees(learned_plugin):
    """The plugin imports numbers and the proprioceptive layers only (test_honesty's rule), and its
    annulus is the paper's displacement range the experiment layer holds."""
    from test_honesty import ALLOWED, _imports

    from peg_search.experiment.sweep import paper_dr_range
    from peg_search.sim.config import SceneConfig

    bad = _imports(PLUGIN / "learned_strategy" / "__init__.py") - ALLOWED - {"stable_baselines3", "torch"}
    assert not bad
    import learned_strategy

    for scene in (SceneConfig(), SceneConfig(peg_radius=0.005)):
        low, high = paper_dr_range(scene)
        margin = learned_strategy.REACH_MARGIN
        assert np.allclose(learned_strategy.annulus(scene.peg_half_width), (low - margin, high + margin))
