"""peg_search.gym: the Gymnasium environment, its honesty, the built-in strategies as policies, the records."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import peg_search.gym  # noqa: E402
from peg_search.control.dynamics import Dynamics  # noqa: E402
from peg_search.control.fsm import PRESS_GAINS, FsmConfig  # noqa: E402
from peg_search.control.impedance import PEG_DOWN_RPY, Command  # noqa: E402
from peg_search.control.knowledge import NominalGeometry  # noqa: E402
from peg_search.control.sensing import estimate_wrench  # noqa: E402
from peg_search.errors import GeometryError, InvalidParameterError, UnknownNameError  # noqa: E402
from peg_search.experiment.storage import load_trial  # noqa: E402
from peg_search.experiment.trial import TrialConfig, run_trial  # noqa: E402
from peg_search.gym import (  # noqa: E402
    ACTION_FIELDS,
    EpisodeRecorder,
    ExpertPolicy,
    PegSearchEnv,
    UnrepresentableCommandError,
    evaluate,
    run_episode,
)
from peg_search.gym.agent import action_bounds, action_of, command_of  # noqa: E402
from peg_search.strategies import SearchContext  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _hold(env: PegSearchEnv) -> np.ndarray:
    """An action that presses at p_hat with the FSM's press force and gains."""
    action = np.zeros(len(ACTION_FIELDS))
    names = [f.name for f in ACTION_FIELDS]
    action[names.index("force_z")] = -env.knowledge.fsm.press_force
    action[names.index("tilt_stiffness")] = PRESS_GAINS.stiffness_rotation[0]
    action[names.index("tilt_damping")] = PRESS_GAINS.damping_rotation_in_tool[0]
    return action


def test_the_env_is_registered_and_passes_gymnasiums_checker():
    env = gym.make("peg_search/PegSearch-v0", time_limit=5.0)
    assert isinstance(env.unwrapped, PegSearchEnv)
    check_env(env.unwrapped)
    space = env.unwrapped.action_space
    assert (
        space.shape == (len(ACTION_FIELDS),)
        and np.isfinite(space.low).all()
        and np.isfinite(space.high).all()
    )
    for box in env.unwrapped.observation_space.spaces.values():
        assert np.isfinite(box.low).all() and np.isfinite(box.high).all()


@pytest.mark.parametrize(
    ("method", "options", "case"),
    [
        ("belief", {}, {"dr": 6.6, "theta": -137.0}),
        ("tilt", {}, {"dr": 6.6, "theta": -137.0}),
        ("spiral", {"spiral_speed": 2.0}, {"dr": 1.5, "theta": -60.0}),
    ],
)
def test_an_expert_drives_an_episode_to_success_as_its_own_trial_does(method, options, case):
    env = gym.make("peg_search/PegSearch-v0").unwrapped
    expert = ExpertPolicy(method, env, **options)
    observation, info = env.reset(seed=0, options=case)
    assert not info["searching"] and observation["searching"][0] == 0.0  # the FSM's Approach first
    total, states = 0.0, set()
    while True:
        observation, reward, terminated, truncated, info = env.step(expert(observation))
        total += reward
        states.add(info["state"])
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["success"] is True and info["outcome"] == "success", info["reason"]
    assert {"Approach", "Agent", "Insert"} <= states
    # the same trial run natively, with the strategy in the FSM: the same times, to the tick
    native = run_trial(TrialConfig(method=method, dr=case["dr"] * 1e-3, theta=math.radians(case["theta"]),
                                   strategy=expert.config))  # fmt: skip
    assert native.outcome == "success"
    metrics = info["metrics"]
    assert metrics["search_time_s"] == pytest.approx(native.metrics.search_time_s, abs=0.021)
    assert metrics["cycle_time_s"] == pytest.approx(native.metrics.cycle_time_s, abs=0.021)
    assert metrics["search_length_cm"] == pytest.approx(native.metrics.search_length_cm, rel=0.05)
    # reward: -1 per simulated second from the first observation on, +1 for the success
    assert total == pytest.approx(1.0 - env.result().sim_time_s, abs=1e-6)


