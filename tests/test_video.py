"""Pictures from a saved trial: the replay shows the logged joint positions, never simulates."""

from __future__ import annotations

import math

import imageio.v2 as imageio
import numpy as np
import pytest

from peg_search.cli import main
from peg_search.experiment.storage import save_trial
from peg_search.experiment.trial import TrialConfig, run_trial
from peg_search.frames import PEG_TIP_FRAME
from peg_search.viz.gl import offscreen_renderer
from peg_search.viz.plotting import load_trial
from peg_search.viz.replay import ReplayTrack, frame_count
from peg_search.viz.video import TrialPictures, VideoOptions, replay_video

SMALL = (64, 128)  # (height, width) [px]: two 64 x 64 panels
FAST = {"size": SMALL, "shadow_size": 256, "samples": 1}  # a small shadow map: software GL is slow


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A tilt trial cut at 4.5 s: the approach, the press and the first push on the rim."""
    config = TrialConfig(dr=0.0067, theta=math.radians(-137.3), time_limit=4.5)
    return save_trial(run_trial(config), config, tmp_path_factory.mktemp("video") / "tilt")


def test_each_frame_shows_the_logged_joint_positions_of_its_instant(saved):
    with np.load(saved / "log.npz") as log:
        t, q, position = log["t"], log["q"], log["position_peg_in_world"]
    track = ReplayTrack.from_saved(load_trial(saved))
    with TrialPictures(track, VideoOptions(fps=4, **FAST)) as pictures:
        seen = 0
        for sample, image in pictures.frames():
            expected = max(i for i in range(len(t)) if t[i] <= sample.time + 1e-9)  # at or just before
            assert sample.index == expected
            assert np.array_equal(pictures.replay.q, q[expected])  # exactly the logged values
            # forward kinematics ran: {P} where the log has it (its pose at the same instant)
            assert np.allclose(
                pictures.replay.site_position_in_world(PEG_TIP_FRAME), position[expected], atol=1e-9
            )
            assert image.shape == (*SMALL, 3) and image.dtype == np.uint8
            seen += 1
    assert seen == frame_count(track.duration, 4, 1.0) == 18  # 4.5 s at 4 fps


def test_the_video_is_a_valid_mp4_with_duration_times_fps_frames(saved, tmp_path):
    track = ReplayTrack.from_saved(load_trial(saved))
    for fps, speed in ((10, 1.0), (10, 3.0)):
        path = tmp_path / f"x{speed:g}.mp4"
        count = replay_video(saved, path, VideoOptions(fps=fps, speed=speed, **FAST)).frames
        assert count == round(track.duration / speed * fps)  # 45, then 15
        reader = imageio.get_reader(path)
        assert reader.count_frames() == count
        assert reader.get_data(count - 1).shape == (*SMALL, 3)
        reader.close()


def test_the_replay_builds_no_simulator(saved, tmp_path, monkeypatch):
    import peg_search.experiment.trial as trial
    import peg_search.sim.simulator as simulator

    def refuse(*args, **kwargs):
        raise AssertionError("a replay must not simulate")

    monkeypatch.setattr(simulator.Simulator, "__init__", refuse)
    monkeypatch.setattr(trial.TrialRunner, "__init__", refuse)
    monkeypatch.setattr(trial, "run_trial", refuse)
    assert replay_video(saved, tmp_path / "r.mp4", VideoOptions(fps=2, **FAST)).frames == 9


def test_the_video_command(saved, tmp_path, capsys):
    out = tmp_path / "x.mp4"
    assert (
        main(
            [
                "video",
                str(saved),
                "--out",
                str(out),
                "--fps",
                "2",
                "--height",
                "64",
                "--width",
                "128",
                "--shadow-size",
                "256",
            ]
        )
        == 0
    )
    assert imageio.get_reader(out).count_frames() == 9
    still = tmp_path / "still.png"
    assert (
        main(["video", str(saved), "--out", str(still), "--at", "4.2", "--height", "64", "--width", "128"])
        == 0
    )
    assert imageio.imread(still).shape == (64, 128, 3)
    capsys.readouterr()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["video", "NOWHERE", "--out", "x.mp4"], "not a trial folder"),
        (["video", "SAVED", "--fps", "0"], "--fps"),
        (["video", "SAVED", "--speed", "-1"], "--speed"),
        (["video", "SAVED", "--width", "7"], "--width=7"),
        (["video", "SAVED", "--shadow-size", "10"], "--shadow-size"),
        (["video", "SAVED", "--out", "x.txt"], "--out"),
        (["video", "SAVED", "--out", "x.mp4", "--at", "1"], ".png"),
        (["trial", "--video", "x.mp4", "--video-speed", "0"], "--video-speed"),
    ],
)
def test_bad_video_input_is_one_line_and_exit_code_2(saved, tmp_path, args, needle, capsys):
    args = [str(tmp_path / "none") if a == "NOWHERE" else str(saved) if a == "SAVED" else a for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and needle in err[0]


def test_an_unreadable_trial_folder_is_refused(tmp_path, capsys):
    (tmp_path / "trial.json").write_text("{not json")
    (tmp_path / "log.npz").write_bytes(b"")
    assert main(["video", str(tmp_path)]) == 2
    assert f"{tmp_path / 'trial.json'} is unreadable (JSONDecodeError" in capsys.readouterr().err


def test_view_replay_says_when_there_is_no_display(saved, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(saved)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "peg-search video" in err[0]


def test_view_replay_draws_the_logged_frames_into_the_viewer(saved, monkeypatch):
    """The viewer's loop without a window: a stand-in handle records what each frame set."""
    import contextlib

    import mujoco

    from peg_search.sim.simulator import Replay
    from peg_search.viz.viewer import replay_in_viewer

    shown = []

    class Handle:
        def __init__(self, replay):
            self.replay, self.user_scn = replay, mujoco.MjvScene(replay.model, maxgeom=1000)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def is_running(self):
            return len(shown) < 3

        def lock(self):
            return contextlib.nullcontext()

        def sync(self):
            shown.append((self.replay.q, self.user_scn.ngeom))

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(Replay, "launch_viewer", lambda self: Handle(self))
    assert replay_in_viewer(saved, speed=50.0).startswith("tilt")
    with np.load(saved / "log.npz") as log:
        q = log["q"]
    assert len(shown) == 3 and np.array_equal(shown[0][0], q[0]) and np.array_equal(shown[1][0], q[100])
    assert all(n >= 128 for _, n in shown)  # two rings of 64 segments, at least


