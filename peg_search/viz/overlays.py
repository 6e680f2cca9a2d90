"""What the pictures draw over the scene, from a trial's own files only.

Each overlay is a *layer*: a function ``layer(scene, track, sample)`` that adds MuJoCo user geoms
(:func:`mujoco.mjv_initGeom`) to an ``MjvScene`` after the model's geoms are in it. The same layers
serve videos and the interactive viewer (its ``user_scn``). The default layers
(:data:`DEFAULT_LAYERS`):

- the estimate p_hat (where the peg started) as a blue ring of the hole's radius, the true hole as a
  green ring;
- the commanded feed-forward force on the rim: a red dot at its point {a} and a red arrow along the
  force, just outside the rim so the peg does not hide it; a press at the centre is named in the
  caption only;
- the strategy's estimated direction, an orange arrow along e_hat beside p_hat, once it had one;
- the strategy's belief b(h) over the hole's centre, when its log holds one (``belief.npz``): the
  update in force at the frame's instant as a heat map of flat cells on the plate
  (:func:`belief_layer`).

:func:`tilt_axis_layer` adds, for the close-up, the plate's normal through {P} and the peg axis with
its tilt exaggerated. :func:`caption` writes text onto a frame with PIL, and :func:`top_view_inset`
a small top view of the plate (the belief, the same rings, the peg, the push point, the estimate)
that stays readable where the 3-D overlays are small or the peg hides the plate.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from peg_search.viz.replay import HEAT_FLOOR, FrameSample, HeatMap, ReplayTrack

__all__ = [
    "DEFAULT_LAYERS",
    "STYLE",
    "Layer",
    "OverlayStyle",
    "add_layers",
    "belief_layer",
    "caption",
    "direction_layer",
    "force_layer",
    "holes_layer",
    "on_rim",
    "tilt_axis_layer",
    "top_view_inset",
]

#: Adds geoms for one frame to a scene: ``layer(scene, track, sample)``.
Layer = Callable[[mujoco.MjvScene, ReplayTrack, FrameSample], None]

RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class OverlayStyle:
    """Colours and sizes of the overlays.

    Attributes:
        estimate: Colour of the p_hat ring [RGBA, 0..1].
        hole: Colour of the true hole's ring [RGBA].
        force: Colour of the force arrow [RGBA].
        direction: Colour of the estimated direction [RGBA].
        reference: Colour of the plate normal in the close-up [RGBA].
        line_width: Width of rings and lines [px].
        metres_per_newton: Length of the force arrow per newton [m/N].
        arrow_radius: Shaft radius of the arrows [m].
        lift: Height of the rings above the plate, so they are not inside it [m].
        rim_gap: Gap between the force arrow and the peg's wall [m].
        direction_length: Length of the estimated direction's arrow [m].
        heat_colormap: Matplotlib colour map of the belief's heat map, from its floor to its peak.
        heat_alpha: Opacity of the heat map's emptiest and fullest drawn cells [-].
        heat_cells: Most cells of the heat map on the plate; a broad belief is drawn coarser (each
            cell is a geom: 950 of them cost 0.55 s a frame on a software renderer) [-].
    """

    estimate: RGBA = (0.15, 0.45, 1.0, 1.0)
    hole: RGBA = (0.1, 0.85, 0.25, 1.0)
    force: RGBA = (0.95, 0.1, 0.1, 1.0)
    direction: RGBA = (1.0, 0.55, 0.0, 1.0)
    reference: RGBA = (1.0, 1.0, 1.0, 0.9)
    line_width: float = 3.0
    metres_per_newton: float = 0.0015
    arrow_radius: float = 0.0007
    lift: float = 0.0002
    rim_gap: float = 0.0012
    direction_length: float = 0.012
    heat_colormap: str = "inferno"
    heat_alpha: tuple[float, float] = (0.3, 0.9)
    heat_cells: int = 400


#: The style every overlay uses.
STYLE = OverlayStyle()
#: Most cells of the top view's heat map: pixels, not geoms, so the belief's own grid [-].
INSET_HEAT_CELLS = 1_000_000
_IDENTITY = np.eye(3).ravel()


def _geom(scene: mujoco.MjvScene, kind: int, rgba: RGBA) -> mujoco.MjvGeom | None:
    """The next free user geom of ``scene``, initialised; None when the scene is full."""
    if scene.ngeom >= scene.maxgeom:
        return None
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, kind, np.zeros(3), np.zeros(3), _IDENTITY, np.array(rgba, dtype=np.float32))
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return geom


def _segment(scene: mujoco.MjvScene, start: np.ndarray, end: np.ndarray, rgba: RGBA, width: float) -> None:
    geom = _geom(scene, mujoco.mjtGeom.mjGEOM_LINE, rgba)
    if geom is not None:
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width, start, end)


#: MuJoCo (measured on 4.0.1) draws an arrow geom half as long as the ``size[2]`` that
#: ``mjv_connector`` gives it; cylinders and lines it draws whole. ``tests/test_video.py`` checks
#: that a drawn arrow ends where a line between the same points does.
ARROW_LENGTH_FACTOR = 2.0


def _arrow(scene: mujoco.MjvScene, start: np.ndarray, end: np.ndarray, rgba: RGBA, radius: float) -> None:
    """An arrow from ``start`` to ``end`` [m], its head at ``end``."""
    geom = _geom(scene, mujoco.mjtGeom.mjGEOM_ARROW, rgba)
    if geom is not None:
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, radius, start, end)
        geom.size[2] *= ARROW_LENGTH_FACTOR


def _ring(scene: mujoco.MjvScene, centre: np.ndarray, radius: float, rgba: RGBA, width: float) -> None:
    """A horizontal circle of line segments."""
    angles = np.linspace(0.0, 2.0 * math.pi, 65)
    points = centre + radius * np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    for a, b in itertools.pairwise(points):
        _segment(scene, a, b, rgba, width)


def holes_layer(scene: mujoco.MjvScene, track: ReplayTrack, sample: FrameSample) -> None:
    """The estimate p_hat (blue) and the true hole (green), rings of the hole's radius on the plate."""
    lift = np.array([0.0, 0.0, STYLE.lift])
    radius = track.scene.hole_radius
    _ring(scene, track.position_estimate_in_world + lift, radius, STYLE.estimate, STYLE.line_width)
    _ring(scene, track.position_hole_in_world + lift, radius, STYLE.hole, STYLE.line_width)


