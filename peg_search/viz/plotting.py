"""Figures from saved results only: a trial folder (trial.json + log.npz) or a sweep folder.

Nothing here runs a simulation. Figures go to ``DIR/figures/`` as PNG and PDF, with titles, axis
labels with units, legends, and under each its conditions: the robot, the peg, the preset and every
parameter away from it (:func:`~peg_search.experiment.describe.conditions_line` of the stored
parameters).

- trial: the paper's Fig. 8, a top view of {P}'s path with the start, the hole and the estimated
  direction, and a timeline of the FSM state, {P}'s height, the tilt angle and |tau_ext|; when the
  strategy kept a belief (``belief.npz``), its evolution as small multiples;
- two trials: their paths side by side on the same axes scale;
- sweep: polar maps over (dr, theta) of the outcome and of T_s per method, distributions of T_s,
  l_s and epsilon, and Table I as a figure.
"""

from __future__ import annotations

import itertools
import math
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from peg_search.errors import PegSearchError
from peg_search.experiment.describe import conditions_line
from peg_search.experiment.storage import DATABASE, FIGURES, ResultsStore, SavedTrial, load_trial, replacing
from peg_search.strategies import STRATEGIES

__all__ = [
    "PlotError",
    "SavedTrial",
    "figure_belief",
    "figure_study",
    "figure_sweep_distributions",
    "figure_sweep_polar",
    "figure_table_i",
    "figure_timeline",
    "figure_top_view",
    "figure_trials_compared",
    "load_trial",
    "method_offsets",
    "plot_folder",
    "plot_study",
    "plot_sweep",
    "plot_trial",
    "plot_trials",
]

#: Colours of the FSM's own states; the strategies' phases have theirs in the registry.
FSM_STATE_COLOURS = {
    "Approach": "#9e9e9e", "Insert": "#4caf50", "Finish": "#1b5e20", "Fail": "#d32f2f", "Reset": "#607d8b",
}  # fmt: skip


def state_colours() -> dict[str, str]:
    """The plot colour of every state: the FSM's own and every registered strategy's phases."""
    return FSM_STATE_COLOURS | STRATEGIES.phase_colours()


OUTCOME_COLOURS = {"success": "#2e7d32", "fail": "#d32f2f", "timeout": "#ff9800", "diverged": "#6a1b9a",
                   "error": "#000000"}  # fmt: skip


class PlotError(PegSearchError, ValueError):
    """A folder holds nothing that can be plotted."""


