"""Pictures at a usable speed: settings made for pictures, a progress bar, a benchmark, early saves.

Every render here is tiny (64 x 128 px); nothing is timed: the benchmark's figures are printed, not
asserted (docs/guide/pictures.md holds them, with the machine).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from peg_search.cli import main
from peg_search.experiment.storage import save_trial
from peg_search.experiment.trial import TrialConfig, run_trial
from peg_search.viz import overlays
from peg_search.viz.plotting import load_trial
from peg_search.viz.replay import ReplayTrack
from peg_search.viz.video import TrialPictures, VideoError, VideoOptions, bench_video, write_video

TINY = ["--height", "64", "--width", "128"]


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A tilt trial cut at 1 s (the approach): short to draw."""
    config = TrialConfig(dr=0.0067, theta=math.radians(-137.3), time_limit=1.0)
    return save_trial(run_trial(config), config, tmp_path_factory.mktemp("speed") / "tilt")


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def test_the_video_command_shows_a_progress_bar_that_reaches_every_frame(saved, tmp_path, capsys):
    assert main(["video", str(saved), "--out", str(tmp_path / "x.mp4"), "--fps", "4", *TINY]) == 0
    out = capsys.readouterr().out
    assert "4/4 frames" in out and "ETA" in out  # 1 s at 4 fps
    assert "4 frames written to" in out and "ms per frame to render" in out


def test_write_video_reports_each_frame_to_its_callback(saved, tmp_path):
    seen = []
    options = VideoOptions(fps=5, size=(64, 128))
    stats = write_video(load_trial(saved), tmp_path / "x.mp4", options, on_frame=lambda *a: seen.append(a))
    assert seen == [(k, 5) for k in range(1, 6)] and stats.frames == 5
    assert stats.render_ms_per_frame >= stats.opengl_ms_per_frame > 0.0


def test_the_benchmark_prints_ms_per_frame_by_part_and_writes_nothing(saved, capsys):
    before = sorted(p.name for p in saved.iterdir())
    assert main(["video", str(saved), "--bench", "3", *TINY]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "3 frames of the video:" in out and "ms per frame to render (scene" in out
    assert "OpenGL" in out and "ms to encode" in out and "load average" in out
    assert sorted(p.name for p in saved.iterdir()) == before


def test_the_benchmark_spreads_its_frames_over_the_video(saved, monkeypatch):
    drawn = []
    frame = TrialPictures.frame

    def recorded(self, instant):
        drawn.append(instant)
        return frame(self, instant)

    monkeypatch.setattr(TrialPictures, "frame", recorded)
    stats = bench_video(load_trial(saved), VideoOptions(fps=10, size=(64, 128)), frames=4)
    assert stats.frames == 4
    assert drawn[1:] == pytest.approx([0.0, 0.3, 0.6, 0.9])  # after one untimed first frame


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--bench", "0"], "--bench=0 is invalid"),
        (["--bench", "3", "--out", "x.mp4"], "--bench=3 is invalid: allowed is without --at and --out"),
        (["--bench", "3", "--at", "0.5"], "--bench=3 is invalid"),
    ],
)
def test_a_benchmark_with_a_flag_it_ignores_is_refused(saved, args, needle, capsys):
    assert main(["video", str(saved), *args, *TINY]) == 2
    assert needle in _error_line(capsys)


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["--width", "0"], "error: --width=0 is invalid: allowed is an integer in [32, 8192] [px] (even"),
        (["--width", "129"], "error: --width=129 is invalid: allowed is an integer in [32, 8192] [px] (even"),
        (["--height", "8"], "error: --height=8 is invalid: allowed is an integer in [16, 4096] [px]"),
        (["--shadow-size", "10"], "error: --shadow-size=10 is invalid: allowed is an integer in [0, 16384]"),
        (["--samples", "17"], "error: --samples=17 is invalid: allowed is an integer in [0, 16]"),
    ],
)
def test_a_bad_size_names_its_own_flag_and_range(saved, tmp_path, args, line, capsys):
    assert main(["video", str(saved), "--out", str(tmp_path / "x.mp4"), *args]) == 2
    assert _error_line(capsys).startswith(line)
    assert not (tmp_path / "x.mp4").exists()


