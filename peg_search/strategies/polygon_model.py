"""The belief's geometry and observation models for a convex polygonal peg over a matching hole.

The round peg's models (:mod:`peg_search.strategies.belief_model`) rest on two circles crossing on
their radical line. Here the peg's footprint P (at its centre c) and the hole's footprint H (at the
hole centre h) are convex polygons (:class:`peg_search.shapes.Footprint`), and the same geometry
holds with the crossing points of their boundaries (paper Sec. IV-B, the support polygon):

- the support region is :math:`P \\setminus H` (the part of the peg's face still on the plate);
- its convex hull, the support polygon, is P cut by the chord :math:`X_1 X_2` through the two
  points where :math:`\\partial P` enters and leaves H (the part of :math:`\\partial H` inside P
  bulges into the support region, so it never reaches the hull);
- a push at a point q of :math:`\\partial P` tilts the peg iff q lies beyond that chord, that is,
  over the hole; the peg then tilts about the chord.

For the square peg in its square hole the chord is an edge-parallel line when the hole is offset
along one axis by less than half the clearance (the support region a strip), and the diagonal
that cuts off the peg's corner over the hole otherwise (the support region an L). One tilt fixes
the chord's line (two numbers): the diagonal gives both coordinates of h, the edge-parallel line
one, with the other already within half the clearance.

Everything is vectorised over the belief's hypotheses h; :class:`FootprintBelief` is the grid
over the partial-overlap region, :class:`PolygonPushObservation` and :class:`BoxMoveObservation`
the likelihoods of a push and of a Move that ended without a drop.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from peg_search.shapes import Footprint
from peg_search.strategies.belief_model import (
    GridBelief,
    TiltLine,
    no_drop_log_likelihood,
    square_offsets,
    tilt_log_likelihood,
)

__all__ = [
    "BoxMoveObservation",
    "FootprintBelief",
    "PolygonPushObservation",
    "boundary_points",
    "box_distance",
    "clipped_chord",
    "partial_overlap",
    "simplify_path",
    "support_chord",
    "tilt_probability_at",
]

#: The offset given to a hypothesis without a chord (no overlap): no push tilts it [m].
_NO_CHORD = 1.0


def _edges(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and vectors of a counter-clockwise polygon's edges, each shape (m, 2)."""
    return vertices, np.roll(vertices, -1, axis=0) - vertices