def _save(fig: Figure, directory: Path, name: str) -> list[Path]:
    """Save a figure as ``directory/name.png`` and ``.pdf``, each under a temporary name renamed into place."""
    paths = [directory / f"{name}.png", directory / f"{name}.pdf"]
    try:
        directory.mkdir(parents=True, exist_ok=True)
        for path in paths:
            with replacing(path) as partial:
                fig.savefig(partial, dpi=150, bbox_inches="tight")
    except OSError as exc:
        raise PlotError(f"cannot write the figures into {directory}: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)
    return paths


#: Characters of the conditions line under a figure per inch of the figure's width, before it wraps.
CONDITIONS_PER_INCH = 13


def _footer(fig: Figure, conditions: str) -> Figure:
    """``fig`` with its conditions line under it, wrapped to the figure's width, small and grey; returns it."""
    if conditions:
        width = max(40, int(fig.get_figwidth() * CONDITIONS_PER_INCH))
        fig.text(0.5, 0.0, textwrap.fill(f"conditions: {conditions}", width), ha="center", va="top", fontsize=8,
                 color="0.3")  # fmt: skip
    return fig


def _top_view(ax: plt.Axes, trial: SavedTrial, limit: float | None = None) -> None:
    """{P}'s path in mm relative to the start, with hole, peg outline and estimate."""
    scene = trial.config["scene"]
    xy = (trial.log["position_peg_in_world"][:, :2] - trial.start_xy) * 1e3
    hole = trial.e_true * 1e3
    if scene.get("peg_shape", "round") == "round":
        ax.add_patch(Circle(tuple(hole), scene["peg_radius"] * 1e3 + scene["clearance"] * 500, fill=False,
                            color="k", lw=1.2, label="hole"))  # fmt: skip
        ax.add_patch(Circle((0.0, 0.0), scene["peg_radius"] * 1e3, fill=False, color="r", ls="--", lw=1.0,
                            label="peg at start"))  # fmt: skip
    else:  # the footprints, the true hole turned by its yaw (docs/shapes.md)
        config, yaw = trial.scene_config, trial.conditions.world.hole_yaw
        turn = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        corners = config.hole_footprint().vertices_xy @ turn.T * 1e3 + hole
        ax.add_patch(Polygon(corners, closed=True, fill=False, color="k", lw=1.2, label="hole"))
        ax.add_patch(Polygon(config.peg_footprint().vertices_xy * 1e3, closed=True, fill=False, color="r",
                             ls="--", lw=1.0, label="peg at start"))  # fmt: skip
    ax.plot(xy[:, 0], xy[:, 1], color="#1565c0", lw=0.8, label="{P} path")
    ax.plot(0, 0, "o", color="k", ms=6, label="start")
    ax.plot(*hole, "o", color="r", ms=6, label="hole centre")
    if trial.e_hat is not None:
        e_hat = trial.e_hat * 1e3
        ax.annotate(
            "", xy=tuple(e_hat), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": "#ff6f00", "lw": 1.5}
        )
        ax.plot(
            [], [], color="#ff6f00", label=f"estimate (eps {trial.result['direction_error_deg']:.2f} deg)"
        )
    ax.set_aspect("equal")
    if limit is not None:
        ax.set_xlim(-limit, limit)
        ax.set_ylim(-limit, limit)
    ax.set_xlabel("x - x_start [mm]")
    ax.set_ylabel("y - y_start [mm]")
    ax.set_title(f"{trial.label}: {trial.result['outcome']}")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)


def _tilt_deg(rpy: np.ndarray) -> np.ndarray:
    """Angle between the peg axis and the vertical [deg], from roll-pitch-yaw of {P}."""
    roll, pitch = rpy[:, 0], rpy[:, 1]
    # z axis of R = Rz Ry Rx is (cy sp cr + sy sr, sy sp cr - cy sr, cp cr); its angle to -z:
    return np.degrees(np.arccos(np.clip(-np.cos(pitch) * np.cos(roll), -1.0, 1.0)))


def figure_top_view(trial: SavedTrial) -> Figure:
    """The paper's Fig. 8: a top view of {P}'s path with the start, the hole and the estimate."""
    fig, ax = plt.subplots(figsize=(6, 6))
    _top_view(ax, trial)
    return _footer(fig, conditions_line(trial.config))


def figure_timeline(trial: SavedTrial) -> Figure:
    """FSM state, {P}'s height, the tilt angle and |tau_ext| over time."""
    log = trial.log
    t = log["t"]
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    timeline = trial.result["timeline"] + [[float(t[-1]) if len(t) else 0.0, "end"]]
    colours = state_colours()
    for (t0, state), (t1, _) in itertools.pairwise(timeline):
        axes[0].axvspan(t0, max(t1, t0 + 1e-3), color=colours.get(state, "#cccccc"), alpha=0.8, label=state)
    axes[0].set_yticks([])
    axes[0].set_ylabel("FSM state")
    handles, labels = axes[0].get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    axes[0].legend(unique.values(), unique.keys(), ncol=len(unique), fontsize=7, loc="upper center",
                   bbox_to_anchor=(0.5, 1.45))  # fmt: skip
    axes[1].plot(
        t, (log["position_peg_in_world"][:, 2] - trial.hole[2]) * 1e3, color="#1565c0", label="{P} height"
    )
    axes[1].set_ylabel("height above\nhole top [mm]")
    axes[2].plot(t, _tilt_deg(log["rpy_peg_in_world"]), color="#ff6f00", label="tilt")
    axes[2].set_ylabel("peg tilt [deg]")
    axes[3].plot(t, np.linalg.norm(log["tau_ext"], axis=1), color="#2e7d32", label="|tau_ext|")
    axes[3].set_ylabel("|tau_ext| [N m]")
    axes[3].set_xlabel("time [s]")
    for ax in axes[1:]:
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"{trial.label}: {trial.result['outcome']} ({trial.result['reason']})", y=1.02)
    return _footer(fig, conditions_line(trial.config))