def test_an_arrow_ends_where_a_line_between_the_same_points_ends(scene):
    """The overlays' arrows reach their point (MuJoCo draws arrow geoms at half their length)."""
    import mujoco

    from peg_search.sim.simulator import Replay
    from peg_search.viz import overlays

    replay = Replay(scene)
    renderer = offscreen_renderer(scene.mj_model, 120, 120)
    camera = mujoco.MjvCamera()
    camera.type, camera.lookat[:], camera.distance = mujoco.mjtCamera.mjCAMERA_FREE, (0.0, 2.0, 1.0), 0.1
    camera.elevation, camera.azimuth = 0.0, 90.0  # past the floor's edge, looking at +y: black behind
    scn = replay.update_scene(renderer, camera)
    top, bottom = np.array([0.0, 2.1, 1.02]), np.array([0.0, 2.1, 0.98])
    beside = np.array([0.02, 0.0, 0.0])  # to the right in the image
    overlays._arrow(scn, top, bottom, (1.0, 0.0, 0.0, 1.0), 0.001)
    overlays._segment(scn, top + beside, bottom + beside, (1.0, 1.0, 1.0, 1.0), 2.0)
    lit = renderer.render().max(axis=2) > 20
    renderer.close()
    rows = [np.flatnonzero(half.any(axis=1)) for half in (lit[:, :60], lit[:, 60:])]
    (arrow_top, arrow_bottom), (line_top, line_bottom) = ((r[0], r[-1]) for r in rows)
    # 29 px long; the pointed tip fades out over a few pixels (half length would be 15 px short)
    assert abs(arrow_top - line_top) <= 1 and abs(arrow_bottom - line_bottom) <= 4


def test_a_video_path_under_a_file_is_refused_before_any_frame_renders(saved, tmp_path, monkeypatch, capsys):
    import peg_search.viz.video as video_module

    def no_render(*args, **kwargs):
        raise AssertionError("rendering began before the video's path was checked")

    monkeypatch.setattr(video_module.TrialPictures, "__init__", no_render)
    (tmp_path / "file").write_text("mine")
    for args in (
        ["--out", str(tmp_path / "file" / "x.mp4")],
        ["--out", str(tmp_path / "file" / "x.png"), "--at", "1"],
    ):
        assert main(["video", str(saved), *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--out" in err[0] and "not the file" in err[0]
    assert (tmp_path / "file").read_text() == "mine"


def test_an_interrupted_render_leaves_the_earlier_video_whole(saved, tmp_path, monkeypatch):
    path = tmp_path / "x.mp4"
    path.write_bytes(b"an earlier video")
    frame = TrialPictures.frame
    drawn = []

    def interrupted(self, instant):
        if drawn:
            raise KeyboardInterrupt
        drawn.append(instant)
        return frame(self, instant)

    monkeypatch.setattr(TrialPictures, "frame", interrupted)
    with pytest.raises(KeyboardInterrupt):
        replay_video(saved, path, VideoOptions(fps=4, **FAST))
    assert path.read_bytes() == b"an earlier video" and sorted(p.name for p in tmp_path.iterdir()) == [
        "x.mp4"
    ]
