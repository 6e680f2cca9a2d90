"""Rich renderings of results for the terminal (presentation only)."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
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

from peg_search.experiment.describe import conditions_line
from peg_search.experiment.report import METRICS, display_rows, metric_stats
from peg_search.experiment.storage import META_FILE, TrialRow
from peg_search.experiment.trial import TrialConfig, TrialResult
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


def _fmt(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _conditions(console: Console, line: str) -> None:
    """The conditions line under a table or summary (wrapped at the console's width)."""
    if line:
        console.print(f"conditions: {escape(line)}", style="dim")


def _trial_parameters(config: TrialConfig | None, saved_to: str | None) -> dict[str, Any]:
    """The trial's parameters: ``config``'s, else those of the ``trial.json`` saved in ``saved_to``."""
    if config is not None:
        return config.to_dict()
    if saved_to is None:
        return {}
    try:
        return dict(json.loads((Path(saved_to) / META_FILE).read_text())["config"])
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def print_trial(
    console: Console, result: TrialResult, saved_to: str | None = None, config: TrialConfig | None = None
) -> None:
    """A summary of one trial: outcome, its conditions, state timeline, metrics, displacements.

    Args:
        console: Where it is printed.
        result: The trial.
        saved_to: The folder it was saved in, if it was.
        config: Its parameters; None: those saved in ``saved_to``.
    """
    m = result.metrics
    colour = "green" if m.success else "red"
    console.print(
        f"[bold]{result.method}[/] trial at dr = {result.dr_mm:.2f} mm, theta = {result.theta_deg:.1f} deg: "
        f"[bold {colour}]{result.outcome}[/] ({escape(result.reason)})"
    )
    params = _trial_parameters(config, saved_to)
    _conditions(console, conditions_line(params) if params else "")
    timeline = Table(title="FSM state timeline", show_edge=False)
    timeline.add_column(escape("enter [s]"), justify="right")
    timeline.add_column("state")
    for t, state in result.log.timeline:
        timeline.add_row(f"{t:.2f}", state)
    console.print(timeline)
    metrics = Table(title="Metrics (paper Sec. VI-C)", show_edge=False)
    metrics.add_column(escape("metric [unit]"))
    metrics.add_column("value", justify="right")
    e, e_hat = result.e_true_mm, result.e_estimate_mm
    for name, value in (
        ("search time T_s [s]", _fmt(m.search_time_s)),
        ("search length l_s [cm]", _fmt(m.search_length_cm)),
        ("cycle time T_c [s]", _fmt(m.cycle_time_s)),
        ("direction error epsilon [deg]", _fmt(m.direction_error_deg)),
        ("true e [mm]", f"({e[0]:.2f}, {e[1]:.2f})"),
        ("estimated e [mm]", "-" if e_hat is None else f"({e_hat[0]:.2f}, {e_hat[1]:.2f})"),
        ("simulated / wall time [s]", f"{result.sim_time_s:.2f} / {result.wall_time_s:.2f}"),
    ):
        metrics.add_row(escape(name), value)
    console.print(metrics)
    if saved_to:
        console.print(f"log and metadata saved to [bold]{escape(saved_to)}[/]")


def print_benchmark(console: Console, figures: dict[str, float]) -> None:
    """The benchmark's figures as a table."""
    table = Table(title="1 ms step cost, peg pressed on the plate", show_edge=False)
    table.add_column("figure")
    table.add_column("value", justify="right")
    for key, value in figures.items():
        table.add_row(key, f"{value:.2f}" if isinstance(value, float) else str(value))
    console.print(table)


def _progress_bar(console: Console, unit: str = "", *tail: TextColumn) -> Progress:
    """The one progress bar of long work: label, bar, done/total (of ``unit``), elapsed time and ETA."""
    units = (TextColumn(unit),) if unit else ()
    return Progress(
        TextColumn("[bold]{task.fields[label]}[/]"), BarColumn(), MofNCompleteColumn(), *units,
        TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), *tail, console=console,
    )  # fmt: skip