#: The lowest level of b / max b the belief figure tells apart (its colour scale's low end) [-].
BELIEF_LEVEL_FLOOR = 1e-4
#: States after which a belief update is the search's first (b_0), not an observation's.
_BEFORE_SEARCH = ("Approach", "Reset")


def figure_belief(trial: SavedTrial, panels: int = 12) -> Figure:
    """The belief's evolution over a trial as small multiples, one panel per update.

    With more updates than ``panels``, that many evenly spread ones (the first and the last among
    them). Each panel shows b on its grid over its densest cell (the belief's own hypotheses, each
    a square of the grid's step), the peg centre's path and the pushes on the rim up to the
    update, the estimate p_hat (the start) and, as the truth the robot never sees, the true hole.

    Raises:
        PlotError: The trial's folder holds no belief.
    """
    from peg_search.viz.replay import ReplayTrack, heat_map, point_spacing

    belief = trial.belief
    if belief is None:
        raise PlotError(
            f"{trial.folder} holds no belief (its strategy, {trial.result['method']}, keeps none)"
        )
    track = ReplayTrack.from_saved(trial)
    count = len(belief.time)
    chosen = np.unique(np.round(np.linspace(0, count - 1, min(panels, count))).astype(int))
    rows = math.ceil(len(chosen) / 4)
    columns = math.ceil(len(chosen) / rows)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns + 1.0, 3.5 * rows + 0.6), squeeze=False,
                             sharex=True, sharey=True, layout="constrained")  # fmt: skip
    scene = track.scene
    start = trial.start_xy
    hole = trial.e_true * 1e3
    path = (track.position_peg_in_world[:, :2] - start) * 1e3
    push_times, push_points = track.rim_pushes()
    pushes = (push_points - start) * 1e3
    limit = (scene.hole_radius + scene.peg_radius) * 1e3 + 1.0
    image = None
    for ax, k in zip(axes.flat, chosen, strict=False):
        time = float(belief.time[k])
        points = belief.points_of(k)
        step = point_spacing(points)
        heat = heat_map(points, belief.weights[k], step, points.min(axis=0) - 0.5 * step)
        x0, x1, y0, y1 = heat.extent
        extent = ((x0 - start[0]) * 1e3, (x1 - start[0]) * 1e3, (y0 - start[1]) * 1e3, (y1 - start[1]) * 1e3)
        level = np.ma.masked_where(heat.density.T <= 0.0, heat.level.T)
        image = ax.imshow(level, origin="lower", extent=extent, cmap="inferno", interpolation="nearest",
                          norm=LogNorm(vmin=BELIEF_LEVEL_FLOOR, vmax=1.0))  # fmt: skip
        weights = np.sort(belief.weights[k].astype(np.float64))[::-1]
        inside = int(np.searchsorted(np.cumsum(weights), 0.9)) + 1  # hypotheses of the 90 % region
        threshold = float(weights[min(inside, len(weights)) - 1]) / float(weights[0])
        if threshold < 1.0:
            ax.contour(level.filled(0.0), levels=[threshold], extent=extent, origin="lower", colors="w",
                       linewidths=0.8)  # fmt: skip
        densest = points[int(np.argmax(belief.weights[k]))]
        ax.plot(*((densest - start) * 1e3), "x", color="w", ms=6, mew=1.5)
        ax.add_patch(
            Circle((0.0, 0.0), scene.hole_radius * 1e3, fill=False, color="#2962ff", ls="--", lw=1.0)
        )
        ax.add_patch(Circle(tuple(hole), scene.hole_radius * 1e3, fill=False, color="#00c853", lw=1.4))
        ax.plot(*hole, "+", color="#00c853", ms=9, mew=1.5)
        sofar = track.t <= time
        ax.plot(path[sofar, 0], path[sofar, 1], color="#4fc3f7", lw=1.0)
        done = push_times <= time
        ax.scatter(pushes[done, 0], pushes[done, 1], s=22, facecolors="none", edgecolors="#ff1744", lw=1.2)
        before = track.state[track.index_at(time - 1e-3)]
        what = "b_0, the search starts" if before in _BEFORE_SEARCH else f"after {before}"
        area = inside * step * step * 1e6
        area_text = f"{area:.2g}" if area < 10.0 else f"{area:.0f}"
        ax.set_title(
            f"t = {time:.2f} s: update {k + 1}/{count}, {what}\n90 % of b in {area_text} mm^2", fontsize=9
        )
        ax.set_xlim(-limit, limit)
        ax.set_ylim(-limit, limit)
        ax.set_aspect("equal")
    for ax in axes.flat[len(chosen) :]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("x - x_start [mm]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y - y_start [mm]")
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.7, label="b(h) / max b (each panel; log scale)")
    fig.suptitle(
        f"{trial.label}: the belief b over the hole's centre, {count} updates ({trial.result['outcome']})\n"
        "white: b's densest hypothesis (x) and its 90 % region; blue dashed: p_hat (start); cyan: the peg "
        "centre's path;\nred rings: pushes on the rim; green: the true hole (truth, never seen by the robot)",
        fontsize=9,
    )
    return _footer(fig, conditions_line(trial.config))


