"""A saved trial as frames need it: its time series and what it knew, from its own files only.

:class:`ReplayTrack` reads nothing but a :class:`~peg_search.experiment.storage.SavedTrial`
(``trial.json``, ``log.npz`` and, for a strategy that keeps one, ``belief.npz``); no simulator, no
trial run. Frame k of a video at ``fps`` frames per second and ``speed`` simulated seconds per video
second shows the instant k * speed / fps, and the log row at or just before that instant
(:meth:`ReplayTrack.index_at`): its joint positions exactly as logged, and the belief update in
force then (:meth:`ReplayTrack.belief_heat`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from peg_search.experiment.storage import BeliefLog, SavedTrial
from peg_search.sim.config import SceneConfig, WorldConditions
from peg_search.validation import check_finite

__all__ = [
    "HEAT_FLOOR",
    "MIN_PUSH_FORCE",
    "RIM_FRACTION",
    "FrameSample",
    "HeatMap",
    "ReplayTrack",
    "frame_count",
    "heat_map",
    "point_spacing",
]

#: The state whose entry marks the moment the tilt search has its estimate (it then moves there).
ESTIMATE_STATE = "Move"
#: A commanded point {a} farther than this fraction of the peg's radius from its axis is on the rim [-].
RIM_FRACTION = 0.5
#: A smaller feed-forward force is no push [N].
MIN_PUSH_FORCE = 0.5
#: Cells of a heat map below this fraction of the densest cell's density are not drawn [-].
HEAT_FLOOR = 0.01


def frame_count(duration: float, fps: float, speed: float) -> int:
    """Frames of a video of ``duration`` simulated seconds: round(duration / speed * fps), at least 1.

    Args:
        duration: Simulated time the video covers [s].
        fps: Frames per video second [1/s].
        speed: Simulated seconds per video second [-].
    """
    return max(1, round(duration / speed * fps))


class HeatMap(NamedTuple):
    """A belief on square cells of {W}'s horizontal plane: the mean weight of the hypotheses in each.

    The mean, not the sum, so that a cell that the belief's support cuts is not drawn fainter.

    Attributes:
        origin_xy_in_world: The outer corner of cell (0, 0), the one at the lowest x and y [m], (2,).
        cell: The cells' side [m].
        density: The mean of b(h) over the hypotheses in each cell, 0 in a cell without one,
            indexed [i_x, i_y] [-], (n_x, n_y).
    """

    origin_xy_in_world: np.ndarray
    cell: float
    density: np.ndarray

    @property
    def level(self) -> np.ndarray:
        """Each cell's density over the densest cell's [-], (n_x, n_y)."""
        return self.density / max(float(self.density.max()), 1e-300)

    def cells(self, floor: float = HEAT_FLOOR) -> tuple[np.ndarray, np.ndarray]:
        """The cells at or above ``floor`` of the densest: centres [m], (m, 2), and :attr:`level` [-], (m,)."""
        level = self.level
        index = np.argwhere(level >= floor)
        centres = self.origin_xy_in_world + (index + 0.5) * self.cell
        return centres, level[index[:, 0], index[:, 1]]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the cells [m], as ``matplotlib.pyplot.imshow`` takes it."""
        x0, y0 = self.origin_xy_in_world
        nx, ny = self.density.shape
        return (float(x0), float(x0 + nx * self.cell), float(y0), float(y0 + ny * self.cell))


def point_spacing(points_xy: np.ndarray, sample: int = 64) -> float:
    """The median distance from a point to its nearest neighbour, over up to ``sample`` points [m].

    For a belief on a square grid this is the grid's step.
    """
    if len(points_xy) < 2:
        return 1e-3
    probe = points_xy[:: max(1, len(points_xy) // sample)]
    distance = np.linalg.norm(probe[:, None, :] - points_xy[None, :, :], axis=2)
    distance[distance <= 0.0] = np.inf
    return float(np.median(distance.min(axis=1)))


def heat_map(points_xy_in_world: np.ndarray, weights: np.ndarray, cell: float, origin: np.ndarray) -> HeatMap:
    """The weights of points averaged over square cells of side ``cell`` [m] from corner ``origin`` [m]."""
    index = np.floor((points_xy_in_world - origin) / cell).astype(np.int64)
    shape = tuple(index.max(axis=0) + 1)
    total, count = np.zeros(shape), np.zeros(shape)
    np.add.at(total, (index[:, 0], index[:, 1]), np.asarray(weights, dtype=np.float64))
    np.add.at(count, (index[:, 0], index[:, 1]), 1.0)
    return HeatMap(np.asarray(origin, dtype=np.float64), float(cell), total / np.maximum(count, 1.0))


def _rotations_of(rpy: np.ndarray) -> np.ndarray:
    """Rotations R = Rz(yaw) Ry(pitch) Rx(roll) of roll-pitch-yaw rows [rad], (n, 3, 3)."""
    sr, sp, sy = np.sin(rpy).T
    cr, cp, cy = np.cos(rpy).T
    return np.stack(
        [
            np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], axis=1),
            np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], axis=1),
            np.stack([-sp, cp * sr, cp * cr], axis=1),
        ],
        axis=1,
    )