class SweepProgress:
    """A rich progress bar for a sweep: done/total, ETA, running success counts per method."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.progress = _progress_bar(console, "", TextColumn("{task.description}"))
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
    progress = _progress_bar(console, "frames")
    tasks: list[TaskID] = []

    def frame(done: int, total: int) -> None:
        if not tasks:
            tasks.append(progress.add_task("", total=total, label=label))
        progress.update(tasks[0], completed=done, total=total)

    with progress:
        yield frame


def print_table_i(console: Console, summaries: Sequence[dict[str, Any]], conditions: str = "") -> None:
    """Table I beside the paper's, each metric's mean over its std, and the sweep's conditions.

    Args:
        console: Where it is printed.
        summaries: :func:`~peg_search.experiment.report.table_i`'s.
        conditions: :func:`~peg_search.experiment.describe.conditions_line` of the sweep.
    """
    table = _narrow_table("Table I beside the paper (T_s, l_s, T_c over the successes)", "method\nsource")
    for r in display_rows(summaries):
        table.add_row(f"{r['method']}\n{r['source']}", _rho_cell(r["successes"], r["n"], r["ci"]),
                      *(_stat_cell(*stats) for stats in r["stats"]))  # fmt: skip
    console.print(table)
    _conditions(console, conditions)
    for s in summaries:
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(s["outcomes"].items()))
        console.print(f"{s['method']}: {outcomes}")


def print_strategies(console: Console, registry: Mapping[str, StrategyEntry]) -> None:
    """The registered strategies: name, phases, config type, options, summary."""
    table = Table(title="Registered search strategies", show_lines=True)
    for column in ("method\nconfig", "phases", "options"):  # whole names, one a line
        table.add_column(column, no_wrap=True)
    table.add_column("summary", ratio=1)
    for name, entry in registry.items():
        table.add_row(f"{name}\n{entry.config_type.__name__}", "\n".join(entry.phases),
                      "\n".join(o.flag for o in entry.options), entry.summary)  # fmt: skip
    console.print(table)


def print_study(console: Console, table: Mapping[str, Any]) -> None:
    """A study's table: per level and method, the success rate with its interval and the metrics.

    A level without results is listed below the table with the reason.
    """
    unit = f" [{table['unit']}]" if table["unit"] else ""
    out = _narrow_table(f"Study of {table['axis']}{unit}", f"{table['axis']}\nmethod")
    for level in table["levels"]:
        if level.get("missing"):
            out.add_row(f"{level['label']}\nmissing", *("-" for _ in range(1 + len(METRICS))))
        for s in level["methods"]:
            out.add_row(f"{level['label']}\n{s['method']}", _rho_cell(s["successes"], s["n"], s["success_rate_ci95"]),
                        *(_stat_cell(*stats) for stats in metric_stats(s)))  # fmt: skip
    console.print(out)
    for level in table["levels"]:
        if level.get("missing"):
            console.print(f"{table['axis']}={escape(level['label'])}: missing ({escape(level['missing'])})")
    _conditions(console, table.get("conditions", ""))


#: The headers of Table I's and a study's metric columns, two lines each (units below the name).
_METRIC_HEADERS = ("T_s\n[s]", "l_s\n[cm]", "T_c\n[s]", "epsilon\n[deg]")


def _stat_cell(mean: float | None, std: float | None, n: int | None) -> str:
    """A mean over its ``+- std`` (or ``n=1``, a single value's), or ``-``: two lines, narrow."""
    if mean is None or std is None:
        return "-"
    return f"{mean:.2f}\n{'n=1' if n == 1 else f'+- {std:.2f}'}"


def _rho_cell(successes: int, n: int, ci: Sequence[float]) -> str:
    return f"{successes}/{n}\n[{ci[0]:.2f}, {ci[1]:.2f}]"


def _narrow_table(title: str, first: str) -> Table:
    """A table whose columns are ``first`` (two lines a row) then rho and the metrics, fitting 80 columns."""
    table = Table(title=escape(title), caption="each cell: the mean over its +- std (n=1: one value)",
                  show_edge=False, pad_edge=False, show_lines=True)  # fmt: skip
    table.add_column(escape(first), no_wrap=True)
    for name in ("rho\n[95% CI]", *_METRIC_HEADERS):  # units in brackets, not markup
        table.add_column(escape(name), no_wrap=True, justify="right")
    return table