@pytest.mark.parametrize("at", ["1e9", "1.5", "-0.1"])
def test_a_still_outside_the_trial_is_refused_naming_at_and_the_duration(saved, tmp_path, at, capsys):
    duration = json.loads((saved / "trial.json").read_text())["result"]["sim_time_s"]
    still = tmp_path / "x.png"
    assert main(["video", str(saved), "--at", at, "--out", str(still), *TINY]) == 2
    line = _error_line(capsys)
    assert line.startswith(
        f"error: --at={float(at)!r} is invalid: allowed is a finite number in [0, {duration:g}]"
    )
    assert f"the trial lasts {duration:g} s" in line
    assert not still.exists()


def test_a_still_at_the_trials_end_is_drawn(saved, tmp_path, capsys):
    duration = json.loads((saved / "trial.json").read_text())["result"]["sim_time_s"]
    assert main(["video", str(saved), "--at", repr(duration), "--out", str(tmp_path / "end.png"), *TINY]) == 0
    assert (tmp_path / "end.png").is_file()
    capsys.readouterr()


def test_pictures_cast_no_shadow_unless_a_shadow_map_is_asked_for(saved):
    track = ReplayTrack.from_saved(load_trial(saved))
    with TrialPictures(track, VideoOptions(size=(64, 128))) as pictures:
        assert not pictures.replay.model.light_castshadow.any()
        assert pictures.replay.model.vis.quality.shadowsize == 0
    with TrialPictures(track, VideoOptions(size=(64, 128), shadow_size=256)) as pictures:
        assert list(pictures.replay.model.light_castshadow) == [1, 0]  # the key light only


def _whole_frame_caption(frame, lines, where=(0, 0), size=16, width=None):
    """The caption as it was drawn before: the whole frame through PIL (the reference)."""
    from PIL import Image, ImageDraw, ImageFont

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default(size=size)
    x, y = where
    band = (x, y, x + width if width is not None else image.width, y + len(lines) * (size + 4) + 6)
    draw.rectangle(band, fill=(0, 0, 0))
    for i, line in enumerate(lines):
        draw.text((x + 8, y + 4 + i * (size + 4)), line, fill=(255, 255, 255), font=font)
    return np.asarray(image)


@pytest.mark.parametrize(
    ("where", "width"), [((0, 0), None), ((0, 150), 200), ((200, 170), None), ((350, 10), 200)]
)
def test_a_caption_drawn_on_its_band_alone_equals_one_drawn_on_the_whole_frame(where, width):
    frame = np.random.default_rng(0).integers(0, 256, (200, 400, 3), dtype=np.uint8)
    lines = ["t = 5.00 s  Tilt", "white: normal"]  # shorter than the bands: nothing is cut
    for _ in range(2):  # drawn, then taken from the cache of bands
        drawn = overlays.caption(frame, lines, where=where, size=12, width=width)
        assert np.array_equal(drawn, _whole_frame_caption(frame, lines, where, 12, width))
    assert not np.array_equal(drawn, frame) and frame.flags.writeable


def test_trial_video_saves_the_trial_before_the_first_frame(tmp_path, monkeypatch, capsys):
    folder, video = tmp_path / "trial", tmp_path / "t.mp4"
    on_disk = []

    def refuse(self, track, options=None):
        on_disk.append(sorted(p.name for p in folder.iterdir()))
        raise VideoError("offscreen rendering is unavailable (test)")

    monkeypatch.setattr(TrialPictures, "__init__", refuse)
    args = ["trial", "--time-limit", "1", "--out", str(folder), "--video", str(video)]
    assert main(args) == 1
    line = _error_line(capsys)
    assert "offscreen rendering is unavailable (test)" in line and f"the trial is saved in {folder}" in line
    assert on_disk == [["log.npz", "trial.json"]]
    assert load_trial(folder).result["outcome"] == "timeout" and not video.exists()


def test_a_killed_trial_video_leaves_the_trial_and_no_video(tmp_path, monkeypatch, capsys):
    folder, video = tmp_path / "trial", tmp_path / "t.mp4"

    def killed(self, instant):
        raise KeyboardInterrupt

    monkeypatch.setattr(TrialPictures, "frame", killed)
    assert main(["trial", "--time-limit", "1", "--out", str(folder), "--video", str(video)]) == 130
    assert sorted(p.name for p in folder.iterdir()) == ["log.npz", "trial.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial"]  # no video, no partial file
    assert "trial at dr" in capsys.readouterr().out  # its summary was printed before the render
