"""Pure geometry of the peg and the hole: the prism mesh, the ring of wall boxes, and the plate.

These functions are the single description of the scene's contact geometry. ``models/scene.xml``
and ``models/iiwa14.xml`` hold their output for the default :class:`~peg_search.sim.config.SceneConfig`
(``python -m peg_search.sim.model --write`` regenerates it), and :mod:`peg_search.sim.model` applies them
through MjSpec for any other configuration. A test holds the files and the functions together.

Frames: the peg mesh is in the peg body frame (the flange, z along the tool axis, the end face at
z = peg_length); the boxes are in the hole frame {H} (the centre of the hole's top, z up).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from peg_search.frames import PEG_DOWN_ROTATION
from peg_search.sim.config import SceneConfig

__all__ = ["Box", "peg_inertia", "peg_vertices", "plate_boxes", "plate_visual_mesh"]

#: Half-size of the square plate around the hole [m].
PLATE_HALF_SIDE = 0.12
#: Thickness of the blind bottom of the hole [m].
BOTTOM_THICKNESS = 0.005


class Box(NamedTuple):
    """A box geom in the hole frame {H}.

    Attributes:
        name: Geom name.
        pos: Centre in {H} [m].
        quat: Orientation in {H}, (w, x, y, z).
        size: Half sizes along its own axes [m].
    """

    name: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    size: tuple[float, float, float]


def peg_vertices(config: SceneConfig) -> np.ndarray:
    """Vertices of the peg's convex prism in the peg body frame.

    The round peg's ``peg_sides`` vertices of each cap lie on a circle of radius ``peg_radius``;
    a square or rectangular peg's four are its footprint's corners. The caps are at z = 0 (flange)
    and z = ``peg_length`` (end face, the origin of {P}). The footprint is given in {W} with the
    peg held pointing down (:data:`~peg_search.frames.PEG_DOWN_ROTATION`, the body's rotation in
    {W}), so a corner's body coordinates are

    .. math:: p_{body} = R_{down}^T \\, (x_W, y_W, 0)^T + (0, 0, z)^T

    which keeps a rectangle's width W along {W} x when the peg points down.

    Returns:
        Array of shape (2 * n, 3) [m], n the footprint's vertices.
    """
    if config.peg_shape == "round":
        angles = 2.0 * math.pi * np.arange(config.peg_sides) / config.peg_sides
        ring = np.column_stack([np.cos(angles), np.sin(angles)]) * config.peg_radius
    else:
        corners = config.peg_footprint().vertices_xy
        flat = np.column_stack([corners, np.zeros(len(corners))])
        ring = (flat @ PEG_DOWN_ROTATION)[:, :2]  # row-wise R^T p
    caps = [np.column_stack([ring, np.full(len(ring), z)]) for z in (0.0, config.peg_length)]
    return np.round(np.vstack(caps), 9)


def peg_inertia(config: SceneConfig) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Centre of mass [m] and principal inertia [kg m^2] of the solid peg in its body frame.

    A cylinder for the round peg; for a box of widths a, b (body x, y) and length l,
    :math:`I_{xx} = m (b^2 + l^2) / 12`, :math:`I_{yy} = m (a^2 + l^2) / 12`,
    :math:`I_{zz} = m (a^2 + b^2) / 12`.
    """
    m, r, length = config.peg_mass, config.peg_radius, config.peg_length
    if config.peg_shape != "round":
        corners = peg_vertices(config)
        a, b = (float(np.ptp(corners[:, k])) for k in (0, 1))
        return (0.0, 0.0, 0.5 * length), (
            m * (b * b + length * length) / 12.0,
            m * (a * a + length * length) / 12.0,
            m * (a * a + b * b) / 12.0,
        )
    i_xx = m * (3.0 * r * r + length * length) / 12.0
    return (0.0, 0.0, 0.5 * length), (i_xx, i_xx, 0.5 * m * r * r)


