"""Rich renderings of results for the terminal (presentation only)."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from peg_search.experiment.report import METRICS, format_mean_std
from peg_search.experiment.storage import TrialRow
from peg_search.experiment.trial import TrialResult
from peg_search.strategies import StrategyEntry

__all__ = [
    "SweepProgress",
    "frame_progress",
    "print_benchmark",
    "print_strategies",
    "print_study",
    "print_table_i",
    "print_trial",
]


def _fmt(value: float | None, digits: int = 2, unit: str = "") -> str:
    return "-" if value is None else f"{value:.{digits}f}{unit}"


def print_trial(console: Console, result: TrialResult, saved_to: str | None = None) -> None:
    """A summary of one trial: outcome, state timeline, metrics, displacements."""
    m = result.metrics
    colour = "green" if m.success else "red"
    console.print(
        f"[bold]{result.method}[/] trial at dr = {result.dr_mm:.2f} mm, theta = {result.theta_deg:.1f} deg: "
        f"[bold {colour}]{result.outcome}[/] ({result.reason})"
    )
    timeline = Table(title="FSM state timeline", show_edge=False)
    timeline.add_column("enter [s]", justify="right")
    timeline.add_column("state")
    for t, state in result.log.timeline:
        timeline.add_row(f"{t:.2f}", state)
    console.print(timeline)
    metrics = Table(title="Metrics (paper Sec. VI-C)", show_edge=False)
    metrics.add_column("metric")
    metrics.add_column("value", justify="right")
    metrics.add_row("search time T_s", _fmt(m.search_time_s, unit=" s"))
    metrics.add_row("search length l_s", _fmt(m.search_length_cm, unit=" cm"))
    metrics.add_row("cycle time T_c", _fmt(m.cycle_time_s, unit=" s"))
    metrics.add_row("direction error epsilon", _fmt(m.direction_error_deg, unit=" deg"))
    e, e_hat = result.e_true_mm, result.e_estimate_mm
    metrics.add_row("true e", f"({e[0]:.2f}, {e[1]:.2f}) mm")
    metrics.add_row("estimated e", "-" if e_hat is None else f"({e_hat[0]:.2f}, {e_hat[1]:.2f}) mm")
    metrics.add_row("simulated / wall", f"{result.sim_time_s:.2f} s / {result.wall_time_s:.2f} s")
    console.print(metrics)
    if saved_to:
        console.print(f"log and metadata saved to [bold]{saved_to}[/]")


def print_benchmark(console: Console, figures: dict[str, float]) -> None:
    """The benchmark's figures as a table."""
    table = Table(title="1 ms step cost, peg pressed on the plate", show_edge=False)
    table.add_column("figure")
    table.add_column("value", justify="right")
    for key, value in figures.items():
        table.add_row(key, f"{value:.2f}" if isinstance(value, float) else str(value))
    console.print(table)


class SweepProgress:
    """A rich progress bar for a sweep: done/total, ETA, running success counts per method."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.progress = Progress(
            TextColumn("[bold]{task.fields[label]}[/]"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
            TextColumn("ETA"), TimeRemainingColumn(), TextColumn("{task.description}"),
            console=console,
        )  # fmt: skip
        self.counts: dict[str, list[int]] = {}
        self.task: TaskID | None = None

    def __enter__(self) -> SweepProgress:
        self.progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.__exit__(*exc)  # type: ignore[arg-type]

    def start(self, to_run: int, already: int, label: str = "sweep") -> None:
        """Called once the store says what is left (for each level of a study, with its label)."""
        if already:
            self.console.print(f"{label}: resuming, {already} trials already stored, {to_run} to run")
        if self.task is not None:
            self.progress.update(self.task, visible=True)
        self.counts = {}
        self.task = self.progress.add_task("", total=to_run, label=label)

    def result(self, row: TrialRow) -> None:
        """Called after each stored trial."""
        done, ok = self.counts.setdefault(row.method, [0, 0])
        self.counts[row.method] = [done + 1, ok + int(row.success)]
        text = "  ".join(f"{m} {ok}/{n} ok" for m, (n, ok) in self.counts.items())
        if self.task is not None:
            self.progress.update(self.task, advance=1, description=text)


@contextmanager
def frame_progress(console: Console, label: str = "video") -> Iterator[Callable[[int, int], None]]:
    """A rich progress bar for a video's frames (done/total, elapsed time, ETA) while inside.

    Yields the ``on_frame`` callback of :func:`peg_search.viz.video.write_video`: called after each
    frame with the frames done and the frames in all.
    """
    progress = Progress(
        TextColumn("[bold]{task.fields[label]}[/]"), BarColumn(), MofNCompleteColumn(), TextColumn("frames"),
        TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=console,
    )  # fmt: skip
    tasks: list[TaskID] = []

    def frame(done: int, total: int) -> None:
        if not tasks:
            tasks.append(progress.add_task("", total=total, label=label))
        progress.update(tasks[0], completed=done, total=total)

    with progress:
        yield frame


def print_table_i(console: Console, summaries: Sequence[dict[str, Any]], markdown_text: str) -> None:
    """Table I as a terminal table (from its Markdown rows)."""
    lines = [line.strip("|").split("|") for line in markdown_text.strip().splitlines()]
    table = Table(title="Table I: this run beside the paper", show_edge=False)
    for name in lines[0]:
        table.add_column(name.strip())
    for cells in lines[2:]:
        table.add_row(*(c.strip() for c in cells))
    console.print(table)
    for s in summaries:
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(s["outcomes"].items()))
        console.print(f"{s['method']}: {outcomes}")


def print_strategies(console: Console, registry: Mapping[str, StrategyEntry]) -> None:
    """The registered strategies: name, phases, config type, options, summary."""
    table = Table(title="Registered search strategies")
    for column in ("method", "phases", "config", "options", "summary"):
        table.add_column(column)
    for name, entry in registry.items():
        table.add_row(
            name, ", ".join(entry.phases), entry.config_type.__name__, " ".join(o.flag for o in entry.options),
            entry.summary,
        )  # fmt: skip
    console.print(table)


def print_study(console: Console, table: Mapping[str, Any]) -> None:
    """A study's table: per level and method, the success rate with its interval and the metrics."""
    unit = f" [{table['unit']}]" if table["unit"] else ""
    out = Table(title=f"Study of {table['axis']}{unit}", show_edge=False)
    for name in ("level", "method", "rho [95% CI]", "T_s [s]", "l_s [cm]", "T_c [s]", "epsilon [deg]"):
        out.add_column(name)
    for level in table["levels"]:
        if level.get("missing"):
            out.add_row(level["label"], "missing", level["missing"], *("-" for _ in METRICS))
        for s in level["methods"]:
            lo, hi = s["success_rate_ci95"]
            out.add_row(
                level["label"], s["method"], f"{s['successes']}/{s['n']} [{lo:.2f}, {hi:.2f}]",
                *(format_mean_std(s[f"{m}_mean"], s[f"{m}_std"]) for m in METRICS),
            )  # fmt: skip
    console.print(out)