def _half_planes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals N (m, 2) and offsets e (m,) with the polygon :math:`\\{x : N x \\le e\\}`."""
    start, edge = _edges(vertices)
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return normal, np.einsum("ij,ij->i", normal, start)


def clipped_chord(
    peg_vertices: np.ndarray, hole_vertices: np.ndarray, hole_xy_in_peg: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The chord the peg tilts about, for each displacement v = h - c, for any convex polygons.

    Each edge :math:`A_i + t D_i` (:math:`t \\in [0, 1]`) of the peg's boundary is clipped against
    the hole's half-planes :math:`N_j \\cdot x \\le e_j` shifted by v (Cyrus-Beck):

    .. math::

        t\\,(N_j \\cdot D_i) \\le e_j + N_j \\cdot v - N_j \\cdot A_i, \\qquad
        t_{in} = \\max_{N_j \\cdot D_i < 0}(\\dots), \\quad t_{out} = \\min_{N_j \\cdot D_i > 0}(\\dots).

    The boundary enters H at :math:`X_1 = A_i + t_{in} D_i` on the edge whose clipped part begins
    inside it and leaves at :math:`X_2` where one ends inside it; the chord's unit normal
    :math:`\\hat n` points to the arc between them (over the hole), its offset is
    :math:`a = \\hat n \\cdot X_1` (paper Sec. IV-B: the support polygon's edge facing the push).

    Args:
        peg_vertices: P's counter-clockwise vertices about c, shape (m, 2) [m].
        hole_vertices: H's counter-clockwise vertices about h, shape (k, 2) [m].
        hole_xy_in_peg: v, shape (n, 2) [m].

    Returns:
        :math:`\\hat n`, shape (n, 2); a [m], shape (n,); the chord's length [m], shape (n,). Where
        the boundaries do not cross (no overlap, or P inside H), :math:`\\hat n = \\hat v`, a is
        1 m (nothing tilts) and the length 0.
    """
    start, edge = _edges(np.asarray(peg_vertices, float))
    normal, offset = _half_planes(np.asarray(hole_vertices, float))
    v = np.asarray(hole_xy_in_peg, float)
    den = edge @ normal.T  # (m, k)
    num = offset[None, None, :] + (v @ normal.T)[:, None, :] - (start @ normal.T)[None]  # (n, m, k)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = num / den[None]
    t_in = np.max(np.where(den[None] < 0.0, ratio, -np.inf), axis=2, initial=0.0)
    t_out = np.min(np.where(den[None] > 0.0, ratio, np.inf), axis=2, initial=1.0)
    parallel_out = np.any((den[None] == 0.0) & (num < 0.0), axis=2)
    clipped = (t_in < t_out) & ~parallel_out
    enters = clipped & (t_in > 0.0)
    leaves = clipped & (t_out < 1.0)
    found = enters.any(axis=1) & leaves.any(axis=1)
    rows = np.arange(len(v))
    i_in, i_out = np.argmax(enters, axis=1), np.argmax(leaves, axis=1)
    x1 = start[i_in] + t_in[rows, i_in, None] * edge[i_in]
    x2 = start[i_out] + t_out[rows, i_out, None] * edge[i_out]
    chord = x2 - x1
    length = np.hypot(chord[:, 0], chord[:, 1])
    n_hat = np.stack([chord[:, 1], -chord[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
    fallback = v / np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-12)[:, None]
    ok = found & (length > 1e-9)
    n_hat = np.where(ok[:, None], n_hat, fallback)
    a = np.where(ok, np.einsum("ij,ij->i", n_hat, x1), _NO_CHORD)
    return n_hat, a, np.where(ok, length, 0.0)


def _is_box(shape: Footprint) -> bool:
    return shape.shape in ("square", "rect")


def _box_chord(peg: Footprint, hole: Footprint, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`clipped_chord` in closed form for an axis-aligned rectangle over an axis-aligned hole.

    In the quadrant of v (reflected to :math:`u = |v|`), with :math:`p = u - b` the hole's near
    edges and a, b the half-sizes: when the hole spans the peg's whole height (:math:`p_y \\le
    -a_y`) the chord is the edge-parallel line :math:`x = p_x` (likewise in y); when it spans
    neither width, it runs from :math:`(p_x, a_y)` to :math:`(a_x, p_y)`:

    .. math::

        \\hat n \\propto (a_y - p_y,\\ a_x - p_x), \\qquad a = \\hat n \\cdot (p_x, a_y).
    """
    (ax, ay), (bx, by) = peg.half_size_xy, hole.half_size_xy
    sign = np.where(v >= 0.0, 1.0, -1.0)
    u = np.abs(v)
    px, py = u[:, 0] - bx, u[:, 1] - by
    spans_x, spans_y = px <= -ax, py <= -ay
    nx, ny = ay - py, ax - px
    length = np.hypot(nx, ny)
    scale = 1.0 / np.maximum(length, 1e-12)
    nx, ny, a = nx * scale, ny * scale, (nx * px + ny * ay) * scale
    nx = np.where(spans_y, 1.0, np.where(spans_x, 0.0, nx))
    ny = np.where(spans_y, 0.0, np.where(spans_x, 1.0, ny))
    a = np.where(spans_y, px, np.where(spans_x, py, a))
    length = np.where(spans_y, 2.0 * ay, np.where(spans_x, 2.0 * ax, length))
    ok = (px < ax) & (py < ay) & ~(spans_x & spans_y)
    n_hat = np.stack([nx, ny], axis=1) * sign
    fallback = v / np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-12)[:, None]
    return np.where(ok[:, None], n_hat, fallback), np.where(ok, a, _NO_CHORD), np.where(ok, length, 0.0)


def support_chord(
    peg: Footprint, hole: Footprint, hole_xy_in_peg: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The chord the peg tilts about (:func:`clipped_chord`), in closed form for two rectangles.

    Args:
        peg: P about c.
        hole: H about h.
        hole_xy_in_peg: v = h - c, shape (n, 2) [m].
    """
    v = np.asarray(hole_xy_in_peg, float)
    if _is_box(peg) and _is_box(hole):
        return _box_chord(peg, hole, v)
    return clipped_chord(peg.vertices_xy, hole.vertices_xy, v)


def partial_overlap(peg: Footprint, hole: Footprint, hole_xy_in_peg: np.ndarray) -> np.ndarray:
    """Whether P and H + v overlap with P not inside H + v: the peg pressed on the plate's edge.

    Overlap by the separating-axis test on both polygons' edge normals; containment when every
    vertex of P satisfies H's half-planes; for two aligned rectangles
    :math:`|v| < a + b` and not :math:`|v| \\le b - a` on each axis. Shape (n,) bool.
    """
    v = np.asarray(hole_xy_in_peg, float)
    if _is_box(peg) and _is_box(hole):
        a, b, u = np.array(peg.half_size_xy), np.array(hole.half_size_xy), np.abs(v)
        return np.asarray(np.all(u < a + b, axis=1) & ~np.all(u <= b - a, axis=1))
    return _polygons_partially_overlap(peg.vertices_xy, hole.vertices_xy, v)


def _polygons_partially_overlap(peg: np.ndarray, hole: np.ndarray, v: np.ndarray) -> np.ndarray:
    axes = np.concatenate([_half_planes(peg)[0], _half_planes(hole)[0]])  # (p, 2)
    peg_proj, hole_proj = peg @ axes.T, hole @ axes.T  # (m, p), (k, p)
    shift = v @ axes.T  # (n, p)
    separated = (hole_proj.min(axis=0) + shift >= peg_proj.max(axis=0)) | (
        hole_proj.max(axis=0) + shift <= peg_proj.min(axis=0)
    )
    normal, offset = _half_planes(hole)
    inside = np.all((peg @ normal.T)[None] - (v @ normal.T)[:, None, :] <= offset, axis=(1, 2))
    return np.asarray(~separated.any(axis=1) & ~inside)


def boundary_points(vertices: np.ndarray, n_points: int, first: float = 0.0) -> np.ndarray:
    """Candidate push points on a polygon's boundary: every vertex, and points evenly spaced by arc length.

    Args:
        vertices: The polygon's counter-clockwise vertices, shape (m, 2) [m].
        n_points: Evenly spaced points [-], beginning ``first`` of the perimeter past vertex 0.
        first: Fraction of the perimeter [-].

    Returns:
        Shape (m + n_points, 2) [m]: the vertices first.
    """
    start, edge = _edges(np.asarray(vertices, float))
    lengths = np.hypot(edge[:, 0], edge[:, 1])
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    s = ((first + np.arange(n_points) / max(n_points, 1)) % 1.0) * cumulative[-1]
    index = np.clip(np.searchsorted(cumulative, s, side="right") - 1, 0, len(lengths) - 1)
    t = (s - cumulative[index]) / lengths[index]
    return np.concatenate([start, start[index] + t[:, None] * edge[index]])


def tilt_probability_at(
    n_hat: np.ndarray, offset: np.ndarray, points: np.ndarray, margin: float, width: float, lapse: float
) -> np.ndarray:
    """P(o_t | v, q): the probability that a push at boundary points q tilts the peg.

    With :math:`s = q \\cdot \\hat n - a` how far q lies past the chord towards the hole, the rule
    :math:`o_t \\iff s > 0` softened as for the round peg (paper Sec. IV-B; the detection margin
    :math:`s_0`, width w and lapse rate :math:`\\lambda` of
    :func:`peg_search.strategies.belief_model.tilt_probability`):

    .. math::

        P(o_t \\mid v, q) = \\lambda + (1 - 2\\lambda)\\,\\sigma\\!\\left(\\frac{q \\cdot \\hat n(v) - a(v) - s_0}{w}\\right).

    Args:
        n_hat: The chords' normals, shape (n, 2).
        offset: Their offsets a [m], shape (n,).
        points: q relative to the peg centre, shape (k, 2) [m].
        margin: s_0 [m].
        width: w [m].
        lapse: lambda [-].

    Returns:
        Shape (n, k).
    """
    s = n_hat @ np.asarray(points, float).T - offset[:, None]
    z = np.clip((s - margin) / width, -50.0, 50.0)
    return np.asarray(lapse + (1.0 - 2.0 * lapse) / (1.0 + np.exp(-z)))


@dataclass(frozen=True)
class PolygonPushObservation:
    """A push at a boundary point q and what it gave: o_s, or o_t about the fitted ``line``.

    As :class:`peg_search.strategies.belief_model.PushObservation` with the polygons' chord
    (:func:`support_chord`) in place of the radical line (paper Sec. IV-B, eq. (6), made a
    likelihood):

    .. math::

        p(o_s \\mid v) = 1 - P(o_t \\mid v, q), \\qquad
        p(o_t \\mid v) = P(o_t \\mid v, q)\\left(
        \\exp\\!\\Big(-\\tfrac12 \\Big[\\big(\\tfrac{\\angle \\hat n(v) - \\alpha}{\\sigma_\\alpha}\\big)^2
        + \\big(\\tfrac{a(v) + \\beta - a_m}{\\sigma_a}\\big)^2\\Big]\\Big) + \\epsilon\\right).

    On the grid (``blur`` a cell), :math:`\\sigma_\\alpha^2` gains :math:`(\\text{blur} / L)^2` for
    the chord's length L (a cell moves each end of the chord by about a cell) and
    :math:`\\sigma_a^2` gains :math:`(\\text{blur}/2)^2`; w gains a cell. An unknown yaw of the hole
    (standard deviation :math:`\\sigma_\\psi`) turns the chord by about as much and moves its ends
    along it by up to :math:`\\sigma_\\psi L / 2`: :math:`\\sigma_\\alpha^2` gains
    :math:`\\sigma_\\psi^2` and :math:`\\sigma_a^2` gains :math:`(\\sigma_\\psi L / 2)^2`.

    Attributes:
        peg_centre_xy_in_world: c at the reference pose, in {W} [m], shape (2,).
        point_xy_in_peg: q, the pushed boundary point relative to c in {W}'s axes [m], shape (2,).
        line: The fitted tilt line for o_t, None for o_s.
        peg_footprint: P about c.
        hole_footprint: H about h.
        margin: s_0 [m].
        width: w [m].
        lapse: lambda [-].
        angle_floor: Floor added to the fit's angle standard deviation [rad].
        offset_floor: Floor added to the fit's offset standard deviation [m].
        offset_bias: beta [m].
        outlier: epsilon [-].
        yaw_std: :math:`\\sigma_\\psi`, the hole's unknown yaw about the peg's [rad].
    """

    peg_centre_xy_in_world: np.ndarray
    point_xy_in_peg: np.ndarray
    line: TiltLine | None
    peg_footprint: Footprint
    hole_footprint: Footprint
    margin: float
    width: float
    lapse: float
    angle_floor: float
    offset_floor: float
    offset_bias: float = 0.0
    outlier: float = 0.0
    yaw_std: float = 0.0

    @property
    def tilted(self) -> bool:
        """Whether this was o_t."""
        return self.line is not None

    @property
    def angle(self) -> float:
        """Direction of q from c about {W}'s z [rad] (as the round peg's rim angle)."""
        return math.atan2(float(self.point_xy_in_peg[1]), float(self.point_xy_in_peg[0]))

    def log_likelihood(self, hole_xy_in_world: np.ndarray, blur: float = 0.0) -> np.ndarray:
        """The log-likelihood log p(o | h) of hypotheses h, shape (n, 2) [m]; ``blur`` widens it for a grid cell [m]."""
        v = hole_xy_in_world - self.peg_centre_xy_in_world
        n_hat, a, length = support_chord(self.peg_footprint, self.hole_footprint, v)
        p_tilt = tilt_probability_at(
            n_hat, a, self.point_xy_in_peg[None], self.margin, self.width + blur, self.lapse
        )[:, 0]
        line = self.line
        if line is None:
            return np.log(np.maximum(1.0 - p_tilt, 1e-300))
        yaw = self.yaw_std
        sigma_angle = np.sqrt(
            line.angle_std**2 + self.angle_floor**2 + (blur / np.maximum(length, 1e-3)) ** 2 + yaw**2
        )
        sigma_offset = np.sqrt(
            line.offset_std**2 + self.offset_floor**2 + (0.5 * blur) ** 2 + (0.5 * yaw * length) ** 2
        )
        return tilt_log_likelihood(
            p_tilt,
            np.arctan2(n_hat[:, 1], n_hat[:, 0]),
            a,
            line,
            (sigma_angle, sigma_offset),
            self.offset_bias,
            self.outlier,
        )


def box_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The L-infinity distance of each point from a polyline [m], shape (n,).

    On a segment :math:`a + t (b - a)` the distance :math:`\\max(|u_x - t d_x|, |u_y - t d_y|)`
    (:math:`u = p - a`, :math:`d = b - a`) is convex and piecewise linear in t; its minimum lies at
    an end or where the two terms are equal, :math:`t = (u_x \\mp u_y) / (d_x \\mp d_y)`.
    """
    if len(path) == 1:
        return np.max(np.abs(points - path[0]), axis=1)
    start, seg = path[:-1], np.diff(path, axis=0)
    u = points[:, None, :] - start[None]  # (n, s, 2)
    candidates = [np.zeros(u.shape[:2]), np.ones(u.shape[:2])]
    for sign in (1.0, -1.0):
        den = seg[:, 0] - sign * seg[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (u[..., 0] - sign * u[..., 1]) / den[None]
        candidates.append(np.clip(np.nan_to_num(t, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0))
    best = np.full(len(points), np.inf)
    for t in candidates:
        gap = np.max(np.abs(u - t[..., None] * seg[None]), axis=2)
        best = np.minimum(best, gap.min(axis=1))
    return best


#: The largest distance a simplified path keeps from the measured one (:func:`simplify_path`) [m].
PATH_TOLERANCE = 5e-6


def simplify_path(path: np.ndarray, tolerance: float = PATH_TOLERANCE) -> np.ndarray:
    """The path with the points dropped that lie within ``tolerance`` [m] of the rest (Douglas-Peucker).

    Every measured point stays within ``tolerance`` of the simplified polyline, so distances to
    it change by at most that; a Move's nearly straight path of 30-100 ticks keeps a few points.
    """
    keep = np.zeros(len(path), bool)
    keep[[0, -1]] = True
    stack = [(0, len(path) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        chord = path[j] - path[i]
        rel = path[i + 1 : j] - path[i]
        length = float(np.hypot(*chord))
        if length > 0.0:
            gap = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / length
        else:
            gap = np.hypot(rel[:, 0], rel[:, 1])
        k = int(np.argmax(gap))
        if gap[k] > tolerance:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return path[keep]


@dataclass(frozen=True)
class BoxMoveObservation:
    """A Move that ended without a drop, for a rectangular peg over its rectangular hole.

    The aligned peg drops (o_i) once its centre is inside the hole's footprint eroded by the peg's
    (:math:`H \\ominus P`, a box of half-size the half-clearance on each axis); with the path's
    L-infinity distance :math:`\\delta_\\infty(h)` from a hypothesis (:func:`box_distance`), a drop
    half-size :math:`\\rho`, a width w and a miss rate :math:`\\mu` (as
    :class:`peg_search.strategies.belief_model.MoveObservation`, paper Sec. IV-B's o_i):

    .. math::

        p(\\neg o_i \\mid h) = 1 - (1 - \\mu)\\,\\sigma\\!\\left(\\frac{\\rho - \\delta_\\infty(h)}{w}\\right).

    The path is simplified first (:func:`simplify_path`, within 5 um). Hypotheses farther than :math:`\\rho + 50 w` (in L-infinity) from the path's bounding box keep
    their weight: their factor differs from 1 by less than :math:`e^{-50}`.

    Attributes:
        path_xy_in_world: The peg centre's path by forward kinematics, shape (m, 2) [m].
        drop_radius: rho [m].
        width: w [m].
        miss: mu [-].
    """

    path_xy_in_world: np.ndarray
    drop_radius: float
    width: float
    miss: float

    @functools.cached_property
    def simplified(self) -> np.ndarray:
        """The path within :data:`PATH_TOLERANCE` (:func:`simplify_path`), shape (m', 2) [m]."""
        return simplify_path(np.asarray(self.path_xy_in_world, float))

    def log_likelihood(self, hole_xy_in_world: np.ndarray, blur: float = 0.0) -> np.ndarray:
        """The log-likelihood log p(no drop | h) of hypotheses h, shape (n, 2) [m]; ``blur`` widens it [m]."""
        width = self.width + blur
        reach = self.drop_radius + 50.0 * width
        low = self.path_xy_in_world.min(axis=0) - reach
        high = self.path_xy_in_world.max(axis=0) + reach
        near = np.all((hole_xy_in_world > low) & (hole_xy_in_world < high), axis=1)
        result = np.zeros(len(hole_xy_in_world))
        distance = box_distance(hole_xy_in_world[near], self.simplified)
        result[near] = no_drop_log_likelihood(distance, self.drop_radius, width, self.miss)
        return result


@dataclass
class FootprintBelief(GridBelief):
    """b(h) on a grid over the partial-overlap region of a polygonal peg and its hole.

    :math:`b_0` is uniform on :math:`\\{h : P(c_0) \\cap H(h) \\ne \\emptyset,\\ P(c_0) \\not\\subseteq
    H(h)\\}` (:func:`partial_overlap`; the paper's uniform :math:`b_0`, Sec. IV, on every
    displacement that leaves the peg pressed on the plate's edge); the grid covers the region's
    bounding box. ``inner_radius`` and ``outer_radius`` are unused here (0 and the box's half-size);
    the updates, the mode and its refinement are :class:`GridBelief`'s. The mass near a point is
    taken in a square (L-infinity) of the given half-size, the drop region of an aligned peg.

    Attributes:
        peg_footprint: P (about c).
        hole_footprint: H (about h).
    """

    peg_footprint: Footprint = field(kw_only=True)
    hole_footprint: Footprint = field(kw_only=True)

    @classmethod
    def over(
        cls, centre_xy_in_world: np.ndarray, peg: Footprint, hole: Footprint, step: float, refine_step: float
    ) -> FootprintBelief:
        """The uniform b_0 of a peg ``peg`` at c_0 over a hole ``hole``."""
        extent = max(p + h for p, h in zip(peg.half_size_xy, hole.half_size_xy, strict=True))
        return cls(centre_xy_in_world, 0.0, extent, step, refine_step, peg_footprint=peg, hole_footprint=hole)

    def __post_init__(self) -> None:
        axes = []
        for p, h in zip(self.peg_footprint.half_size_xy, self.hole_footprint.half_size_xy, strict=True):
            n = math.ceil((p + h) / self.step)
            axes.append(np.arange(-n, n + 1) * self.step)
        x, y = np.meshgrid(*axes, indexing="ij")
        rel = np.stack([x.ravel(), y.ravel()], axis=1)
        keep = self._inside(rel)
        self.points_xy_in_world = self.centre_xy_in_world + rel[keep]
        self.log_weight = np.zeros(int(keep.sum()))

    def _inside(self, rel: np.ndarray) -> np.ndarray:
        return partial_overlap(self.peg_footprint, self.hole_footprint, rel)

    def log_posterior(self, hole_xy_in_world: np.ndarray) -> np.ndarray:
        """The log-posterior log b(h) up to a constant at any points (no blur), shape (n,); -inf off the region."""
        total = np.where(self._inside(hole_xy_in_world - self.centre_xy_in_world), 0.0, -np.inf)
        for observation in self.observations:
            total = total + observation.log_likelihood(hole_xy_in_world)
        return total

    def mass_within(self, point_xy_in_world: np.ndarray, radius: float, window: float = 0.001) -> float:
        """The mass of b in the square of half-size ``radius`` [m] about a point [-], resolved on a fine grid.

        As :meth:`GridBelief.mass_within` with squares for disks.
        """
        near = np.max(np.abs(self.points_xy_in_world - point_xy_in_world), axis=1) <= window
        local = float(self.weights()[near].sum())
        rel = square_offsets(window, max(self.refine_step, radius / 8.0))
        log_p = self.log_posterior(point_xy_in_world + rel)
        if not np.isfinite(log_p).any():
            return 0.0
        p = np.exp(log_p - log_p.max())
        inside = np.max(np.abs(rel), axis=1) <= radius
        return local * float(p[inside].sum() / p.sum())

    def drop_target(self, radius: float, window: float = 0.0012) -> np.ndarray:
        """The point whose drop square holds the most of b: where a Move should stop [m], shape (2,).

        A tilt about a chord parallel to an edge fixes one coordinate only; the other is spread
        over the half-clearance band, so b's mode may lie anywhere on it, at its end too. The
        target maximises

        .. math::

            P(o_i \\mid x) = \\int b(h)\\,[\\,|h - x|_\\infty \\le \\rho\\,]\\,dh

        on a fine grid (spacing :math:`\\rho / 8`) within ``window`` of the mode, from the
        unblurred posterior; among the targets within :math:`10^{-6}` of the best, the nearest the
        mode.

        Args:
            radius: rho, the drop square's half-size [m].
            window: Half-size of the square searched about the mode [m].
        """
        best = self.mode()
        if not self.observations:
            return best
        step = max(self.refine_step, radius / 8.0)
        n = math.ceil(window / step)  # square_offsets' points per side: 2 n + 1
        rel = square_offsets(window, step)
        log_p = self.log_posterior(best + rel)
        if not np.isfinite(log_p).any():
            return best
        p = np.exp(log_p - log_p.max()).reshape(2 * n + 1, 2 * n + 1)
        k = int(radius / step)
        cumulative = np.pad(np.cumsum(np.cumsum(p, axis=0), axis=1), ((1, 0), (1, 0)))
        low = np.clip(np.arange(2 * n + 1) - k, 0, 2 * n + 1)
        high = np.clip(np.arange(2 * n + 1) + k + 1, 0, 2 * n + 1)
        box = (
            cumulative[high][:, high]
            - cumulative[low][:, high]
            - cumulative[high][:, low]
            + cumulative[low][:, low]
        ).ravel()
        near_best = np.flatnonzero(box >= (1.0 - 1e-6) * box.max())
        return best + rel[near_best[int(np.argmin(np.hypot(rel[near_best, 0], rel[near_best, 1])))]]

    def push_tilt_probabilities(
        self,
        peg_centre_xy_in_world: np.ndarray,
        points_xy_in_peg: np.ndarray,
        margin: float,
        width: float,
        lapse: float,
        min_weight: float = 1e-3,
        max_points: int = 3000,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """P(o_t | h, q) at the plausible hypotheses, for candidate push points q.

        The hypotheses above ``min_weight`` times the largest, every n-th so that at most
        ``max_points`` enter (as :meth:`GridBelief.tilt_probabilities`).

        Returns:
            Their weights (normalised), shape (n,); the probabilities, shape (n, k); the chords'
            normals and offsets stacked, shape (n, 3) (:math:`\\hat n_x, \\hat n_y, a`).
        """
        w = self.weights()
        index = np.flatnonzero(w > min_weight * w.max())
        index = index[:: max(1, math.ceil(len(index) / max_points))]
        v = self.points_xy_in_world[index] - peg_centre_xy_in_world
        n_hat, a, _ = support_chord(self.peg_footprint, self.hole_footprint, v)
        p = tilt_probability_at(n_hat, a, points_xy_in_peg, margin, width + self.step, lapse)
        return w[index] / w[index].sum(), p, np.column_stack([n_hat, a])