def test_the_async_vector_env_steps():
    envs = gym.make_vec("peg_search/PegSearch-v0", num_envs=2, vectorization_mode="async", time_limit=5.0)
    try:
        observation, _ = envs.reset(seed=[1, 2])
        assert observation["q"].shape == (2, 7)
        assert not np.array_equal(observation["p_hat"][0], observation["p_hat"][1])  # cases of their own
        action = np.stack([envs.single_action_space.low * 0.0] * 2)
        for _ in range(3):
            observation, reward, terminated, truncated, _ = envs.step(action)
        assert np.allclose(observation["time"][:, 0], 0.06) and np.allclose(reward, -0.02)
        assert not terminated.any() and not truncated.any()
    finally:
        envs.close()


# --- honesty -------------------------------------------------------------------------------------

#: The honesty test's true hole and the same world's hole 3.90625 mm along +x: with the displacements
#: below (short binary fractions) both give p_hat = (0.5859375, 0, 0.2) to the bit [m].
HOLE, HOLE_SHIFTED = (0.59375, 0.0, 0.2), (0.59765625, 0.0, 0.2)


class _ShiftedHoleEnv(PegSearchEnv):
    """The env with its trial's true hole moved and the displacement grown by as much: p_hat stays."""

    def __init__(
        self, hole: tuple[float, float, float], dr: float, theta: float = 0.0, **keywords: Any
    ) -> None:
        super().__init__(**keywords)
        self.hole, self.dr, self.theta = hole, dr, theta

    def _config(self, keywords, case):
        config = super()._config(keywords, case)
        if case is None:
            return config
        scene = dataclasses.replace(config.scene, hole_position=self.hole)
        return dataclasses.replace(config, scene=scene, dr=self.dr, theta=self.theta)


class _LeakingEnv(_ShiftedHoleEnv):
    """An env whose observation hands out the true hole as p_hat: the check must catch it."""

    def _observation(self):
        observation = super()._observation()
        return observation | {"p_hat": np.array(self.trial_config.scene.hole_position)}


def _first_observations(env: PegSearchEnv, ticks: int) -> list[dict[str, np.ndarray]]:
    observation, _ = env.reset(seed=0, options={"dr": 7.8125, "theta": 0.0, "seed": 0})
    seen = [observation]
    for _ in range(ticks):
        seen.append(env.step(_hold(env))[0])
    return seen


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(a[k].tobytes() == b[k].tobytes() for k in a)


@pytest.mark.parametrize("kind", ["shifted", "posed"])
def test_worlds_that_differ_only_in_the_true_hole_give_the_same_observations(kind):
    near = _ShiftedHoleEnv(HOLE, 2.0**-7)
    if kind == "shifted":
        far = _ShiftedHoleEnv(HOLE_SHIFTED, 3.0 * 2.0**-8)
    else:  # the hole in place, but tilted and lower than the robot is told
        far = _ShiftedHoleEnv(HOLE, 2.0**-7, hole_tilt=1.0, hole_tilt_dir=30.0, hole_height_error=0.5)
    assert far.observation_space == near.observation_space and far.action_space == near.action_space
    a, b = _first_observations(near, 50), _first_observations(far, 50)  # 1 s: the Approach, in free air
    assert near.trial_config.scene.hole_position != far.trial_config.scene.hole_position or kind == "posed"
    assert np.array_equal(a[0]["p_hat"], [0.5859375, 0.0, 0.2])
    assert all(_same(x, y) for x, y in zip(a, b, strict=True))
    # and the check sees a leak: an env that shows the true hole differs from the first observation
    leaking_near, leaking_far = _LeakingEnv(HOLE, 2.0**-7), _LeakingEnv(HOLE_SHIFTED, 3.0 * 2.0**-8)
    assert not _same(_first_observations(leaking_near, 0)[0], _first_observations(leaking_far, 0)[0])