def on_rim(track: ReplayTrack, sample: FrameSample) -> bool:
    """Whether the commanded point {a} is on the rim rather than near the peg's axis."""
    return bool(track.on_rim[sample.index])


def _pushes_rim(track: ReplayTrack, sample: FrameSample) -> bool:
    return bool(track.pushing_rim[sample.index])


def _heat_colours(level: np.ndarray) -> np.ndarray:
    """RGBA [0..1] of heat-map cells from their :attr:`~peg_search.viz.replay.HeatMap.level` [-], (m,) -> (m, 4)."""
    from matplotlib import colormaps

    low, high = STYLE.heat_alpha
    span = (level - HEAT_FLOOR) / (1.0 - HEAT_FLOOR)
    colours = np.asarray(colormaps[STYLE.heat_colormap](0.2 + 0.65 * span))
    colours[:, 3] = low + (high - low) * span
    return colours


def belief_layer(scene: mujoco.MjvScene, track: ReplayTrack, sample: FrameSample) -> None:
    """The belief in force at the frame's instant: a flat cell on the plate per heat-map cell.

    Colour and opacity grow with the cell's density over the densest cell's (peak-normalised); cells
    below :data:`~peg_search.viz.replay.HEAT_FLOOR` of it are not drawn.
    """
    found = track.belief_heat(sample.time, STYLE.heat_cells)
    if found is None:
        return
    centres, level = found[1].cells()
    half = 0.5 * found[1].cell
    z = track.position_hole_in_world[2] + 0.5 * STYLE.lift
    for (x, y), rgba in zip(centres, _heat_colours(level), strict=True):
        geom = _geom(scene, mujoco.mjtGeom.mjGEOM_BOX, tuple(rgba))
        if geom is None:
            return
        geom.size[:] = (half, half, 0.1 * STYLE.lift)
        geom.pos[:] = (x, y, z)
        geom.emission = 0.3


