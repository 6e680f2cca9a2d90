"""The belief over the hole's position and the observation models of ``--method belief``.

The state is the hole centre h in {W}'s horizontal plane; the displacement the paper writes v
(hole centre relative to the peg centre c) is :math:`v = h - c` for the peg's centre at each
observation, so one belief serves every position the peg visits. The belief is a grid of
hypotheses on the partial-overlap annulus around the search start (the paper's uniform
:math:`b_0`, Sec. IV, eq. (4)), weighted by the product of the observations' likelihoods
(:class:`GridBelief`). Each observation model is a frozen dataclass with a vectorised
``log_likelihood(hole_xy_in_world)``: a push (:class:`PushObservation`: o_s or o_t, paper
Sec. IV-B) and a Move that ended without a drop (:class:`MoveObservation`, the absence of o_i).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin

from peg_search.errors import PegSearchError

__all__ = [
    "GridBelief",
    "MoveObservation",
    "PushObservation",
    "TiltLine",
    "chord_offset",
    "fit_tilt_line",
    "no_drop_log_likelihood",
    "square_offsets",
    "tilt_log_likelihood",
    "tilt_probability",
]

#: The floor of a hypothesis's log-weight: exp(-700) is about 1e-304, near the smallest normal
#: double, so that the weights stay finite; far below ``ObservationTuning.rule_out`` (-20) [-].
_LOG_FLOOR = -700.0


def square_offsets(half_width: float, step: float) -> np.ndarray:
    """Offsets of a square grid of spacing ``step`` covering ``[-half_width, half_width]^2`` [m].

    The grid has :math:`2 \\lceil \text{half\\_width} / \text{step} \rceil + 1` points a side, row
    by row (x outer), shape (m, 2).
    """
    n = math.ceil(half_width / step)
    axis = np.arange(-n, n + 1) * step
    x, y = np.meshgrid(axis, axis, indexing="ij")
    return np.stack([x.ravel(), y.ravel()], axis=1)


def no_drop_log_likelihood(distance: np.ndarray, drop_radius: float, width: float, miss: float) -> np.ndarray:
    """Log p(not o_i | h) for a path at ``distance`` [m] from each hypothesis (the models' shared step).

    .. math:: \\log\\Big(1 - (1 - \\mu)\\,\\sigma\big((\rho - \\delta) / w\big)\\Big)
    """
    z = np.clip((drop_radius - distance) / width, -50, 50)
    return np.log(1.0 - (1.0 - miss) / (1.0 + np.exp(-z)))


def chord_offset(distance: np.ndarray, peg_radius: float, hole_radius: float) -> np.ndarray:
    """Signed distance from the peg centre to the chord where peg and hole circles cross [m].

    The radical line of the peg circle (radius r, centre c) and the hole circle (radius R, centre
    c + v), at distance a from c along :math:`\\hat v` (paper Sec. IV-B, Fig. 5: the intersection
    line):

    .. math::

        a(d) = \\frac{d^2 + r^2 - R^2}{2 d}, \\qquad d = |v|.

    Args:
        distance: d, the centre distance [m] (positive), any shape.
        peg_radius: r [m].
        hole_radius: R [m].
    """
    d = np.maximum(np.asarray(distance, float), 1e-9)
    return (d * d + peg_radius**2 - hole_radius**2) / (2.0 * d)


def tilt_probability(
    hole_xy_in_peg: np.ndarray,
    angle: float,
    peg_radius: float,
    hole_radius: float,
    margin: float,
    width: float,
    lapse: float,
) -> np.ndarray:
    """P(o_t | v, a_f(phi)): the probability that a push at rim angle phi tilts the peg.

    The support region is the peg face minus the hole disk; its convex hull (the paper's support
    polygon, Sec. IV-B) is the peg disk on the plate's side of the chord. A rim point lies outside
    it exactly when it lies over the hole. With s the signed distance of the pushed rim point past
    the chord towards the hole, the deterministic rule :math:`o_t \\iff s > 0` is softened by a
    detection margin :math:`s_0`, a width w and a lapse rate :math:`\\lambda`:

    .. math::

        s = r \\cos(\\phi - \\angle v) - a(|v|), \\qquad
        P(o_t \\mid v, \\phi) = \\lambda + (1 - 2\\lambda)\\,\\sigma\\!\\left(\\frac{s - s_0}{w}\\right).

    Args:
        hole_xy_in_peg: v, the hole centre relative to the peg centre, shape (n, 2) [m].
        angle: phi, the pushed rim point's direction about {W}'s z from +x [rad].
        peg_radius: r [m].
        hole_radius: R [m].
        margin: s_0 [m].
        width: w [m].
        lapse: lambda [-].

    Returns:
        The probabilities, shape (n,).
    """
    d = np.hypot(hole_xy_in_peg[:, 0], hole_xy_in_peg[:, 1])
    along = hole_xy_in_peg @ np.array([math.cos(angle), math.sin(angle)])
    s = peg_radius * along / np.maximum(d, 1e-9) - chord_offset(d, peg_radius, hole_radius)
    z = np.clip((s - margin) / width, -50.0, 50.0)
    return lapse + (1.0 - 2.0 * lapse) / (1.0 + np.exp(-z))


class TiltLine:
    """The fitted observation o_t = (k_hat, p) as a line in the plate's plane, with its uncertainty.

    The line is :math:`\\{x : (x - c) \\cdot \\hat n = a\\}` for the peg centre c at the reference
    pose; :math:`\\hat n` is its unit normal on the side that went down (the hole's side, paper
    Sec. IV-B: a peg tilts towards the hole).

    Attributes:
        normal_angle: Direction of n_hat about {W}'s z from +x [rad].
        offset: a, signed distance of the line from the peg centre along n_hat [m].
        angle_std: Standard deviation of ``normal_angle`` from the fit [rad].
        offset_std: Standard deviation of ``offset`` from the fit [m].
        tilt: Largest tilt of the peg in the fit [rad].
        n_poses: Number of poses in the fit [-].
    """

    __slots__ = ("angle_std", "n_poses", "normal_angle", "offset", "offset_std", "tilt")

    def __init__(
        self,
        normal_angle: float,
        offset: float,
        angle_std: float,
        offset_std: float,
        tilt: float,
        n_poses: int,
    ) -> None:
        self.normal_angle = normal_angle
        self.offset = offset
        self.angle_std = angle_std
        self.offset_std = offset_std
        self.tilt = tilt
        self.n_poses = n_poses

    def displacement(self, peg_radius: float, hole_radius: float) -> np.ndarray:
        """The v whose chord is this line: :math:`d = a + \\sqrt{a^2 + R^2 - r^2}` along n_hat [m]."""
        a = min(self.offset, peg_radius)
        d = a + math.sqrt(max(a * a + hole_radius**2 - peg_radius**2, 0.0))
        return d * np.array([math.cos(self.normal_angle), math.sin(self.normal_angle)])


def fit_tilt_line(
    peg_centre_xy_in_world: np.ndarray,
    position_reference: np.ndarray,
    rotation_reference: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
    position_noise: float = 0.0,
) -> TiltLine:
    """Fit the line the peg tilted about from its poses, with the fit's uncertainty.

    As in :func:`peg_search.strategies.tilt.fit_tilt_axis` (paper Sec. IV-B, o_t): each pose is a
    rotation :math:`\\Delta R_i = R_i R_0^T` about a line through c,

    .. math::

        (I - \\Delta R_i)\\, c = p_i - \\Delta R_i p_0, \\qquad
        \\Sigma_c = \\hat\\sigma^2 (A^T A)^{+}, \\quad \\hat\\sigma^2 = \\frac{|A c - b|^2}{3n - 2},

    stacked into :math:`A c = b`. The offset's standard deviation is
    :math:`\\sqrt{\\hat n^T \\Sigma_c \\hat n + (\\sigma_p / \\theta_{max})^2}` (the second term for the
    noise :math:`\\sigma_p` of the one reading :math:`p_0`), the normal angle's the spread of the
    per-pose axes over :math:`\\sqrt n`. :math:`\\hat n` comes from the rotation's sense: the side
    that went down.

    Args:
        peg_centre_xy_in_world: c, the peg centre the line's offset is measured from [m], shape (2,).
        position_reference: p_0, {P}'s origin at a pose of the rotation (before the tilt, or its
            first tilted pose, which makes the fit blind to a reference taken while the arm still
            moved), in {W} [m], shape (3,).
        rotation_reference: R_0, {P}'s rotation at that pose, shape (3, 3).
        positions: p_i [m], shape (n, 3).
        rotations: R_i, shape (n, 3, 3).
        position_noise: Standard deviation of one reading of {P}'s position [m]: p_0's error
            moves c by about that over the largest rotation, which the offset's deviation adds.

    Raises:
        PegSearchError: Fewer than two poses.
    """
    n = len(positions)
    if n < 2:
        raise PegSearchError(f"{n} tilted poses are too few to fit a tilt line to")
    deltas = rotations @ rotation_reference.T
    axes = np.array([pin.log3(delta) for delta in deltas])
    angles = np.linalg.norm(axes, axis=1)
    horizontal = axes[:, :2]
    k = horizontal.sum(axis=0)
    k /= np.linalg.norm(k)
    a_matrix = (np.eye(3)[None] - deltas).reshape(-1, 3)
    b = (positions - deltas @ position_reference).reshape(-1)
    ata = a_matrix.T @ a_matrix
    ata_pinv = np.linalg.pinv(ata, rcond=1e-9)
    point = ata_pinv @ (a_matrix.T @ b)
    residual = a_matrix @ point - b
    variance = float(residual @ residual) / max(3 * n - 2, 1)
    # The side that went down is the hole's: (omega x r)_z < 0 along n_hat = (k_y, -k_x), from
    # the rotation alone (a noisy fitted point could put the pushed rim point on either side).
    normal = np.array([k[1], -k[0]])
    centre = peg_centre_xy_in_world
    offset = float((point[:2] - centre) @ normal)
    normal3 = np.array([normal[0], normal[1], 0.0])
    offset_std = math.sqrt(
        max(float(normal3 @ (variance * ata_pinv) @ normal3), 0.0)
        + (position_noise / max(float(angles.max()), 1e-6)) ** 2
    )
    unit = horizontal / np.maximum(np.linalg.norm(horizontal, axis=1, keepdims=True), 1e-12)
    spread = np.arctan2(unit[:, 0] * k[1] - unit[:, 1] * k[0], unit @ k)
    angle_std = float(np.sqrt(np.mean(spread**2)) / math.sqrt(n))
    return TiltLine(math.atan2(normal[1], normal[0]), offset, angle_std, offset_std, float(angles.max()), n)


def tilt_log_likelihood(
    p_tilt: np.ndarray,
    normal_angle: np.ndarray,
    offset: np.ndarray,
    line: TiltLine,
    sigmas: tuple[np.ndarray | float, np.ndarray | float],
    offset_bias: float,
    outlier: float,
) -> np.ndarray:
    """The log-likelihood log p(o_t | h) from the tilt probability and the line each hypothesis predicts.

    .. math::

        \\log p(o_t \\mid h) = \\log P(o_t \\mid h) + \\log\\!\\Big(\\exp\\!\\Big(-\\tfrac12 \\Big[
        \\big(\\tfrac{\\angle \\hat n(h) - \\alpha}{\\sigma_\\alpha}\\big)^2
        + \\big(\\tfrac{a(h) + \\beta - a_m}{\\sigma_a}\\big)^2\\Big]\\Big) + \\epsilon\\Big)

    (paper Sec. IV-B, eq. (6), made a likelihood; the angle difference wrapped to (-pi, pi]).

    Args:
        p_tilt: P(o_t | h), shape (n,).
        normal_angle: The predicted line's normal direction [rad], shape (n,).
        offset: The predicted line's offset a(h) from the peg centre [m], shape (n,).
        line: The fitted line (alpha, a_m).
        sigmas: (sigma_alpha [rad], sigma_a [m]), scalars or shape (n,).
        offset_bias: beta [m].
        outlier: epsilon [-].
    """
    angle_error = np.angle(np.exp(1j * (normal_angle - line.normal_angle)))
    offset_error = offset + offset_bias - line.offset
    chi2 = (angle_error / sigmas[0]) ** 2 + (offset_error / sigmas[1]) ** 2
    return np.log(np.maximum(p_tilt, 1e-300)) + np.log(np.exp(-0.5 * chi2) + outlier + 1e-300)


@dataclass(frozen=True)
class PushObservation:
    """One rim push a_f(phi) and what it gave: o_s (no tilt) or o_t (a tilt about ``line``).

    .. math::

        p(o_s \\mid v) = 1 - P(o_t \\mid v, \\phi), \\qquad
        p(o_t \\mid v) = P(o_t \\mid v, \\phi)\\,
        \\exp\\!\\Big(-\\tfrac12 \\Big[\\big(\\tfrac{\\angle v - \\alpha}{\\sigma_\\alpha}\\big)^2
        + \\big(\\tfrac{a(|v|) + \\beta - a_m}{\\sigma_a}\\big)^2\\Big]\\Big)

    with the measured normal angle alpha and offset a_m, a model bias beta, and standard
    deviations :math:`\\sigma^2 = \\sigma_{fit}^2 + \\sigma_{floor}^2` (the paper's deterministic
    o_t, Sec. IV-B, eq. (6), made a likelihood). A tilt that may be no tilt into the hole (a small
    rotation about a poorly fitted line) is weighed as either, with the weight :math:`w` of o_s:

    .. math::

        p(o \\mid v) = w\\, p(o_s \\mid v) + (1 - w)\\, p(o_t \\mid v).

    Attributes:
        peg_centre_xy_in_world: c, the peg centre at the reference pose, in {W} [m], shape (2,).
        angle: phi, the pushed rim point's direction [rad].
        line: The fitted tilt line for o_t, None for o_s.
        peg_radius: r [m].
        hole_radius: R [m].
        margin: s_0 of :func:`tilt_probability` [m].
        width: w of :func:`tilt_probability` [m].
        lapse: lambda of :func:`tilt_probability` [-].
        angle_floor: The floor added to the fit's angle standard deviation [rad].
        offset_floor: The floor added to the fit's offset standard deviation [m].
        offset_bias: beta, the measured chord's offset minus the model's [m].
        outlier: epsilon, the floor of the line's Gaussian factor, for a fit gone wrong [-].
        flat_weight: w: the weight of o_s in an o_t that may be none (0: a tilt) [-].
    """

    peg_centre_xy_in_world: np.ndarray
    angle: float
    line: TiltLine | None
    peg_radius: float
    hole_radius: float
    margin: float
    width: float
    lapse: float
    angle_floor: float
    offset_floor: float
    offset_bias: float = 0.0
    outlier: float = 0.0
    flat_weight: float = 0.0

    @property
    def tilted(self) -> bool:
        """Whether this was o_t."""
        return self.line is not None

    def sigmas(self) -> tuple[float, float]:
        """(sigma_alpha [rad], sigma_a [m]) of o_t; infinite for o_s."""
        if self.line is None:
            return (math.inf, math.inf)
        angle = math.sqrt(self.line.angle_std**2 + self.angle_floor**2)
        offset = math.sqrt(self.line.offset_std**2 + self.offset_floor**2)
        return angle, offset

    def log_likelihood(self, hole_xy_in_world: np.ndarray, blur: float = 0.0) -> np.ndarray:
        """The log-likelihood log p(o | h) of hypotheses h, shape (n, 2) [m]; ``blur`` widens it for a grid cell [m]."""
        v = hole_xy_in_world - self.peg_centre_xy_in_world
        p_tilt = tilt_probability(
            v, self.angle, self.peg_radius, self.hole_radius, self.margin, self.width + blur, self.lapse
        )
        flat = np.log(np.maximum(1.0 - p_tilt, 1e-300))
        if self.line is None:
            return flat
        d = np.hypot(v[:, 0], v[:, 1])
        line = self.line
        sigma_angle = np.sqrt(line.angle_std**2 + self.angle_floor**2 + (blur / np.maximum(d, 1e-4)) ** 2)
        sigma_offset = math.sqrt(line.offset_std**2 + self.offset_floor**2 + (0.5 * blur) ** 2)
        tilted = tilt_log_likelihood(
            p_tilt,
            np.arctan2(v[:, 1], v[:, 0]),
            chord_offset(d, self.peg_radius, self.hole_radius),
            line,
            (sigma_angle, sigma_offset),
            self.offset_bias,
            self.outlier,
        )
        if self.flat_weight <= 0.0:
            return tilted
        w = self.flat_weight
        return np.logaddexp(math.log(w) + flat, math.log1p(-w) + tilted)


@dataclass(frozen=True)
class MoveObservation:
    """A Move that ended without a drop: the hole is not under the path the peg took.

    The peg drops (o_i) once its centre passes within the radial clearance R - r of the hole's;
    with the path's distance :math:`\\delta(h)` from a hypothesis, a drop radius :math:`\\rho`
    (below R - r: the peg must stay over the hole long enough to fall), a width w and a miss rate
    :math:`\\mu` (the paper's deterministic o_i, Sec. IV-B, made a likelihood):

    .. math::

        p(\\neg o_i \\mid h) = 1 - (1 - \\mu)\\,\\sigma\\!\\left(\\frac{\\rho - \\delta(h)}{w}\\right).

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

    def distance(self, hole_xy_in_world: np.ndarray) -> np.ndarray:
        """delta(h): distance of each hypothesis from the polyline path [m], shape (n,)."""
        path = self.path_xy_in_world
        if len(path) == 1:
            return np.linalg.norm(hole_xy_in_world - path[0], axis=1)
        start, end = path[:-1], path[1:]
        seg = end - start
        length2 = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-18)
        rel = hole_xy_in_world[:, None, :] - start[None]
        t = np.clip(np.einsum("nij,ij->ni", rel, seg) / length2, 0.0, 1.0)
        closest = start[None] + t[..., None] * seg[None]
        return np.sqrt(((hole_xy_in_world[:, None, :] - closest) ** 2).sum(axis=2).min(axis=1))

    def log_likelihood(self, hole_xy_in_world: np.ndarray, blur: float = 0.0) -> np.ndarray:
        """The log-likelihood log p(no drop | h) of hypotheses h, shape (n, 2) [m]; ``blur`` widens it [m]."""
        distance = self.distance(hole_xy_in_world)
        return no_drop_log_likelihood(distance, self.drop_radius, self.width + blur, self.miss)