def plot_trial(trial: SavedTrial, directory: Path, belief_panels: int = 12) -> list[Path]:
    """The top view and the timeline of one trial, and its belief's evolution when it has one, saved."""
    paths = _save(figure_top_view(trial), directory, "trial_top_view") + _save(
        figure_timeline(trial), directory, "trial_timeline"
    )
    if trial.belief is not None:
        paths += _save(figure_belief(trial, belief_panels), directory, "trial_belief")
    return paths


def figure_trials_compared(trials: Sequence[SavedTrial]) -> Figure:
    """Several trials' top views side by side on the same axes scale."""
    extent = 0.0
    for trial in trials:
        xy = (trial.log["position_peg_in_world"][:, :2] - trial.start_xy) * 1e3
        extent = max(
            extent, float(np.abs(xy).max()) if len(xy) else 0.0, float(np.abs(trial.e_true).max() * 1e3)
        )
    limit = extent + trial.config["scene"]["peg_radius"] * 1e3 + 1.0
    fig, axes = plt.subplots(1, len(trials), figsize=(6 * len(trials), 6), squeeze=False)
    for ax, trial in zip(axes[0], trials, strict=True):
        _top_view(ax, trial, limit)
    fig.suptitle("Paths of {P} on the same scale")
    lines = list(dict.fromkeys(conditions_line(trial.config) for trial in trials))
    if len(lines) == 1:
        return _footer(fig, lines[0])
    return _footer(fig, "; ".join(f"{t.label}: {conditions_line(t.config)}" for t in trials))


def plot_trials(trials: Sequence[SavedTrial], directory: Path) -> list[Path]:
    """Several trials' top views side by side, saved."""
    return _save(figure_trials_compared(trials), directory, "trials_compared")


def figure_sweep_polar(rows: Sequence[dict[str, Any]], conditions: str = "") -> Figure:
    """Polar maps over (dr, theta) of the outcome and of T_s, one column per method, its conditions below."""
    methods = list(dict.fromkeys(r["method"] for r in rows))
    fig, axes = plt.subplots(2, len(methods), subplot_kw={"projection": "polar"}, figsize=(5 * len(methods), 9),
                             squeeze=False, gridspec_kw={"hspace": 0.4})  # fmt: skip
    for k, method in enumerate(methods):
        mine = [r for r in rows if r["method"] == method]
        theta = np.radians([r["theta_deg"] for r in mine])
        dr = np.array([r["dr_mm"] for r in mine])
        ax = axes[0][k]
        for outcome, colour in OUTCOME_COLOURS.items():
            sel = [r["outcome"] == outcome for r in mine]
            if any(sel):
                ax.scatter(theta[sel], dr[sel], c=colour, s=14, label=f"{outcome} ({sum(sel)})")
        ax.set_title(f"{method}: outcome over (dr [mm], theta)")
        ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.15, -0.15))
        ax = axes[1][k]
        ts = np.array(
            [np.nan if r["search_time_s"] is None or not r["success"] else r["search_time_s"] for r in mine]
        )
        ok = np.isfinite(ts)
        scatter = ax.scatter(theta[ok], dr[ok], c=ts[ok], s=14, cmap="viridis")
        ax.scatter(theta[~ok], dr[~ok], marker="x", c="#d32f2f", s=14, label="no success")
        fig.colorbar(scatter, ax=ax, label="search time T_s [s]", shrink=0.7, pad=0.12)
        ax.set_title(f"{method}: T_s over (dr [mm], theta)")
        if (~ok).any():
            ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.15, -0.15))
    return _footer(fig, conditions)


