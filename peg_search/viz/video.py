"""Pictures of a saved trial: an overview beside a close-up in which the tilt shows, as MP4 or PNG.

Everything drawn comes from the trial's own files (``trial.json``, ``log.npz``): the scene model is
loaded for the trial's scene configuration, and each frame sets the arm to the logged joint
positions of its instant (:class:`~peg_search.sim.simulator.Replay`, kinematics only) and adds the
overlays of :mod:`peg_search.viz.overlays`. Nothing is simulated again; ``trial --video`` renders
the files of the trial it has just run, through the same code.

Frame k shows the instant k * speed / fps; a trial of T simulated seconds gets
round(T / speed * fps) frames (:func:`~peg_search.viz.replay.frame_count`).

The renderer's OpenGL platform is chosen when it is made (:mod:`peg_search.viz.gl`: EGL on Linux
without a display, the platform's default elsewhere, ``MUJOCO_GL`` if set).
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import NamedTuple

import mujoco
import numpy as np

from peg_search.errors import InvalidParameterError, PegSearchError
from peg_search.experiment.storage import (
    STILL_SUFFIXES,
    VIDEO_SUFFIXES,
    ResultsStore,
    check_trial_folder,
    replacing,
    save_trial,
    trial_parameters,
    video_file,
)
from peg_search.experiment.sweep import SweepConfig, video_keys
from peg_search.experiment.trial import TrialConfig, TrialResult, run_trial
from peg_search.sim.model import load_scene
from peg_search.sim.simulator import Replay
from peg_search.validation import Bound
from peg_search.viz.gl import offscreen_renderer
from peg_search.viz.overlays import (
    DEFAULT_LAYERS,
    Layer,
    add_layers,
    caption,
    on_rim,
    tilt_axis_layer,
    top_view_inset,
)
from peg_search.viz.plotting import SavedTrial, load_trial
from peg_search.viz.replay import MIN_PUSH_FORCE, FrameSample, ReplayTrack

__all__ = [
    "TrialPictures",
    "VideoError",
    "VideoOptions",
    "VideoStats",
    "bench_video",
    "record_trial",
    "render_sweep_videos",
    "replay_still",
    "replay_video",
    "write_still",
    "write_video",
]


#: Half-angle of the key light's cone in the pictures [deg].
KEY_LIGHT_CUTOFF = 8.0
#: Opacity of the peg in the close-up, so that the axis lines inside it show [-].
PEG_ALPHA_CLOSEUP = 0.25
#: What the frame's size and quality settings allow, by the flag of ``peg-search video`` that sets each.
_SETTINGS = {
    "--height": Bound(unit="px", low=16, high=4096, integer=True),
    "--width": Bound(unit="px", low=32, high=8192, integer=True, note="even: two panels side by side"),
    "--shadow-size": Bound(unit="px", low=0, high=16384, integer=True, note="0 for no shadows, else >= 64"),
    "--samples": Bound(low=0, high=16, integer=True),
}


class VideoError(PegSearchError):
    """The video could not be rendered or written."""


def _check_suffix(path: Path, allowed: tuple[str, ...]) -> None:
    if path.suffix.lower() not in allowed:
        raise InvalidParameterError("--out", str(path), f"a file ending in {', '.join(allowed)}")


@dataclass(frozen=True)
class VideoOptions:
    """How a trial's pictures are made.

    Attributes:
        fps: Frames per video second [1/s].
        speed: Simulated seconds per video second [-] (1 is real time).
        size: (height, width) of the whole frame, overview left and close-up right [px].
        exaggeration: Factor on the tilt of the peg axis drawn in the close-up [-].
        shadow_size: Side of the shadow map [px] (MuJoCo's ``quality/shadowsize``); 0, the
            default, draws no shadows: on a software renderer the shadow passes cost most of a
            frame (``docs/guide/pictures.md``).
        samples: Multisampling of the offscreen buffer [-] (``quality/offsamples``); 0, the
            default, draws none: 4 smooths the edges of the lines at about twice the OpenGL time.
        closeup_distance: Distance of the close-up camera from what it looks at [m].
        closeup_elevation: Elevation of the close-up camera, negative is from above [deg].
    """

    fps: int = 30
    speed: float = 1.0
    size: tuple[int, int] = (720, 1280)
    exaggeration: float = 10.0
    shadow_size: int = 0
    samples: int = 0
    closeup_distance: float = 0.075
    closeup_elevation: float = -8.0

    def __post_init__(self) -> None:
        if not isinstance(self.fps, int) or isinstance(self.fps, bool) or not 1 <= self.fps <= 240:
            raise InvalidParameterError("--fps", self.fps, "an integer in [1, 240] [1/s]")
        if not (isinstance(self.speed, int | float) and math.isfinite(self.speed) and self.speed > 0):
            raise InvalidParameterError("--speed", self.speed, "a finite number > 0")
        height, width = self.size
        settings = {
            "--height": height,
            "--width": width,
            "--shadow-size": self.shadow_size,
            "--samples": self.samples,
        }
        for flag, value in settings.items():
            bound = _SETTINGS[flag]
            if not bound.admits(value):
                raise InvalidParameterError(flag, value, bound.allowed(), bound=bound)
        for flag, value, refused in (
            ("--width", width, width % 2 == 1),
            ("--shadow-size", self.shadow_size, 0 < self.shadow_size < 64),
        ):
            if refused:
                raise InvalidParameterError(flag, value, _SETTINGS[flag].allowed(), bound=_SETTINGS[flag])
        if not (math.isfinite(self.exaggeration) and self.exaggeration >= 1.0):
            raise InvalidParameterError("exaggeration", self.exaggeration, "a finite number >= 1")


def _light_for_pictures(model: mujoco.MjModel, options: VideoOptions, target: np.ndarray) -> None:
    """Drawing settings of the replay's own model (its physics is not touched).

    The offscreen buffer fits the panels; shadow map size and multisampling as ``options`` say. The
    key light is narrowed to a cone on the hole, so that a shadow map spends its texels there (the
    scene's 45 deg cone over 1.7 m leaves about 1 mm per texel: jagged shadows in a close-up), and
    casts a shadow only with a shadow map (``shadow_size`` > 0); the fill light casts none (two
    overlapping shadows); the headlight lifts the side the key light leaves dark.
    """
    height, width = options.size
    vis = model.vis
    vis.global_.offwidth = max(int(vis.global_.offwidth), width // 2)
    vis.global_.offheight = max(int(vis.global_.offheight), height)
    vis.quality.shadowsize = options.shadow_size
    vis.quality.offsamples = options.samples
    vis.headlight.ambient[:] = 0.25
    vis.headlight.diffuse[:] = 0.35
    for light in range(model.nlight):  # the first is the key light (models/scene.xml: "key")
        if light == 0:
            direction = target - model.light_pos[light]
            model.light_dir[light] = direction / np.linalg.norm(direction)
            model.light_cutoff[light] = KEY_LIGHT_CUTOFF
            model.light_castshadow[light] = options.shadow_size > 0
        else:
            model.light_castshadow[light] = 0
            model.light_diffuse[light] = 0.3


class TrialPictures:
    """The one renderer of a trial's frames, for videos and stills.

    Args:
        track: The trial's data.
        options: Sizes, rates and quality.

    Attributes:
        seconds: Wall time spent so far on the frames drawn, by part [s]: ``scene`` (the arm set to
            its logged posture, MuJoCo's scene update and the overlays' geoms), ``opengl``
            (rendering both views and reading their pixels back) and ``text`` (joining the views,
            the captions and the top view, drawn with PIL).

    Raises:
        VideoError: Offscreen rendering is unavailable.
    """

    def __init__(self, track: ReplayTrack, options: VideoOptions | None = None) -> None:
        self.track = track
        self.options = options = options or VideoOptions()
        self.replay = Replay(load_scene(track.scene, world=track.world))
        height, width = options.size
        self._panel = (height, width // 2)
        _light_for_pictures(self.replay.model, options, track.position_hole_in_world)
        self._peg_geom = self.replay.model.geom("peg").id
        try:
            self._renderer = offscreen_renderer(self.replay.model, height, width // 2)
        except Exception as exc:
            raise VideoError(
                f"offscreen rendering is unavailable ({exc}); try MUJOCO_GL=egl or osmesa"
            ) from None
        e = track.displacement_true_in_world
        azimuth = math.degrees(math.atan2(e[1], e[0])) + 90.0  # looking along the chord it tilts about
        if math.cos(math.radians(azimuth)) > 0.0:  # from the side away from the arm's base (-x)
            azimuth += 180.0
        self._azimuth = azimuth
        self._overview = self._free_camera(distance=0.55, elevation=-22.0, azimuth=azimuth, height=0.12)
        self._closeup = self._free_camera(
            distance=options.closeup_distance,
            elevation=options.closeup_elevation,
            azimuth=azimuth,
            height=0.012,
        )
        self._closeup_layers = (*DEFAULT_LAYERS, tilt_axis_layer(options.exaggeration))
        self.seconds = {"scene": 0.0, "opengl": 0.0, "text": 0.0}

    def _free_camera(
        self, distance: float, elevation: float, azimuth: float, height: float
    ) -> mujoco.MjvCamera:
        """A free camera on the middle of p_hat and the hole.

        Args:
            distance: From the point looked at [m].
            elevation: Negative is from above [deg].
            azimuth: Direction it looks in, about {W}'s z from +x [deg].
            height: Of the point looked at above the plate [m].
        """
        track = self.track
        e = track.displacement_true_in_world
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        middle = track.position_estimate_in_world + 0.5 * np.array([e[0], e[1], 0.0])
        camera.lookat[:] = middle + np.array([0.0, 0.0, height])
        camera.distance = distance
        camera.elevation = elevation
        camera.azimuth = azimuth
        return camera

    def __enter__(self) -> TrialPictures:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """Free the renderer."""
        self._renderer.close()

    def _view(
        self, camera: mujoco.MjvCamera, sample: FrameSample, layers: Sequence[Layer], peg_alpha: float = 1.0
    ) -> np.ndarray:
        start = time.perf_counter()
        scene = self.replay.update_scene(self._renderer, camera)
        for geom in scene.geoms[: scene.ngeom]:
            if geom.objtype == mujoco.mjtObj.mjOBJ_SITE:  # {P} and {H} markers: the overlays say more
                geom.rgba[3] = 0.0
            elif geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid == self._peg_geom:
                geom.rgba[3] = peg_alpha
        add_layers(scene, self.track, sample, layers)
        drawn = time.perf_counter()
        image = self._renderer.render()
        self.seconds["scene"] += drawn - start
        self.seconds["opengl"] += time.perf_counter() - drawn
        return image

    def frame(self, instant: float) -> tuple[FrameSample, np.ndarray]:
        """The frame at ``instant`` [s]: the logged row it shows, and the RGB image (h, w, 3)."""
        track, options = self.track, self.options
        start = time.perf_counter()
        sample = track.sample(instant)
        self.replay.show(sample.q)
        self.seconds["scene"] += time.perf_counter() - start
        left = self._view(self._overview, sample, DEFAULT_LAYERS)
        right = self._view(self._closeup, sample, self._closeup_layers, PEG_ALPHA_CLOSEUP)
        start = time.perf_counter()
        image = np.concatenate([left, right], axis=1)
        height, panel = self._panel
        size = max(10, min(18, height // 32))
        force = float(np.linalg.norm(sample.force_ff_in_world))
        where = "rim" if on_rim(track, sample) else "centre"
        push = f"push {force:4.1f} N at the {where}" if force >= MIN_PUSH_FORCE else "no push"
        image = caption(
            image,
            [
                f"t = {sample.time:6.2f} s   {sample.state:<9}  tilt {math.degrees(sample.tilt):4.2f} deg   "
                f"{push}   ({track.label}, x{options.speed:g})"
            ],
            size=size,
        )
        side = min(panel, height) * 3 // 8
        top = height - 2 * (size + 4) - 6 - side - 8
        image = top_view_inset(image, track, sample, (panel - side - 8, top), side, self._azimuth)
        legend = [
            "blue: estimate p_hat (start)   green: true hole",
            "red: push on the rim (rings: earlier)   orange: estimated e   black: chord",
        ]

        image = caption(image, legend, where=(0, height - 2 * (size + 4) - 6), size=size, width=panel)
        closeup = [
            "close-up along the tilt axis" + self._belief_text(sample),
            f"white: plate normal, orange: peg axis, tilt exaggerated x{options.exaggeration:g}",
        ]
        image = caption(image, closeup, where=(panel, height - 2 * (size + 4) - 6), size=size)
        self.seconds["text"] += time.perf_counter() - start
        return sample, image

    def _belief_text(self, sample: FrameSample) -> str:
        """What the heat map shows at the frame's instant, or nothing without a belief."""
        belief = self.track.belief
        if belief is None:
            return ""
        k = belief.index_at(sample.time)
        if k is None:
            return "   heat: belief b (none yet)"
        return f"   heat: belief b, update {k + 1} of {len(belief.time)} (from {belief.time[k]:.2f} s)"

    def frames(self) -> Iterator[tuple[FrameSample, np.ndarray]]:
        """Every frame of the video, in order: (the logged row shown, the image)."""
        for instant in self.track.frame_times(self.options.fps, self.options.speed):
            yield self.frame(float(instant))


class VideoStats(NamedTuple):
    """What writing a video took.

    Attributes:
        frames: Frames written [-].
        render_ms_per_frame: Mean time to draw one frame, both views, overlays and text [ms].
        encode_ms_per_frame: Mean time to hand one frame to the encoder [ms].
        wall_s: The whole call, with loading the scene and closing the file [s].
        scene_ms_per_frame: Of the drawing, the mean in MuJoCo's scene update and the overlays'
            geoms (:attr:`TrialPictures.seconds`) [ms].
        opengl_ms_per_frame: Of the drawing, the mean in rendering both views and reading their
            pixels back [ms].
        text_ms_per_frame: Of the drawing, the mean in the captions and the top view [ms].
    """

    frames: int
    render_ms_per_frame: float
    encode_ms_per_frame: float
    wall_s: float
    scene_ms_per_frame: float
    opengl_ms_per_frame: float
    text_ms_per_frame: float


#: Called after each frame written with the frames done so far and the frames in all [-].
FrameCallback = Callable[[int, int], None]


def _write_frames(
    pictures: TrialPictures, instants: np.ndarray, path: Path, start: float, on_frame: FrameCallback | None
) -> VideoStats:
    """Draw the frames at ``instants`` [s] and encode them into ``path`` (through :func:`replacing`).

    Args:
        pictures: The trial's renderer.
        instants: The frames' instants [s].
        path: The video file.
        start: :func:`time.perf_counter` when the call that times it began [s].
        on_frame: Called after each frame, or None.
    """
    import imageio.v2 as imageio

    count, render, encode = 0, 0.0, 0.0
    spent = dict(pictures.seconds)
    try:
        # closing(): imageio's own context leaves ffmpeg running, still writing, after an error
        with (
            replacing(path) as partial,
            contextlib.closing(
                imageio.get_writer(partial, fps=pictures.options.fps, macro_block_size=1)
            ) as writer,
        ):
            for instant in instants:
                t0 = time.perf_counter()
                _, image = pictures.frame(float(instant))
                t1 = time.perf_counter()
                writer.append_data(image)
                render, encode, count = render + t1 - t0, encode + time.perf_counter() - t1, count + 1
                if on_frame is not None:
                    on_frame(count, len(instants))
    except (OSError, ValueError, RuntimeError) as exc:
        raise VideoError(f"could not write {path}: {exc}") from None
    parts = (1e3 * (pictures.seconds[k] - spent[k]) / count for k in ("scene", "opengl", "text"))
    return VideoStats(count, 1e3 * render / count, 1e3 * encode / count, time.perf_counter() - start, *parts)


def write_video(
    trial: SavedTrial, path: Path, options: VideoOptions | None = None, on_frame: FrameCallback | None = None
) -> VideoStats:
    """Render a saved trial's video to ``path`` (``.mp4``, or ``.gif``).

    The video is written under a temporary name beside ``path`` and renamed onto it at the end
    (:func:`~peg_search.experiment.storage.replacing`): an interrupted render leaves no truncated
    ``path``, and an earlier file there stays until the new one is whole.

    Args:
        trial: The saved trial.
        path: The video file.
        options: How it is made (the defaults of :class:`VideoOptions` if None).
        on_frame: Called after each frame with the frames done and the frames in all (a progress bar).

    Raises:
        VideoError: Rendering is unavailable or the file could not be written.
    """
    start = time.perf_counter()
    options = options or VideoOptions()
    _check_suffix(path, VIDEO_SUFFIXES)
    path.parent.mkdir(parents=True, exist_ok=True)
    with TrialPictures(ReplayTrack.from_saved(trial), options) as pictures:
        instants = pictures.track.frame_times(options.fps, options.speed)
        return _write_frames(pictures, instants, path, start, on_frame)


def bench_video(
    trial: SavedTrial,
    options: VideoOptions | None = None,
    frames: int = 30,
    on_frame: FrameCallback | None = None,
) -> VideoStats:
    """What a frame of :func:`write_video` costs, from ``frames`` of its frames spread evenly over it.

    They are drawn and encoded as :func:`write_video` does, into a temporary file that is removed:
    nothing is written. One frame drawn first, before the timing, builds the renderer's state.

    Args:
        trial: The saved trial.
        options: How the video is made (the defaults of :class:`VideoOptions` if None).
        frames: How many frames are timed (at most the video's) [-].
        on_frame: Called after each timed frame with the frames done and ``frames``.

    Raises:
        InvalidParameterError: ``frames`` is not a positive integer.
        VideoError: Rendering is unavailable.
    """
    import tempfile

    start = time.perf_counter()
    Bound(low=1, integer=True).check("--bench", frames)
    options = options or VideoOptions()
    with TrialPictures(ReplayTrack.from_saved(trial), options) as pictures:
        every = pictures.track.frame_times(options.fps, options.speed)
        chosen = every[np.unique(np.linspace(0, len(every) - 1, min(frames, len(every))).round().astype(int))]
        pictures.frame(float(chosen[0]))
        with tempfile.TemporaryDirectory() as folder:
            return _write_frames(pictures, chosen, Path(folder) / "bench.mp4", start, on_frame)


def replay_video(run_dir: Path, path: Path, options: VideoOptions | None = None) -> VideoStats:
    """Render the trial saved in ``run_dir`` to a video.

    Raises:
        PlotError: ``run_dir`` is not a readable trial folder.
        VideoError: Rendering is unavailable or the file could not be written.
    """
    return write_video(load_trial(run_dir), path, options)


def replay_still(run_dir: Path, time: float, path: Path, options: VideoOptions | None = None) -> FrameSample:
    """Write the frame at ``time`` [s] of the trial in ``run_dir`` as a PNG; returns what it shows."""
    return write_still(load_trial(run_dir), time, path, options)


def write_still(
    trial: SavedTrial, time: float, path: Path, options: VideoOptions | None = None
) -> FrameSample:
    """Write the frame at ``time`` [s] of a saved trial as a PNG (or JPEG); returns what it shows.

    Written like :func:`write_video`'s videos: under a temporary name, renamed onto ``path``.

    Raises:
        InvalidParameterError: ``time`` lies outside the trial, [0, its duration] (named ``--at``,
            the flag of ``peg-search video`` that gives it).
        VideoError: Rendering is unavailable or the file could not be written.
    """
    from PIL import Image

    track = ReplayTrack.from_saved(trial)
    within = Bound(unit="s", low=0.0, high=track.duration, note=f"the trial lasts {track.duration:g} s")
    within.check("--at", time)
    _check_suffix(path, STILL_SUFFIXES)
    with TrialPictures(track, options) as pictures:
        sample, image = pictures.frame(time)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with replacing(path) as partial:
            Image.fromarray(image).save(partial, optimize=True)
    except (OSError, ValueError) as exc:
        raise VideoError(f"could not write {path}: {exc}") from None
    return sample


def render_sweep_videos(
    config: SweepConfig,
    store: ResultsStore,
    options: VideoOptions | None = None,
    on_video: Callable[[Path], None] | None = None,
) -> list[Path]:
    """Render the videos of a sweep's chosen trials (``config.video_every``) from their logs.

    Called once the sweep's trials are done, in this process, so that it slows none of them. Each
    video goes to :func:`~peg_search.experiment.storage.video_file` (written under a temporary name,
    renamed into place, :func:`write_video`); one already there is kept, so a rerun renders only what
    is missing. A chosen trial without a log folder (stored with ``--no-logs`` before videos were
    asked for) has none.

    Args:
        config: The sweep (:func:`~peg_search.experiment.sweep.video_keys` chooses the trials).
        store: Its store, open.
        options: How the videos are made (the defaults of :class:`VideoOptions` if None).
        on_video: Called with each video's path once it is written.

    Returns:
        The chosen trials' videos, in grid order, written now or before.
    """
    rows = {row.key: row for row in store.trials()}
    paths = []
    for key in video_keys(config):
        path = video_file(store.directory, *key)
        row = rows.get(key)
        if not path.is_file():
            if row is None or row.log_dir is None or not Path(row.log_dir).is_dir():
                continue
            write_video(load_trial(Path(row.log_dir)), path, options)
            if on_video is not None:
                on_video(path)
        paths.append(path)
    return paths


def record_trial(
    config: TrialConfig,
    folder: Path,
    path: Path,
    speed: float = 1.0,
    fps: int = 30,
    size: tuple[int, int] = (720, 1280),
    on_frame: FrameCallback | None = None,
    on_saved: Callable[[TrialResult], None] | None = None,
) -> TrialResult:
    """Run a trial, save it into ``folder``, then render its video from the files saved there.

    The trial's folder is written before the first frame is drawn (as
    :func:`~peg_search.experiment.storage.save_trial` writes it): a render that fails or is
    killed leaves the trial's results on disk, to render again with :func:`replay_video`.

    Args:
        config: The experiment.
        folder: The trial's folder (:func:`~peg_search.experiment.storage.check_trial_folder`:
            new, empty, or this same trial's).
        path: The video file (``.mp4``, or ``.gif``).
        speed: Simulated seconds per video second [-] (1 is real time).
        fps: Frames per second of the video [1/s].
        size: (height, width) of the frames [px].
        on_frame: Called after each frame with the frames done and the frames in all.
        on_saved: Called with the trial's result once its folder is written, before the first frame.

    Raises:
        StoreError: ``folder`` holds something the trial may not replace (before the trial runs).
        VideoError: Rendering is unavailable or the video could not be written (the trial is saved).
    """
    options = VideoOptions(fps=fps, speed=speed, size=size)  # checked before the trial runs
    _check_suffix(path, VIDEO_SUFFIXES)
    check_trial_folder(folder, trial_parameters(config))
    result = run_trial(config)
    save_trial(result, config, folder)
    if on_saved is not None:
        on_saved(result)
    write_video(load_trial(folder), path, options, on_frame)
    return result