def test_the_observation_holds_only_the_robots_side():
    env = _ShiftedHoleEnv((0.61234, 0.01234, 0.2), 0.0066, 0.5)  # a hole no other number matches
    assert set(env.observation_space.spaces) == {
        "time", "search_time", "searching", "q", "dq", "tau_ext", "position_peg", "rotation_peg", "twist_peg",
        "wrench_peg", "p_hat",
    }  # fmt: skip
    observation, _ = env.reset(seed=0, options={"dr": 6.6, "theta": 0.0})
    for _ in range(200):  # into contact: the plate, the search
        observation, *_ = env.step(_hold(env))
        hole = np.array(env.trial_config.scene.hole_position)
        assert not any(np.isin(value, hole[:2]).any() for value in observation.values())
    assert observation["searching"][0] == 1.0
    assert np.array_equal(observation["p_hat"], env.knowledge.p_hole_estimate_in_world)


def _expected_observation(env: PegSearchEnv) -> dict[str, np.ndarray]:
    """The observation rebuilt here from the reading the next tick's FSM gets and the robot's knowledge."""
    runner = env._running()
    reading = runner.sim.observe()
    kin = Dynamics(runner.rig.dynamics.model).peg_kinematics(reading.q, reading.dq)  # a model of its own
    return {
        "q": reading.q, "dq": reading.dq, "tau_ext": reading.tau_ext, "position_peg": kin.position_peg_in_world,
        "rotation_peg": kin.rotation_peg_to_world.reshape(9), "twist_peg": kin.twist_peg_in_world,
        "wrench_peg": estimate_wrench(kin.jacobian_peg_in_world, reading.tau_ext),
        "p_hat": np.array(env.knowledge.p_hole_estimate_in_world),
    }  # fmt: skip


def _check_each_observation_is_the_robots(env: PegSearchEnv, ticks: int) -> None:
    """Every observation, through contact and the search, and every step's info, from the robot's side alone."""
    observation, info = env.reset(seed=0, options={"dr": 9.0, "theta": 40.0})
    for _ in range(ticks):
        for name, value in _expected_observation(env).items():
            bounds = env.observation_space[name]
            expected = np.clip(value, bounds.low, bounds.high)
            assert observation[name].tobytes() == expected.tobytes(), name
        assert set(info) <= {"state", "searching"}, set(info)  # nothing of the world before the end
        observation, _, terminated, truncated, info = env.step(_hold(env))
        assert not (terminated or truncated)
    assert observation["searching"][0] == 1.0  # the check reached the search


class _RelativeToTheTruthEnv(PegSearchEnv):
    """A leaking env: once searching, the peg's position it shows is relative to the true hole."""

    def _observation(self):
        observation = super()._observation()
        if observation["searching"][0]:
            truth = np.array(self.trial_config.scene.hole_position) - self.knowledge.p_hole_estimate_in_world
            observation["position_peg"] = observation["position_peg"] - truth
        return observation


def test_every_observation_is_a_function_of_the_reading_and_the_knowledge():
    _check_each_observation_is_the_robots(PegSearchEnv(), 200)
    with pytest.raises(AssertionError, match="position_peg"):
        _check_each_observation_is_the_robots(_RelativeToTheTruthEnv(), 200)


# --- the episode ---------------------------------------------------------------------------------


def test_the_fsm_drives_the_approach_and_the_action_counts_only_in_the_search():
    env_a, env_b = PegSearchEnv(time_limit=8.0), PegSearchEnv(time_limit=8.0)
    rng = np.random.default_rng(0)
    obs_a, _ = env_a.reset(seed=0, options={"dr": 7.0, "theta": 30.0})
    obs_b, _ = env_b.reset(seed=0, options={"dr": 7.0, "theta": 30.0})
    low, high = env_a.action_bounds
    while obs_a["searching"][0] == 0.0:  # the Approach: any action, the same observations
        assert _same(obs_a, obs_b)
        random = rng.uniform(low, high)
        random[-1] = 0.0  # never giving up
        obs_a, reward, *_ = env_a.step(random)
        obs_b, *_ = env_b.step(_hold(env_b))
        assert reward == pytest.approx(-0.02)
    assert obs_a["time"][0] > 2.0  # contact and settle are behind
    give_up = _hold(env_a)
    give_up[-1] = 1.0
    _, reward, terminated, truncated, info = env_a.step(give_up)
    assert (
        terminated and not truncated and info["outcome"] == "fail" and info["reason"] == "the agent gave up"
    )
    # a failure costs the rest of the time budget (the tick that fails simulates nothing): every
    # failed episode returns -time_limit
    assert reward == pytest.approx(-(8.0 - env_a.result().sim_time_s), abs=1e-9)