def figure_sweep_distributions(rows: Sequence[dict[str, Any]], conditions: str = "") -> Figure:
    """Box plots of T_s, l_s (successes) and epsilon (every estimate) per method, the conditions below."""
    methods = list(dict.fromkeys(r["method"] for r in rows))
    metrics = [("search_time_s", "search time T_s [s]"), ("search_length_cm", "search length l_s [cm]"),
               ("direction_error_deg", "direction error epsilon [deg]")]  # fmt: skip
    fig, axes = plt.subplots(1, len(metrics), figsize=(5 * len(metrics), 4.5))
    for ax, (metric, label) in zip(axes, metrics, strict=True):
        data, names = [], []
        for method in methods:
            values = [r[metric] for r in rows if r["method"] == method and r[metric] is not None
                      and (r["success"] or metric == "direction_error_deg")]  # fmt: skip
            if values:
                data.append(values)
                names.append(f"{method} (n={len(values)})")
        if data:
            ax.boxplot(data, tick_labels=names)
        ax.set_ylabel(label)
        ax.set_title(label.split(" [")[0])
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("Distributions over the successful trials (epsilon: every estimate)")
    return _footer(fig, conditions)


def figure_table_i(summaries: Sequence[dict[str, Any]], conditions: str = "") -> Figure:
    """Table I (this run beside the paper) as a figure, the conditions below."""
    from peg_search.experiment.report import markdown

    lines = [line.strip("|").split("|") for line in markdown(summaries).strip().splitlines()]
    cells = [[c.strip() for c in line] for line in lines[2:]]
    fig, ax = plt.subplots(figsize=(12, 0.6 + 0.45 * len(cells)))
    ax.axis("off")
    table = ax.table(cellText=cells, colLabels=[c.strip() for c in lines[0]], loc="center", cellLoc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(9)
    table.scale(1.0, 1.4)
    ax.set_title("Table I: this run beside the paper (mean +- std over successes)")
    return _footer(fig, conditions)


def plot_sweep(directory: Path, out: Path) -> list[Path]:
    """Polar maps, distributions and Table I of a sweep folder, saved."""
    from peg_search.experiment.report import table_i

    store = ResultsStore(directory, create=False)
    rows = store.rows()
    if not rows:
        raise PlotError(f"{directory} holds no finished trials yet")
    conditions = conditions_line(store.params())
    return (
        _save(figure_sweep_polar(rows, conditions), out, "sweep_polar")
        + _save(figure_sweep_distributions(rows, conditions), out, "sweep_distributions")
        + _save(figure_table_i(table_i(store), conditions), out, "table1")
    )


def method_offsets(xs: Sequence[float], methods: int) -> np.ndarray:
    """Where each of ``methods`` lines sits beside a level's x, so that their error bars do not overlap.

    Symmetric about the level, at most 30 % of the smallest gap between levels in all (each step
    at most 8 % of it); with one level, of its own magnitude (or 1).
    """
    values = np.unique(np.asarray(xs, dtype=float))
    gaps = np.diff(values)
    base = float(gaps.min()) if len(gaps) else (abs(float(values[0])) if len(values) and values[0] else 1.0)
    step = base * min(0.08, 0.3 / max(methods - 1, 1))
    return (np.arange(methods) - 0.5 * (methods - 1)) * step


def figure_study(table: dict[str, Any]) -> Figure:
    """A study: success rate with its 95 % Wilson interval, and T_s, against the level; a line per method.

    Levels that are numbers sit at their values, named levels (presets) at even steps, each
    labelled; each method is shifted a little beside the level (:func:`method_offsets`) so that
    the error bars stay apart. The conditions every level shares are under the figure.
    """
    levels = table["levels"]
    numeric = all(level["number"] is not None for level in levels)
    xs = [level["number"] if numeric else i for i, level in enumerate(levels)]
    fig, (ax_rate, ax_time) = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    methods = list(dict.fromkeys(s["method"] for level in levels for s in level["methods"]))
    offsets = method_offsets(xs, len(methods))
    unit = f" [{table['unit']}]" if table["unit"] else ""
    for method, offset in zip(methods, offsets, strict=True):
        points = [
            (x, s)
            for x, level in zip(xs, levels, strict=True)
            for s in level["methods"]
            if s["method"] == method
        ]
        x = np.array([p[0] for p in points], dtype=float) + offset
        rate = np.array([p[1]["success_rate"] for p in points])
        ci = np.array([p[1]["success_rate_ci95"] for p in points])
        line = ax_rate.errorbar(x, 100 * rate, yerr=100 * np.abs(ci.T - rate), marker="o", capsize=3,
                                label=method)  # fmt: skip
        ts = np.array(
            [np.nan if p[1]["search_time_s_mean"] is None else p[1]["search_time_s_mean"] for p in points]
        )
        sd = np.array(
            [np.nan if p[1]["search_time_s_std"] is None else p[1]["search_time_s_std"] for p in points]
        )
        ax_time.errorbar(x, ts, yerr=sd, marker="o", capsize=3, color=line[0].get_color(), label=method)
    for ax in (ax_rate, ax_time):
        ax.set_xlabel(
            f"{table['axis']}{unit}" + (" (methods side by side at each level)" if len(methods) > 1 else "")
        )
        ax.set_xticks(xs, [level["label"] for level in levels])
        ax.grid(alpha=0.3)
        ax.legend()
    ax_rate.set_ylabel("success rate [%] (95 % Wilson interval)")
    ax_rate.set_ylim(-2, 102)
    ax_time.set_ylabel("search time T_s [s] (successes, mean +- std)")
    low, high = ax_time.get_ylim()
    if low > 0 and high / low > 20:  # tilt's seconds beside a spiral's minutes
        ax_time.set_yscale("log")
        ax_time.yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    missing = [level["label"] for level in levels if level.get("missing")]
    absent = f" (no results at {', '.join(missing)})" if missing else ""
    fig.suptitle(f"How each method degrades with {table['axis']}{absent}")
    fig.tight_layout()
    return _footer(fig, table.get("conditions", ""))


def plot_study(directory: Path, out: Path) -> list[Path]:
    """A study's figure, saved."""
    from peg_search.experiment.study import study_table

    table = study_table(directory)
    if all(level["missing"] for level in table["levels"]):
        raise PlotError(f"{directory} holds no finished level yet")
    return _save(figure_study(table), out, "study")


def plot_folder(folders: Sequence[Path], belief_panels: int = 12) -> list[Path]:
    """Plot what each folder holds: one trial, several trials, one sweep or one study.

    Args:
        folders: The folders.
        belief_panels: Most panels of a trial's belief figure [-].
    """
    if not folders:
        raise PlotError("give a trial folder, several trial folders, a sweep folder or a study folder")
    if len(folders) == 1 and (folders[0] / "study.json").is_file():
        return plot_study(folders[0], folders[0] / FIGURES)
    if len(folders) == 1 and (folders[0] / DATABASE).is_file():
        return plot_sweep(folders[0], folders[0] / FIGURES)
    trials = [load_trial(f) for f in folders]
    if len(trials) == 1:
        return plot_trial(trials[0], folders[0] / FIGURES, belief_panels)
    paths = plot_trials(trials, folders[0] / FIGURES)
    for trial in trials:
        paths += plot_trial(trial, trial.folder / FIGURES, belief_panels)
    return paths