def plate_boxes(config: SceneConfig) -> list[Box]:
    """The boxes that make the plate with a chamferless blind hole, in {H}.

    Round hole: ``n_segments`` wall boxes of radial width ``ring_width`` have their inner faces at
    the hole radius, so the hole is a regular polygon whose inscribed circle is the hole radius.
    Each box is wide enough at its outer face to close the gap to its neighbours; the overlap lies
    inside the neighbour. Square or rectangular hole (half widths :math:`h_x, h_y` of
    :meth:`~peg_search.sim.config.SceneConfig.hole_footprint`): one wall box of width
    ``ring_width`` along each edge, inner faces on the edges; the two along x run the full outer
    length, the two along y fit between them. Either way a bottom box closes the hole at
    ``hole_depth``, and four boxes make a square plate around the walls.

    Returns:
        Boxes named ``ring_000`` ... (round) or ``wall_0`` ... ``wall_3`` (+x, -x, +y, -y edges),
        then ``hole_bottom``, ``plate_0`` ... ``plate_3``.
    """
    half_depth = 0.5 * config.hole_depth
    identity = (1.0, 0.0, 0.0, 0.0)
    w = config.ring_width
    boxes = []
    if config.peg_shape == "round":
        radius = config.hole_radius
        outer = radius + w
        half_tangential = outer * math.tan(math.pi / config.n_segments)
        for i in range(config.n_segments):
            a = 2.0 * math.pi * i / config.n_segments
            centre = radius + 0.5 * w
            boxes.append(
                Box(
                    f"ring_{i:03d}",
                    (centre * math.cos(a), centre * math.sin(a), -half_depth),
                    (math.cos(0.5 * a), 0.0, 0.0, math.sin(0.5 * a)),
                    (0.5 * w, half_tangential, half_depth),
                )
            )
        bottom_xy = (outer, outer)
        inner = outer * math.cos(math.pi / config.n_segments)  # the ring's outer inscribed radius
        around = (inner, inner)
    else:
        hx, hy = config.hole_footprint().half_size_xy
        ox, oy = hx + w, hy + w
        for k, (pos, size) in enumerate(
            (
                ((hx + 0.5 * w, 0.0), (0.5 * w, oy)),
                ((-hx - 0.5 * w, 0.0), (0.5 * w, oy)),
                ((0.0, hy + 0.5 * w), (hx, 0.5 * w)),
                ((0.0, -hy - 0.5 * w), (hx, 0.5 * w)),
            )
        ):
            boxes.append(Box(f"wall_{k}", (*pos, -half_depth), identity, (*size, half_depth)))
        bottom_xy = around = (ox, oy)
    boxes.append(
        Box(
            "hole_bottom",
            (0.0, 0.0, -config.hole_depth - 0.5 * BOTTOM_THICKNESS),
            identity,
            (*bottom_xy, 0.5 * BOTTOM_THICKNESS),
        )
    )
    ix, iy = around
    strip_x, strip_y = 0.5 * (PLATE_HALF_SIDE - ix), 0.5 * (PLATE_HALF_SIDE - iy)
    mid_x, mid_y = 0.5 * (PLATE_HALF_SIDE + ix), 0.5 * (PLATE_HALF_SIDE + iy)
    for k, (x, y, sx, sy) in enumerate(
        (
            (mid_x, 0.0, strip_x, PLATE_HALF_SIDE),
            (-mid_x, 0.0, strip_x, PLATE_HALF_SIDE),
            (0.0, mid_y, ix, strip_y),
            (0.0, -mid_y, ix, strip_y),
        )
    ):
        boxes.append(Box(f"plate_{k}", (x, y, -half_depth), identity, (sx, sy, half_depth)))
    return [
        Box(b.name, _round(b.pos), _round(b.quat), _round(b.size))  # type: ignore[arg-type]
        for b in boxes
    ]


def _round(values: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(round(v, 9) + 0.0 for v in values)


def plate_visual_mesh(config: SceneConfig, n: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """A render-only mesh of the plate with its hole, in {H}: vertices [m] and triangles.

    The collision boxes overlap and leave the square's corners open; they are hidden (group 3)
    and this watertight, non-convex mesh (rendered as is, never collided) is what one sees. A
    round hole is the circle of the hole radius, inside the boxes' polygon, so it never hides the
    peg; a square or rectangular hole is its footprint exactly (its corners among the points).

    Args:
        config: The geometry.
        n: Points on the hole's circle (a multiple of 8 puts points on the square's corners); a
            rectangle's four corners are added to them.

    Returns:
        (vertices of shape (k, 3), faces of shape (m, 3), counter-clockwise seen from outside).
    """
    depth, half = config.hole_depth, PLATE_HALF_SIDE
    bottom = -depth - BOTTOM_THICKNESS
    angles = 2.0 * math.pi * np.arange(n) / n
    if config.peg_shape != "round":  # the rectangle's corners join the rays: its edges are the hole's
        hx, hy = config.hole_footprint().half_size_xy
        corners = np.arctan2([hy, hy, -hy, -hy], [hx, -hx, -hx, hx]) % (2.0 * math.pi)
        angles = np.unique(np.round(np.concatenate([angles, corners]), 12))
        n = len(angles)
    cos, sin = np.cos(angles), np.sin(angles)
    radius = _hole_edge(config, cos, sin)
    reach = half / np.maximum(np.abs(cos), np.abs(sin))  # where each ray leaves the square
    rings = [
        np.column_stack([radius * cos, radius * sin, np.zeros(n)]),  # 0: hole edge, top
        np.column_stack([reach * cos, reach * sin, np.zeros(n)]),  # 1: plate edge, top
        np.column_stack([radius * cos, radius * sin, np.full(n, -depth)]),  # 2: hole edge, bottom
        np.column_stack([reach * cos, reach * sin, np.full(n, bottom)]),  # 3: plate edge, bottom
    ]
    vertices = np.vstack([*rings, [[0.0, 0.0, -depth], [0.0, 0.0, bottom]]])
    hole_centre, plate_centre = 4 * n, 4 * n + 1
    faces: list[tuple[int, int, int]] = []

    def add(a: int, b: int, c: int, outward: np.ndarray) -> None:
        normal = np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a])
        faces.append((a, b, c) if normal @ outward >= 0.0 else (a, c, b))

    up, down = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    for i in range(n):
        j = (i + 1) % n
        radial = np.array([cos[i] + cos[j], sin[i] + sin[j], 0.0])
        edge, plate, floor, base = (k * n for k in range(4))
        add(edge + i, plate + i, plate + j, up)  # top
        add(edge + i, plate + j, edge + j, up)
        add(edge + i, edge + j, floor + j, -radial)  # hole wall, facing the axis
        add(edge + i, floor + j, floor + i, -radial)
        add(hole_centre, floor + i, floor + j, up)  # hole bottom
        add(plate + i, plate + j, base + j, radial)  # outer side
        add(plate + i, base + j, base + i, radial)
        add(plate_centre, base + i, base + j, down)  # underside
    return np.round(vertices, 9), np.array(faces, dtype=int)


def _hole_edge(config: SceneConfig, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """Distance from {H}'s axis to the hole's edge along each ray (cos, sin) [m]."""
    if config.peg_shape == "round":
        return np.full(len(cos), config.hole_radius)
    hx, hy = config.hole_footprint().half_size_xy
    with np.errstate(divide="ignore"):
        return np.minimum(hx / np.abs(cos), hy / np.abs(sin))