def force_layer(scene: mujoco.MjvScene, track: ReplayTrack, sample: FrameSample) -> None:
    """The commanded push on the rim: a dot at its point {a}, an arrow along the force beside it."""
    if not _pushes_rim(track, sample):
        return
    force = sample.force_ff_in_world
    offset = sample.point_ff_in_world - sample.position_peg_in_world
    offset[2] = 0.0
    reach = float(np.linalg.norm(offset))
    point = sample.point_ff_in_world
    marker = _geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, STYLE.force)
    if marker is not None:
        marker.size[:] = 2.0 * STYLE.arrow_radius
        marker.pos[:] = point
    tip = point + offset / reach * (STYLE.rim_gap + STYLE.arrow_radius)
    _arrow(scene, tip - force * STYLE.metres_per_newton, tip, STYLE.force, STYLE.arrow_radius)


def direction_layer(scene: mujoco.MjvScene, track: ReplayTrack, sample: FrameSample) -> None:
    """The strategy's estimated direction, once it had one: an arrow along e_hat.

    It starts just outside the p_hat ring (inside, the peg would hide it: |e| < the peg's radius).
    """
    e_hat = track.displacement_estimate_in_world
    if e_hat is None or not sample.estimate_known:
        return
    unit = np.array([e_hat[0], e_hat[1], 0.0]) / max(float(np.linalg.norm(e_hat)), 1e-12)
    start = track.position_estimate_in_world + (track.scene.hole_radius + STYLE.rim_gap) * unit
    start[2] += 2.0 * STYLE.lift + STYLE.arrow_radius
    _arrow(scene, start, start + STYLE.direction_length * unit, STYLE.direction, STYLE.arrow_radius)


def tilt_axis_layer(exaggeration: float, length: float = 0.05) -> Layer:
    """For the close-up: the vertical through {P} and the peg axis with its tilt times ``exaggeration``.

    Args:
        exaggeration: Factor on the tilt angle of the drawn axis [-] (1 draws it true).
        length: Length of both lines above {P} [m].
    """

    def layer(scene: mujoco.MjvScene, track: ReplayTrack, sample: FrameSample) -> None:
        origin = sample.position_peg_in_world
        up = -sample.rotation_peg_in_world[:, 2]  # the peg axis, from the end face towards the flange
        horizontal = np.array([up[0], up[1], 0.0])
        norm = float(np.linalg.norm(horizontal))
        angle = min(exaggeration * sample.tilt, 0.5 * math.pi)
        lean = horizontal / norm if norm > 1e-12 else np.zeros(3)
        drawn = math.cos(angle) * np.array([0.0, 0.0, 1.0]) + math.sin(angle) * lean
        _segment(scene, origin, origin + length * np.array([0.0, 0.0, 1.0]), STYLE.reference, 2.0)
        _segment(scene, origin, origin + length * drawn, STYLE.direction, STYLE.line_width)

    return layer


#: The overlays of every view.
DEFAULT_LAYERS: tuple[Layer, ...] = (holes_layer, force_layer, direction_layer, belief_layer)


def add_layers(
    scene: mujoco.MjvScene, track: ReplayTrack, sample: FrameSample, layers: Sequence[Layer]
) -> None:
    """Add every layer's geoms for one frame to ``scene`` (after the model's)."""
    for layer in layers:
        layer(scene, track, sample)


def caption(
    frame: np.ndarray,
    lines: Sequence[str],
    where: tuple[int, int] = (0, 0),
    size: int = 16,
    width: int | None = None,
) -> np.ndarray:
    """Text lines on a dark band at ``where`` (x, y) [px] of an RGB frame; returns the new frame.

    Args:
        frame: RGB image, (h, w, 3) uint8.
        lines: The text, one entry a line.
        where: Top-left corner of the band [px].
        size: Font size [px].
        width: Width of the band [px]; None spans to the frame's right edge.
    """
    x, y = where
    height, full = frame.shape[:2]
    right = min(full, x + width + 1 if width is not None else full)
    bottom = min(height, y + len(lines) * (size + 4) + 7)
    out = frame.copy()
    if right > x and bottom > y:
        out[y:bottom, x:right] = _text_band(tuple(lines), size, right - x, bottom - y)
    return out