def test_the_time_limit_truncates():
    env = PegSearchEnv(time_limit=1.0)
    env.reset(seed=0)
    total, steps = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(_hold(env))
        total, steps = total + reward, steps + 1
        if terminated or truncated:
            break
    assert truncated and not terminated and info["outcome"] == "timeout" and info["success"] is False
    assert steps == 51 and total == pytest.approx(-1.0)
    with pytest.raises(peg_search.errors.PegSearchError, match="reset"):
        env.step(_hold(env))


# --- randomisation and keywords ------------------------------------------------------------------

RANGES = {
    "tau_noise": (0.0, 0.5),
    "joint_friction": (0.0, 0.5),
    "sensor_delay": (0.0, 3.0),
    "clearance": (0.5, 1.0),
}


def test_randomisation_is_drawn_per_reset_and_reproducible_from_the_seed():
    env_a, env_b = PegSearchEnv(randomize=RANGES), PegSearchEnv(randomize=RANGES)
    draws = []
    for seed in (3, 3, 4):
        env_a.reset(seed=seed)
        draws.append((env_a.randomized, env_a.trial_config))
    first_b, _ = env_b.reset(seed=3)
    assert draws[0] == draws[1] and draws[0] != draws[2]
    assert env_b.randomized == draws[0][0] and env_b.trial_config == draws[0][1]
    for drawn, config in draws:
        assert set(drawn) == set(RANGES) and all(RANGES[k][0] <= v <= RANGES[k][1] for k, v in drawn.items())
        assert drawn["sensor_delay"] == round(drawn["sensor_delay"])  # whole ms
        assert config.noise.tau_ext_std == pytest.approx(drawn["tau_noise"])
        assert config.conditions.sensing.delay == pytest.approx(drawn["sensor_delay"] * 1e-3)
        assert config.scene.clearance == pytest.approx(drawn["clearance"] * 1e-3)
    # the same seed, the same episode: its first observation too
    env_a.reset(seed=3)
    assert _same(env_a._observation(), first_b)


def test_the_grids_and_their_cases():
    env = PegSearchEnv(grid="random", grid_seed=7, grid_n=5)
    cases = {(round(c.dr * 1e3, 9), round(math.degrees(c.theta), 9)) for c in env.grid}
    for seed in range(4):
        env.reset(seed=seed)
        config = env.trial_config
        assert (round(config.dr * 1e3, 9), round(math.degrees(config.theta), 9)) in cases
    paper = list(env.paper_cases(radii=2, angles=3))
    assert len(paper) == 6 and paper[0] == {
        "dr": pytest.approx(6.67),
        "theta": pytest.approx(-180.0),
        "seed": 0,
    }
    held_out = list(env.held_out_cases(seed=1, n=4))
    assert len({c["seed"] for c in held_out}) == 4 and all(6.67 <= c["dr"] <= 15.0 for c in held_out)
    assert held_out == list(env.held_out_cases(seed=1, n=4)) != list(env.held_out_cases(seed=2, n=4))
    env.reset(seed=0, options=held_out[0])
    assert env.trial_config.seed == held_out[0]["seed"]


@pytest.mark.parametrize(
    ("keywords", "error", "name"),
    [
        ({"clearance": -1.0}, InvalidParameterError, "clearance"),
        ({"robot": "ur5"}, UnknownNameError, "robot"),
        ({"joint_friction": -0.5}, InvalidParameterError, "joint_friction"),
        ({"preset": "lunar"}, UnknownNameError, "preset"),
        ({"peg_shape": "star"}, InvalidParameterError, "peg_shape"),
        ({"sensor_delay": 0.5}, InvalidParameterError, "sensor_delay"),
        ({"warp_speed": 9}, UnknownNameError, "keyword"),
        ({"randomize": {"tau_noise": (0.5, 0.1)}}, InvalidParameterError, "randomize['tau_noise']"),
        ({"randomize": {"peg_radius": (8, 12)}}, UnknownNameError, "randomize keyword"),
        ({"randomize": {"joint_friction": (-1.0, 0.5)}}, InvalidParameterError, "joint_friction"),
        ({"control": "full"}, InvalidParameterError, "control"),
        ({"grid": "paper", "grid_seed": 3}, InvalidParameterError, "grid_seed"),
        ({"grid": "hex"}, InvalidParameterError, "grid"),
        ({"time_limit": 0.0}, InvalidParameterError, "time_limit"),
    ],
)
def test_bad_keywords_raise_the_packages_errors_naming_the_keyword(keywords, error, name):
    with pytest.raises(error) as caught:
        gym.make("peg_search/PegSearch-v0", **keywords)
    assert getattr(caught.value, "kind", None) == name or getattr(caught.value, "name", None) == name


