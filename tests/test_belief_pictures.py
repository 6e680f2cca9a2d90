"""The belief in the trial's log, and the pictures drawn from it: heat maps, small multiples, sweep videos."""

from __future__ import annotations

import math

import imageio.v2 as imageio
import mujoco
import numpy as np
import pytest

from peg_search.cli import main
from peg_search.experiment.storage import BELIEF_FILE, load_trial, save_trial, trial_files, video_file
from peg_search.experiment.sweep import SweepConfig, run_sweep
from peg_search.experiment.trial import TrialConfig, TrialRunner, run_trial
from peg_search.strategies import BeliefSearch
from peg_search.strategies.base import SearchStrategy
from peg_search.strategies.belief_model import GridBelief
from peg_search.viz.replay import ReplayTrack, frame_count, point_spacing
from peg_search.viz.video import TrialPictures, VideoOptions, render_sweep_videos

FAST = {"size": (64, 128), "shadow_size": 256, "samples": 1}  # [px]: a small shadow map, software GL is slow
#: The Fig. 8 displacement: a belief trial of about 6 s that pushes twice, then moves and drops.
BELIEF_TRIAL = TrialConfig(method="belief", dr=0.0066, theta=math.radians(-137.0), time_limit=10.0)


@pytest.fixture(scope="module")
def belief_run(tmp_path_factory):
    """The belief trial run to its end, its runner (with the strategy's own belief), and its folder."""
    runner = TrialRunner(BELIEF_TRIAL)
    while not runner.tick():
        pass
    result = runner.result()
    return runner, result, save_trial(result, BELIEF_TRIAL, tmp_path_factory.mktemp("belief") / "trial")


def test_the_belief_round_trips_through_the_trial_folder_exactly(belief_run):
    runner, result, folder = belief_run
    grid = runner.strategy.belief
    logged = result.log.belief
    assert logged is not None and len(logged.time) == len(grid.observations) + 1 >= 3  # b_0, then each update
    assert np.all(np.diff(logged.time) > 0)
    assert math.isclose(logged.time[0], result.log.timeline[1][0], abs_tol=1e-6)  # b_0 as the search starts
    assert len(logged.points_xy_in_world) == 1 and np.array_equal(
        logged.points_of(0), grid.points_xy_in_world
    )
    assert np.array_equal(logged.weights[-1], grid.weights().astype(np.float32))  # the last update is b now
    saved = load_trial(folder).belief
    assert saved is not None
    assert np.array_equal(saved.time, logged.time) and np.array_equal(saved.grid, logged.grid)
    assert all(
        np.array_equal(a, b) for a, b in zip(saved.points_xy_in_world, logged.points_xy_in_world, strict=True)
    )
    assert len(saved.weights) == len(logged.weights)
    for a, b in zip(saved.weights, logged.weights, strict=True):
        assert a.dtype == np.float32 and np.array_equal(a, b)


def test_logging_the_belief_changes_nothing_the_strategy_does(belief_run, monkeypatch):
    _, logged, _ = belief_run
    monkeypatch.setattr(BeliefSearch, "belief_snapshot", SearchStrategy.belief_snapshot)  # never asked
    unlogged = run_trial(BELIEF_TRIAL)
    assert unlogged.log.belief is None
    for name in ("q", "tau", "position_d_in_world", "wrench_ff_in_world", "point_ff_in_peg", "state"):
        assert np.array_equal(getattr(unlogged.log, name), getattr(logged.log, name)), name
    assert unlogged.metrics == logged.metrics and unlogged.log.timeline == logged.log.timeline


def test_a_strategy_without_a_belief_writes_no_belief_file():
    config = TrialConfig(time_limit=0.2)  # the tilt search, still approaching
    result = run_trial(config)
    assert result.log.belief is None and BELIEF_FILE not in trial_files(result, config)