class Observation(Protocol):
    """What the belief is updated with: any model with a vectorised log-likelihood."""

    def log_likelihood(self, hole_xy_in_world: np.ndarray, blur: float = 0.0) -> np.ndarray:
        """The log-likelihood log p(o | h) of hypotheses h, shape (n, 2) [m]; ``blur`` widens it for a grid cell [m]."""


@dataclass
class GridBelief:
    """The belief b(h) on a grid over the partial-overlap annulus, with the mode refined locally.

    :math:`b_0` is uniform on :math:`\\{h : R - r < |h - c_0| < R + r\\}` (the peg pressed on the
    plate, neither in the hole nor beside it: the paper's uniform :math:`b_0`, Sec. IV); each
    observation multiplies it by its likelihood (Bayes' rule, :math:`b'(h) \\propto p(o \\mid h)
    b(h)`). The grid's cells carry likelihoods widened by the cell size (``blur``) so that a
    likelihood narrower than a cell is not missed; the mode is then found on a fine grid around the
    best cell with the likelihoods as stated.

    Attributes:
        centre_xy_in_world: c_0, the annulus's centre (the search start) in {W} [m], shape (2,).
        inner_radius: R - r [m].
        outer_radius: R + r [m].
        step: Grid spacing [m].
        refine_step: Spacing of the fine grid around the mode [m].
        points_xy_in_world: The hypotheses h, shape (n, 2) [m].
        log_weight: log b(h) up to a constant; the sum of the observations' log-likelihoods.
        observations: Every observation so far, in order.
    """

    centre_xy_in_world: np.ndarray
    inner_radius: float
    outer_radius: float
    step: float
    refine_step: float
    points_xy_in_world: np.ndarray = field(init=False)
    log_weight: np.ndarray = field(init=False)
    observations: list[Observation] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        rel = square_offsets(self.outer_radius, self.step)
        radius = np.hypot(rel[:, 0], rel[:, 1])
        keep = (radius > self.inner_radius) & (radius < self.outer_radius)
        self.points_xy_in_world = self.centre_xy_in_world + rel[keep]
        self.log_weight = np.zeros(int(keep.sum()))

    def update(self, observation: Observation) -> None:
        """Bayes' rule with one observation; ``log_weight`` becomes a new array (never written in place)."""
        self.observations.append(observation)
        self.log_weight = np.maximum(
            self.log_weight + observation.log_likelihood(self.points_xy_in_world, self.step), _LOG_FLOOR
        )

    def plausible(self, log_threshold: float) -> bool:
        """Whether any hypothesis keeps a likelihood above ``exp(log_threshold)`` [-]."""
        return bool(self.log_weight.max() > log_threshold)

    def weights(self) -> np.ndarray:
        """b(h) normalised on the grid, shape (n,)."""
        w = np.exp(self.log_weight - self.log_weight.max())
        return w / w.sum()

    def log_posterior(self, hole_xy_in_world: np.ndarray) -> np.ndarray:
        """The log-posterior log b(h) up to a constant at any points (no blur), shape (n,); -inf off the annulus."""
        radius = np.linalg.norm(hole_xy_in_world - self.centre_xy_in_world, axis=1)
        total = np.where((radius > self.inner_radius) & (radius < self.outer_radius), 0.0, -np.inf)
        for observation in self.observations:
            total = total + observation.log_likelihood(hole_xy_in_world)
        return total

    def mode(self) -> np.ndarray:
        """The MAP hole centre in {W} [m], shape (2,): best cell, then a fine grid around it."""
        best = self.points_xy_in_world[int(np.argmax(self.log_weight))]
        if not self.observations:
            return best.copy()
        fine = best + square_offsets(1.5 * self.step, self.refine_step)
        return fine[int(np.argmax(self.log_posterior(fine)))].copy()

    def mass_within(self, point_xy_in_world: np.ndarray, radius: float, window: float = 0.001) -> float:
        """The mass of b within ``radius`` [m] of a point [-], resolved on the fine grid.

        The grid's mass within ``window`` [m] of the point is split by the unblurred posterior on a
        fine grid (``refine_step``, at most 2x the radius's resolution), so that a belief narrower
        than a cell is not smeared by the blur.
        """
        near = np.linalg.norm(self.points_xy_in_world - point_xy_in_world, axis=1) <= window
        local = float(self.weights()[near].sum())
        rel = square_offsets(window, max(self.refine_step, radius / 8.0))
        rel = rel[np.hypot(rel[:, 0], rel[:, 1]) <= window]
        log_p = self.log_posterior(point_xy_in_world + rel)
        if not np.isfinite(log_p).any():
            return 0.0
        p = np.exp(log_p - log_p.max())
        inside = np.hypot(rel[:, 0], rel[:, 1]) <= radius
        return local * float(p[inside].sum() / p.sum())

    def tilt_probabilities(
        self,
        peg_centre_xy_in_world: np.ndarray,
        angles: np.ndarray,
        peg_radius: float,
        hole_radius: float,
        margin: float,
        width: float,
        lapse: float,
        min_weight: float = 1e-3,
        max_points: int = 3000,
    ) -> np.ndarray:
        """P(o_t | b, phi) = sum_h b(h) P(o_t | h - c, phi) for each candidate angle, shape (k,).

        Only hypotheses above ``min_weight`` times the largest enter, every n-th of them so that at
        most ``max_points`` do (the grid is uniform, so a stride keeps b's shape).
        """
        w = self.weights()
        index = np.flatnonzero(w > min_weight * w.max())
        index = index[:: max(1, math.ceil(len(index) / max_points))]
        v = self.points_xy_in_world[index] - peg_centre_xy_in_world
        wk = w[index] / w[index].sum()
        d = np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-9)
        unit = v / d[:, None]
        directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        s = peg_radius * unit @ directions.T - chord_offset(d, peg_radius, hole_radius)[:, None]
        z = np.clip((s - margin) / (width + self.step), -50.0, 50.0)
        p = lapse + (1.0 - 2.0 * lapse) / (1.0 + np.exp(-z))
        return np.asarray(wk @ p)