@dataclass(frozen=True)
class FrameSample:
    """What the log says about one frame's instant.

    Attributes:
        time: The frame's instant [s].
        index: The log row shown (the last one at or before ``time``) [-].
        q: Joint positions of that row [rad], (7,).
        state: FSM state name of that row.
        position_peg_in_world: {P}'s origin [m], (3,).
        rotation_peg_in_world: {P}'s rotation in {W} [-], (3, 3).
        force_ff_in_world: Commanded feed-forward force [N], (3,).
        point_ff_in_world: Where that force is applied (the commanded point {a}) [m], (3,).
        tilt: Angle between the peg axis and the vertical [rad].
        estimate_known: Whether the strategy had made its estimate by ``time``.
    """

    time: float
    index: int
    q: np.ndarray
    state: str
    position_peg_in_world: np.ndarray
    rotation_peg_in_world: np.ndarray
    force_ff_in_world: np.ndarray
    point_ff_in_world: np.ndarray
    tilt: float
    estimate_known: bool


@dataclass(frozen=True)
class ReplayTrack:
    """A saved trial's frames' data (every field from ``trial.json`` or ``log.npz``).

    Attributes:
        scene: The trial's scene configuration.
        method: Strategy name.
        label: e.g. ``tilt, dr 6.60 mm, theta -137.0 deg``.
        outcome: How the trial ended.
        duration: Simulated time of the trial [s].
        t: Log times [s], (n,).
        q: Logged joint positions [rad], (n, 7).
        state: Logged FSM state names, (n,).
        position_peg_in_world: Logged {P} origin [m], (n, 3).
        rpy_peg_in_world: Logged {P} roll-pitch-yaw [rad], (n, 3).
        wrench_ff_in_world: Logged feed-forward wrench [N, N m], (n, 6).
        point_ff_in_peg: Logged point {a} of the wrench, in {P} [m], (n, 3).
        position_hole_in_world: The true centre of the hole's top {H} [m], (3,).
        position_estimate_in_world: The estimate p_hat of the hole, where the peg started [m], (3,).
        displacement_estimate_in_world: The strategy's estimate of e (p_hat to the hole) [m], (2,),
            or None if it made none.
        estimate_time: When the strategy had its estimate [s]: the first entry of Move, else (an
            estimate but no Move) the trial's end; None without an estimate.
        world: The trial's world conditions (a tilted or lowered plate is drawn as it was).
        belief: The strategy's belief after each update (``belief.npz``), or None.
    """

    scene: SceneConfig
    method: str
    label: str
    outcome: str
    duration: float
    t: np.ndarray
    q: np.ndarray
    state: np.ndarray
    position_peg_in_world: np.ndarray
    rpy_peg_in_world: np.ndarray
    wrench_ff_in_world: np.ndarray
    point_ff_in_peg: np.ndarray
    position_hole_in_world: np.ndarray
    position_estimate_in_world: np.ndarray
    displacement_estimate_in_world: np.ndarray | None
    estimate_time: float | None
    world: WorldConditions = field(default_factory=WorldConditions)
    belief: BeliefLog | None = None
    _heat: dict[tuple[int, int], HeatMap] = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def from_saved(cls, trial: SavedTrial) -> ReplayTrack:
        """The track of a trial read back by :func:`~peg_search.viz.plotting.load_trial`."""
        log, result = trial.log, trial.result
        names = [str(n) for n in log["state_names"]]
        estimate_time = None
        if trial.e_hat is not None:
            entries = [float(t) for t, s in result["timeline"] if s == ESTIMATE_STATE]
            estimate_time = entries[0] if entries else float(result["sim_time_s"])
        hole = trial.hole.astype(float)
        return cls(
            scene=trial.scene_config,
            method=str(result["method"]),
            label=trial.label,
            outcome=str(result["outcome"]),
            duration=float(result["sim_time_s"]),
            t=log["t"],
            q=log["q"],
            state=np.array([names[i] for i in log["state"]]),
            position_peg_in_world=log["position_peg_in_world"],
            rpy_peg_in_world=log["rpy_peg_in_world"],
            wrench_ff_in_world=log["wrench_ff_in_world"],
            point_ff_in_peg=log["point_ff_in_peg"],
            position_hole_in_world=hole,
            position_estimate_in_world=np.array([*trial.start_xy, hole[2]]),
            displacement_estimate_in_world=trial.e_hat,
            estimate_time=estimate_time,
            world=trial.conditions.world,
            belief=trial.belief,
        )

    @property
    def displacement_true_in_world(self) -> np.ndarray:
        """The true e, from p_hat to the hole's centre [m], (2,)."""
        return (self.position_hole_in_world - self.position_estimate_in_world)[:2]

    def frame_times(self, fps: float, speed: float) -> np.ndarray:
        """The instants of a video's frames [s]: k * speed / fps for k < :func:`frame_count`."""
        check_finite("fps", fps)
        check_finite("speed", speed)
        return np.arange(frame_count(self.duration, fps, speed)) * (speed / fps)

    def index_at(self, time: float) -> int:
        """The log row at or just before ``time`` [s] (the first row before the log starts)."""
        return max(0, int(np.searchsorted(self.t, time + 1e-9, side="right")) - 1)

    @cached_property
    def on_rim(self) -> np.ndarray:
        """Per log row: whether the commanded point {a} is on the rim, not near the peg's axis, (n,)."""
        offset = np.einsum("nij,nj->ni", _rotations_of(self.rpy_peg_in_world), self.point_ff_in_peg)
        return np.asarray(np.hypot(offset[:, 0], offset[:, 1]) >= RIM_FRACTION * self.scene.peg_radius)

    @cached_property
    def pushing_rim(self) -> np.ndarray:
        """Per log row: whether the commanded force pushes on the rim, (n,).

        On it (:attr:`on_rim`), and not below :data:`MIN_PUSH_FORCE`.
        """
        force = np.linalg.norm(self.wrench_ff_in_world[:, :3], axis=1)
        return np.asarray(self.on_rim & (force >= MIN_PUSH_FORCE))

    def rim_pushes(self) -> tuple[np.ndarray, np.ndarray]:
        """Each push on the rim (a run of :attr:`pushing_rim` rows), at its row of largest force.

        Returns:
            The times [s], (k,), and the points {a} in {W}'s xy [m], (k, 2).
        """
        rows = self.pushing_rim.astype(np.int8)
        starts = np.flatnonzero(np.diff(np.concatenate([[0], rows])) == 1)
        ends = np.flatnonzero(np.diff(np.concatenate([rows, [0]])) == -1) + 1
        force = np.linalg.norm(self.wrench_ff_in_world[:, :3], axis=1)
        peaks = np.array(
            [a + int(np.argmax(force[a:b])) for a, b in zip(starts, ends, strict=True)], dtype=int
        )
        if len(peaks) == 0:
            return np.zeros(0), np.zeros((0, 2))
        offset = np.einsum(
            "nij,nj->ni", _rotations_of(self.rpy_peg_in_world[peaks]), self.point_ff_in_peg[peaks]
        )
        return self.t[peaks], (self.position_peg_in_world[peaks] + offset)[:, :2]

    def belief_heat(self, time: float, max_cells: int = 1500) -> tuple[int, HeatMap] | None:
        """The belief update in force at ``time`` [s] and its heat map; None before the first (or none).

        The cells are the belief's grid step, doubled until at most ``max_cells`` of them hold
        :data:`HEAT_FLOOR` of the densest one's density (a broad belief is drawn coarser).
        """
        belief = self.belief
        k = None if belief is None else belief.index_at(time)
        if belief is None or k is None:
            return None
        key = (k, max_cells)
        if key not in self._heat:
            points, weights = belief.points_of(k), belief.weights[k]
            step = point_spacing(points)
            origin = points.min(axis=0) - 0.5 * step
            cell = step
            heat = heat_map(points, weights, cell, origin)
            while len(heat.cells()[1]) > max_cells:
                cell *= 2.0
                heat = heat_map(points, weights, cell, origin)
            self._heat[key] = heat
        return k, self._heat[key]

    def sample(self, time: float) -> FrameSample:
        """What the frame at ``time`` [s] shows."""
        i = self.index_at(time)
        rotation = np.asarray(pin.rpy.rpyToMatrix(self.rpy_peg_in_world[i]))
        position = self.position_peg_in_world[i]
        axis = rotation[:, 2]
        return FrameSample(
            time=float(time),
            index=i,
            q=self.q[i],
            state=str(self.state[i]),
            position_peg_in_world=position,
            rotation_peg_in_world=rotation,
            force_ff_in_world=self.wrench_ff_in_world[i, :3],
            point_ff_in_world=position + rotation @ self.point_ff_in_peg[i],
            tilt=math.acos(float(np.clip(-axis[2], -1.0, 1.0))),
            estimate_known=self.estimate_time is not None and time >= self.estimate_time - 1e-9,
        )