def test_the_heat_map_is_the_logged_belief_in_force_drawn_from_the_log_alone(belief_run, monkeypatch):
    import peg_search.experiment.trial as trial
    import peg_search.sim.simulator as simulator
    from peg_search.viz.overlays import STYLE, belief_layer

    def refuse(*args, **kwargs):
        raise AssertionError("the heat map must come from the log alone")

    for owner, name in ((simulator.Simulator, "__init__"), (trial.TrialRunner, "__init__"), (trial, "run_trial"),
                        (GridBelief, "__post_init__"), (BeliefSearch, "__init__")):  # fmt: skip
        monkeypatch.setattr(owner, name, refuse)
    track = ReplayTrack.from_saved(load_trial(belief_run[2]))
    belief = track.belief
    assert track.belief_heat(float(belief.time[0]) - 0.01) is None  # before the search: none
    ends = [*belief.time[1:], track.duration]
    for k, (start, end) in enumerate(zip(belief.time, ends, strict=True)):
        for instant in (start, 0.5 * (start + end)):
            assert track.belief_heat(float(instant))[0] == k
    prior_cell = track.belief_heat(float(belief.time[0]), STYLE.heat_cells)[1].cell
    k, heat = track.belief_heat(track.duration, STYLE.heat_cells)  # as the layer draws it
    points, weights = belief.points_of(k), belief.weights[k]
    step = point_spacing(points)
    assert math.isclose(heat.cell, step) and prior_cell > 1.5 * step  # concentrated: the grid itself
    index = np.floor((points - heat.origin_xy_in_world) / heat.cell).astype(int)
    assert np.array_equal(heat.density[index[:, 0], index[:, 1]], weights)  # each cell, its one hypothesis

    with TrialPictures(track, VideoOptions(**FAST)) as pictures:
        scene = mujoco.MjvScene(pictures.replay.model, maxgeom=5000)
        belief_layer(scene, track, track.sample(track.duration))
        boxes = [g for g in scene.geoms[: scene.ngeom] if g.type == mujoco.mjtGeom.mjGEOM_BOX]
        centres = heat.cells()[0]
        assert len(boxes) == len(centres) > 0
        densest = boxes[int(np.argmax([g.rgba[3] for g in boxes]))]  # the most opaque cell
        assert np.allclose(densest.pos[:2], points[int(np.argmax(weights))], atol=1e-9)
        assert pictures.frame(track.duration)[1].shape == (64, 128, 3)


def test_plot_draws_the_belief_as_small_multiples(belief_run, capsys):
    folder = belief_run[2]
    assert main(["plot", str(folder), "--panels", "2"]) == 0
    assert (folder / "figures" / "trial_belief.png").is_file()
    image = imageio.imread(folder / "figures" / "trial_belief.png")
    assert image.shape[1] > 1.5 * image.shape[0]  # two panels side by side
    assert main(["plot", str(folder), "--panels", "0"]) == 2
    assert "--panels" in capsys.readouterr().err


def test_video_every_renders_every_nth_trial_and_keeps_only_their_logs(tmp_path):
    config = SweepConfig(
        methods=("tilt",), radii=1, angles=3, time_limit=0.3, workers=1, logs=False, video_every=2
    )
    store = run_sweep(config, tmp_path)
    videos = render_sweep_videos(config, store, VideoOptions(fps=10, **FAST))
    assert videos == [video_file(tmp_path, "tilt", 0, 0), video_file(tmp_path, "tilt", 0, 2)]
    assert sorted(tmp_path.glob("videos/**/*.mp4")) == videos  # no other, and nothing partial left
    assert [row.log_dir is not None for row in store.trials()] == [True, False, True]
    for path in videos:
        assert imageio.get_reader(path).count_frames() == frame_count(0.3, 10, 1.0) == 3
    written = [p.stat().st_mtime_ns for p in videos]
    assert render_sweep_videos(config, store) == videos  # a rerun renders nothing again
    assert [p.stat().st_mtime_ns for p in videos] == written
    assert (
        config.experiment() == SweepConfig(methods=("tilt",), radii=1, angles=3, time_limit=0.3).experiment()
    )


@pytest.mark.parametrize("every", ["0", "-2", "1.5"])
def test_a_bad_video_every_is_one_line_and_exit_code_2(every, tmp_path, capsys):
    assert main(["sweep", "--video-every", every, "--out", str(tmp_path / "sweep")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "--video-every" in err[0]
    assert not (tmp_path / "sweep").exists()