def test_bad_reset_options_and_experts_raise():
    env = PegSearchEnv()
    with pytest.raises(InvalidParameterError, match="both dr"):
        env.reset(options={"dr": 6.6})
    with pytest.raises(GeometryError) as caught:
        env.reset(options={"dr": 30.0, "theta": 0.0})
    assert caught.value.name == "dr"
    with pytest.raises(UnknownNameError):
        env.reset(options={"dr": 6.6, "theta": 0.0, "hole": 1.0})
    with pytest.raises(UnknownNameError):
        ExpertPolicy("wander", env)
    with pytest.raises(InvalidParameterError) as caught:
        ExpertPolicy("spiral", env, spiral_pitch=2.0)  # not below the 1 mm clearance
    assert caught.value.name == "spiral_pitch"
    with pytest.raises(InvalidParameterError, match="round"):
        ExpertPolicy("tilt", PegSearchEnv(peg_shape="square", peg_size=20))


# --- actions -------------------------------------------------------------------------------------


def _context() -> SearchContext:
    return SearchContext(np.array([0.6, 0.01, 0.2]), 0.01, 0.0105, np.array([0.6004, 0.0098, 0.2051]),
                         PEG_DOWN_RPY, 5.0, PRESS_GAINS)  # fmt: skip


def test_an_action_is_the_command_of_a_push_or_a_press():
    context = _context()
    bounds = action_bounds(NominalGeometry("round", 0.01, 0.0105, 0.001, 0.02), FsmConfig())
    tilt_gains = dataclasses.replace(PRESS_GAINS, stiffness_rotation=(1.0, 1.0, 1000.0),
                                     damping_rotation_in_tool=(0.5, 0.5, 4.0))  # fmt: skip
    push = Command(np.array([0.6004, 0.0098, 0.2051]), PEG_DOWN_RPY + np.array([-6.283, 0.001, 0.0]), tilt_gains,
                   wrench_ff_in_world=np.array([0.1, -0.2, -15.0, 0.0, 0.01, 0.0]),
                   point_ff_in_peg=np.array([0.01, 0.0, 1e-6]))  # fmt: skip
    press = context.press_at(np.array([0.61, 0.0]), np.array([0.003, -0.001]))
    for command in (push, press):
        back = command_of(action_of(command, context, False, bounds), context)
        for name in ("position_d_in_world", "twist_d_in_world", "wrench_ff_in_world", "point_ff_in_peg"):
            assert np.allclose(getattr(back, name), getattr(command, name), rtol=0, atol=1e-15), name
        assert np.allclose(np.cos(back.rpy_d - command.rpy_d), 1.0) and back.gains == command.gains
    assert action_of(press, context, True, bounds)[-1] == 1.0
    lifted = dataclasses.replace(
        press, position_d_in_world=press.position_d_in_world + np.array([0, 0, 0.01])
    )
    stiff_z = dataclasses.replace(
        press, gains=dataclasses.replace(PRESS_GAINS, stiffness_translation=(1, 1, 1))
    )
    far = context.press_at(np.array([0.7, 0.0]))
    for command, match in ((lifted, "height"), (stiff_z, "gains"), (far, "offset_x")):
        with pytest.raises(UnrepresentableCommandError, match=match):
            action_of(command, context, False, bounds)


