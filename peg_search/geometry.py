"""Pure geometry of the peg and the hole: the prism mesh, the ring of wall boxes, and the plate.

These functions are the single description of the scene's contact geometry. ``models/scene.xml``
and ``models/iiwa14.xml`` hold their output for the default :class:`~peg_search.config.SceneConfig`
(``python -m peg_search.model --write`` regenerates it), and :mod:`peg_search.model` applies them
through MjSpec for any other configuration. A test holds the files and the functions together.

Frames: the peg mesh is in the peg body frame (the flange, z along the tool axis, the end face at
z = peg_length); the boxes are in the hole frame {H} (the centre of the hole's top, z up).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from peg_search.config import SceneConfig

__all__ = ["Box", "peg_inertia", "peg_vertices", "plate_boxes"]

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

    The ``peg_sides`` vertices of each cap lie on a circle of radius ``peg_radius``; the caps are at
    z = 0 (flange) and z = ``peg_length`` (end face, the origin of {P}).

    Returns:
        Array of shape (2 * peg_sides, 3) [m].
    """
    angles = 2.0 * math.pi * np.arange(config.peg_sides) / config.peg_sides
    ring = np.column_stack([np.cos(angles), np.sin(angles)]) * config.peg_radius
    caps = [np.column_stack([ring, np.full(config.peg_sides, z)]) for z in (0.0, config.peg_length)]
    return np.round(np.vstack(caps), 9)


def peg_inertia(config: SceneConfig) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Centre of mass [m] and principal inertia [kg m^2] of a solid cylinder peg in its body frame."""
    m, r, length = config.peg_mass, config.peg_radius, config.peg_length
    i_xx = m * (3.0 * r * r + length * length) / 12.0
    return (0.0, 0.0, 0.5 * length), (i_xx, i_xx, 0.5 * m * r * r)


def plate_boxes(config: SceneConfig) -> list[Box]:
    """The boxes that make the plate with a chamferless blind hole, in {H}.

    ``n_segments`` wall boxes of radial width ``ring_width`` have their inner faces at the hole
    radius, so the hole is a regular polygon whose inscribed circle is the hole radius. Each box is
    wide enough at its outer face to close the gap to its neighbours; the overlap lies inside the
    neighbour. A bottom box closes the hole at ``hole_depth``, and four boxes make a square plate
    around the ring.

    Returns:
        Boxes named ``ring_000`` ..., ``hole_bottom``, ``plate_0`` ... ``plate_3``.
    """
    radius = config.hole_radius
    outer = radius + config.ring_width
    half_depth = 0.5 * config.hole_depth
    half_tangential = outer * math.tan(math.pi / config.n_segments)
    boxes = []
    for i in range(config.n_segments):
        a = 2.0 * math.pi * i / config.n_segments
        centre = radius + 0.5 * config.ring_width
        boxes.append(
            Box(
                f"ring_{i:03d}",
                (centre * math.cos(a), centre * math.sin(a), -half_depth),
                (math.cos(0.5 * a), 0.0, 0.0, math.sin(0.5 * a)),
                (0.5 * config.ring_width, half_tangential, half_depth),
            )
        )
    identity = (1.0, 0.0, 0.0, 0.0)
    boxes.append(
        Box(
            "hole_bottom",
            (0.0, 0.0, -config.hole_depth - 0.5 * BOTTOM_THICKNESS),
            identity,
            (outer, outer, 0.5 * BOTTOM_THICKNESS),
        )
    )
    inner = outer * math.cos(math.pi / config.n_segments)  # the ring's outer inscribed radius
    strip = 0.5 * (PLATE_HALF_SIDE - inner)
    mid = 0.5 * (PLATE_HALF_SIDE + inner)
    for k, (x, y, sx, sy) in enumerate(
        (
            (mid, 0.0, strip, PLATE_HALF_SIDE),
            (-mid, 0.0, strip, PLATE_HALF_SIDE),
            (0.0, mid, inner, strip),
            (0.0, -mid, inner, strip),
        )
    ):
        boxes.append(Box(f"plate_{k}", (x, y, -half_depth), identity, (sx, sy, half_depth)))
    return [
        Box(b.name, _round(b.pos), _round(b.quat), _round(b.size))  # type: ignore[arg-type]
        for b in boxes
    ]


def _round(values: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(round(v, 9) + 0.0 for v in values)