@functools.lru_cache(maxsize=32)
def _text_band(lines: tuple[str, ...], size: int, width: int, height: int) -> np.ndarray:
    """White text lines on black, ``height`` x ``width`` [px], (height, width, 3) uint8, read-only.

    Only the band goes through PIL (a whole frame there and back costs about 10 ms), and a band
    drawn before is reused: a video's legends are the same in every frame.
    """
    from PIL import Image, ImageDraw, ImageFont

    band = Image.new("RGB", (width, height))
    draw = ImageDraw.Draw(band)
    font = ImageFont.load_default(size=size)
    for i, line in enumerate(lines):
        draw.text((8, 4 + i * (size + 4)), line, fill=(255, 255, 255), font=font)
    pixels = np.array(band)
    pixels.setflags(write=False)
    return pixels


def _rgb(rgba: RGBA) -> tuple[int, int, int]:
    return (round(255 * rgba[0]), round(255 * rgba[1]), round(255 * rgba[2]))


def _chord(
    centre_a: np.ndarray, radius_a: float, centre_b: np.ndarray, radius_b: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The two points where two horizontal circles cross [m], (2,) each; None where they do not."""
    d_vec = np.asarray(centre_b)[:2] - np.asarray(centre_a)[:2]
    d = float(np.linalg.norm(d_vec))
    if d < 1e-9 or d >= radius_a + radius_b or d <= abs(radius_a - radius_b):
        return None
    along = (d * d + radius_a * radius_a - radius_b * radius_b) / (2.0 * d)
    half = math.sqrt(max(radius_a * radius_a - along * along, 0.0))
    unit = d_vec / d
    foot = np.asarray(centre_a)[:2] + along * unit
    normal = np.array([-unit[1], unit[0]])
    return foot + half * normal, foot - half * normal


def _heat_pixels(image: np.ndarray, heat: HeatMap, xy_in_world: np.ndarray) -> np.ndarray:
    """``image`` (h, w, 3) with the heat map blended over it, the pixels at ``xy_in_world`` [m], (h, w, 2)."""
    index = np.floor((xy_in_world - heat.origin_xy_in_world) / heat.cell).astype(np.int64)
    inside = np.all((index >= 0) & (index < np.array(heat.density.shape)), axis=2)
    level = np.zeros(image.shape[:2])
    level[inside] = heat.level[index[inside][:, 0], index[inside][:, 1]]
    drawn = level >= HEAT_FLOOR
    colours = _heat_colours(level[drawn])
    out = image.astype(np.float64)
    alpha = colours[:, 3:]
    out[drawn] = (1.0 - alpha) * out[drawn] + alpha * 255.0 * colours[:, :3]
    return np.asarray(np.round(out), dtype=np.uint8)


def top_view_inset(
    frame: np.ndarray,
    track: ReplayTrack,
    sample: FrameSample,
    where: tuple[int, int],
    side: int,
    azimuth: float,
    half_width: float = 0.022,
) -> np.ndarray:
    """A 2-D top view of the plate drawn on the frame: the belief, the rings, the peg, the pushes, the estimate.

    The belief (when the log holds one) is the heat map of :func:`belief_layer` with a black cross
    on its densest cell; earlier pushes on the rim are small red rings, the one in progress a dot.

    The black line is the chord where the peg's and the hole's circles cross, the axis the peg
    tilts about when a push lands over the hole (from the true hole: an explanation, not what the
    robot knows).

    Turned so that the camera's viewing direction points up, so left and right match the views.

    Args:
        frame: RGB image, (h, w, 3) uint8.
        track: The trial's data.
        sample: The frame's log row.
        where: Top-left corner of the inset [px].
        side: Its side [px].
        azimuth: Direction the camera looks in, about {W}'s z from +x [deg].
        half_width: Half the plate's width that the inset shows [m].
    """
    from PIL import Image, ImageDraw, ImageFont

    x0, y0 = 0, 0
    scale = 0.5 * side / half_width  # [px/m]
    a = math.radians(azimuth)
    right, up = np.array([math.sin(a), -math.cos(a)]), np.array([math.cos(a), math.sin(a)])
    middle = 0.5 * (track.position_estimate_in_world[:2] + track.position_hole_in_world[:2])
    background = np.full((side, side, 3), (235, 238, 242), dtype=np.uint8)
    found = track.belief_heat(sample.time, INSET_HEAT_CELLS)
    if found is not None:  # each pixel takes the colour of the heat-map cell under its centre
        u = (np.arange(side) + 0.5 - 0.5 * side) / scale
        xy = middle + u[None, :, None] * right - u[:, None, None] * up  # rows go down the image
        background = _heat_pixels(background, found[1], xy)
    inset = Image.fromarray(background)  # drawn apart: nothing spills out of it
    draw = ImageDraw.Draw(inset)

    def px(xy: np.ndarray) -> tuple[float, float]:
        d = np.asarray(xy)[:2] - middle
        return (x0 + 0.5 * side + scale * float(d @ right), y0 + 0.5 * side - scale * float(d @ up))

    def circle(centre: np.ndarray, radius: float, colour: tuple[int, int, int], width: int = 2) -> None:
        cx, cy = px(centre)
        r = scale * radius
        draw.ellipse((cx - r, cy - r, cx + r, cy + r), outline=colour, width=width)

    if found is not None:  # b's densest cell: a small black cross
        heat = found[1]
        densest = np.unravel_index(int(np.argmax(heat.density)), heat.density.shape)
        mx, my = px(heat.origin_xy_in_world + (np.array(densest) + 0.5) * heat.cell)
        draw.line((mx - 4, my, mx + 4, my), fill=(0, 0, 0), width=1)
        draw.line((mx, my - 4, mx, my + 4), fill=(0, 0, 0), width=1)
    circle(track.position_hole_in_world, track.scene.hole_radius, _rgb(STYLE.hole))
    circle(track.position_estimate_in_world, track.scene.hole_radius, _rgb(STYLE.estimate))
    circle(sample.position_peg_in_world, track.scene.peg_radius, (90, 90, 90), 1)
    chord = _chord(sample.position_peg_in_world, track.scene.peg_radius, track.position_hole_in_world,
                   track.scene.hole_radius)  # fmt: skip
    if chord is not None:
        draw.line((px(chord[0]), px(chord[1])), fill=(0, 0, 0), width=1)
    e_hat = track.displacement_estimate_in_world
    if e_hat is not None and sample.estimate_known:
        start = track.position_estimate_in_world[:2]
        end = start + e_hat
        draw.line((px(start), px(end)), fill=_rgb(STYLE.direction), width=3)
        ex, ey = px(end)
        draw.ellipse((ex - 4, ey - 4, ex + 4, ey + 4), fill=_rgb(STYLE.direction))
    for time, point in zip(*track.rim_pushes(), strict=True):  # the pushes so far, small
        if time < sample.time:
            cx, cy = px(point)
            draw.ellipse((cx - 2, cy - 2, cx + 2, cy + 2), outline=_rgb(STYLE.force))
    if _pushes_rim(track, sample):
        cx, cy = px(sample.point_ff_in_world)
        r = max(3.0, 0.35 * float(np.linalg.norm(sample.force_ff_in_world)))
        draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=_rgb(STYLE.force))
    bar = 0.005 * scale  # a 5 mm scale bar
    font = ImageFont.load_default(size=max(9, side // 14))
    draw.line((x0 + 8, y0 + side - 10, x0 + 8 + bar, y0 + side - 10), fill=(0, 0, 0), width=2)
    draw.text((x0 + 12 + bar, y0 + side - 10 - side // 14), "5 mm", fill=(0, 0, 0), font=font)
    draw.text((x0 + 6, y0 + 4), "top view", fill=(0, 0, 0), font=font)
    draw.rectangle((0, 0, side - 1, side - 1), outline=(0, 0, 0))
    out = frame.copy()
    x, y = where
    rows, columns = out[y : y + side, x : x + side].shape[:2]
    out[y : y + rows, x : x + columns] = np.asarray(inset)[:rows, :columns]
    return out