def test_a_flush_seat_held_on_a_tipped_face_is_an_action():
    """Belief's flush seat holds the orientation its face settled in: the action's bounds hold any.

    Under the realistic preset a face tipped at the hole's edge held pitch -0.224 rad, past the old
    0.2 rad bound; roll and yaw at the ends of ``wrap_angle``'s range and pitch at ``rpy_of``'s.
    """
    context = _context()
    bounds = action_bounds(NominalGeometry("round", 0.01, 0.0105, 0.001, 0.02), FsmConfig())
    seat_gains = dataclasses.replace(PRESS_GAINS, stiffness_rotation=(1.0, 1.0, 1000.0),
                                     damping_rotation_in_tool=(0.5, 0.5, 4.0))  # fmt: skip
    for turn in ((0.0, -0.224023, 0.0), (0.03, 0.3, -0.05), (-3.1, 1.5, 3.1), (3.1, -1.5707, -3.1)):
        seat = Command(context.position_start_in_world, PEG_DOWN_RPY + np.array(turn), seat_gains,
                       wrench_ff_in_world=np.array([0.0, 0.0, -15.0, 0.0, 0.0, 0.0]))  # fmt: skip
        action = action_of(seat, context, False, bounds)
        assert np.allclose(action[[f.name for f in ACTION_FIELDS].index("pitch")], turn[1])
        back = command_of(action, context)
        assert np.allclose(np.cos(back.rpy_d - seat.rpy_d), 1.0) and back.gains == seat.gains
    # belief's push at its config's ceiling (200 N) with a tare is a press the action holds too
    push = dataclasses.replace(seat, wrench_ff_in_world=np.array([2.0, -1.0, -210.0, 0.1, -0.1, 0.0]))
    assert action_of(push, context, False, bounds)[[f.name for f in ACTION_FIELDS].index("force_z")] == -210.0


# --- records -------------------------------------------------------------------------------------


def test_a_recorded_episode_is_a_trial_folder_the_cli_plots(tmp_path):
    env = EpisodeRecorder(gym.make("peg_search/PegSearch-v0"), tmp_path / "episodes", label="belief expert")
    expert = ExpertPolicy("belief", env.unwrapped)
    observation, _ = env.reset(seed=0, options={"dr": 0.3, "theta": 20.0})  # aligned: no search needed
    while True:
        observation, _, terminated, truncated, info = env.step(expert(observation))
        if terminated or truncated:
            break
    folder = Path(info["trial_folder"])
    assert env.saved == [folder] and folder.name == "episode-0000"
    saved = load_trial(folder)
    assert saved.result["outcome"] == "success" and saved.config["method"] == "agent"
    assert saved.config["strategy"] == {"policy": "belief expert"}
    # a fresh process, without peg_search.gym imported, plots it
    out = subprocess.run([sys.executable, "-c", "from peg_search.cli import run; run()", "plot", str(folder)],
                         capture_output=True, text=True, cwd=ROOT)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert (folder / "figures" / "trial_timeline.png").is_file() or list((folder / "figures").glob("*.png"))


def test_evaluate_writes_a_store_that_report_reads_and_resumes(tmp_path):
    env = PegSearchEnv()
    cases = [{"dr": 0.2, "theta": 0.0, "seed": 0}, {"dr": 0.4, "theta": 90.0, "seed": 1}]  # aligned: short
    store = evaluate(ExpertPolicy("belief", env), env, cases, tmp_path / "eval", label="belief-env")
    assert [(r["method"], r["i_r"], r["outcome"]) for r in store.rows()] == [
        ("belief-env", 0, "success"), ("belief-env", 1, "success"),
    ]  # fmt: skip
    store.close()
    again = evaluate(
        ExpertPolicy("belief", env), env, cases, tmp_path / "eval", label="belief-env"
    )  # resumed
    assert len(again.rows()) == 2
    again.close()
    out = subprocess.run([sys.executable, "-c", "from peg_search.cli import run; run()", "report",
                          str(tmp_path / "eval"), "--json"], capture_output=True, text=True, cwd=ROOT)  # fmt: skip
    assert out.returncode == 0, out.stderr
    (summary,) = json.loads(out.stdout)["methods"]
    assert summary["method"] == "belief-env" and summary["n"] == 2 and summary["successes"] == 2
    result = run_episode(env, ExpertPolicy("belief", env), cases[0])
    assert result.outcome == "success" and result.method == "agent"
