"""Table I of the paper from a sweep's results store, beside the paper's own figures.

rho is reported as successes/N with a 95 % Wilson score interval; T_s, l_s and T_c as mean +- std
over the successful trials (the paper's Sec. VI-C); epsilon as mean +- std over the trials where
the strategy made an estimate.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from peg_search.experiment.storage import ResultsStore, replacing

__all__ = [
    "PAPER_TABLE_I",
    "display_rows",
    "format_mean_std",
    "method_summary",
    "metric_stats",
    "table_i",
    "wilson_interval",
    "write_study_table",
    "write_table_i",
]

#: The paper's Table I (Wang et al., Sec. VI-D): (rho, T_s, l_s [cm], T_c, epsilon [deg]).
PAPER_TABLE_I: dict[str, dict[str, Any]] = {
    "tilt": {"successes": 596, "n": 600, "search_time_s": (10.17, 3.24), "search_length_cm": (1.33, 0.28),
             "cycle_time_s": (12.52, 3.36), "direction_error_deg": (1.38, 1.24)},
    "spiral": {"successes": 509, "n": 600, "search_time_s": (102.88, 20.46), "search_length_cm": (46.84, 13.14),
               "cycle_time_s": (106.64, 20.46), "direction_error_deg": None},
}  # fmt: skip
METRICS = ("search_time_s", "search_length_cm", "cycle_time_s", "direction_error_deg")


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate.

    .. math:: \\frac{\\hat p + z^2/2n \\pm z\\sqrt{\\hat p(1-\\hat p)/n + z^2/4n^2}}{1 + z^2/n}
    """
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return (max(0.0, centre - half), min(1.0, centre + half))


def _mean_std(values: Sequence[float]) -> tuple[float, float] | None:
    if not values:
        return None
    a = np.asarray(values, dtype=float)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0


def method_summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Table I's figures for one method's rows."""
    n = len(rows)
    successes = sum(int(r["success"]) for r in rows)
    good = [r for r in rows if r["success"]]
    out: dict[str, Any] = {"method": rows[0]["method"] if rows else "", "n": n, "successes": successes}
    out["success_rate"] = successes / n if n else 0.0
    out["success_rate_ci95"] = list(wilson_interval(successes, n))
    for metric in METRICS:
        source = rows if metric == "direction_error_deg" else good
        values = [r[metric] for r in source if r[metric] is not None]
        stats = _mean_std(values)
        out[f"{metric}_mean"] = None if stats is None else stats[0]
        out[f"{metric}_std"] = None if stats is None else stats[1]  # 0.0 for one value: see _n
        out[f"{metric}_n"] = len(values)
    outcomes: dict[str, int] = {}
    for r in rows:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    out["outcomes"] = outcomes
    return out


def table_i(store: ResultsStore) -> list[dict[str, Any]]:
    """Table I: one summary per method in the store."""
    rows = store.rows()
    methods = list(dict.fromkeys(r["method"] for r in rows))
    return [method_summary([r for r in rows if r["method"] == m]) for m in methods]


def format_mean_std(mean: float | None, std: float | None, digits: int = 2, n: int | None = None) -> str:
    """``mean +- std`` to ``digits`` decimals; ``mean (n=1)`` for one value (no spread); ``-`` when undefined.

    Args:
        mean: The mean, or None.
        std: The standard deviation, or None.
        digits: Decimals shown.
        n: How many values the mean is of, where known (1: its std is not shown).
    """
    if mean is None or std is None:
        return "-"
    return f"{mean:.{digits}f} (n=1)" if n == 1 else f"{mean:.{digits}f} +- {std:.{digits}f}"


def metric_stats(summary: dict[str, Any]) -> list[tuple[float | None, float | None, int | None]]:
    """(mean, std, count) of each of :data:`METRICS` in a summary (count None in older summaries)."""
    return [(summary[f"{m}_mean"], summary[f"{m}_std"], summary.get(f"{m}_n")) for m in METRICS]


def display_rows(summaries: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Table I's rows: each method's run, then the paper's where it has one.

    Returns:
        One mapping per row: ``method``, ``source`` (``this run`` or ``paper``), ``successes``,
        ``n``, ``ci`` (the 95 % Wilson interval) and ``stats`` (:func:`metric_stats`; the paper's
        with a count of None).
    """
    rows = []
    for s in summaries:
        rows.append({"method": s["method"], "source": "this run", "successes": s["successes"], "n": s["n"],
                     "ci": tuple(s["success_rate_ci95"]), "stats": metric_stats(s)})  # fmt: skip
        paper = PAPER_TABLE_I.get(s["method"])
        if paper is not None:
            stats = [(*paper[m], None) if paper[m] else (None, None, None) for m in METRICS]
            rows.append({"method": s["method"], "source": "paper", "successes": paper["successes"],
                         "n": paper["n"], "ci": wilson_interval(paper["successes"], paper["n"]), "stats": stats})  # fmt: skip
    return rows


def _rows_for_display(summaries: Sequence[dict[str, Any]]) -> list[list[str]]:
    return [
        [f"{r['method']} ({r['source']})", f"{r['successes']}/{r['n']} [{r['ci'][0]:.3f}, {r['ci'][1]:.3f}]"]
        + [format_mean_std(mean, std, n=count) for mean, std, count in r["stats"]]
        for r in display_rows(summaries)
    ]


HEADER = ["method", "rho [95% CI]", "T_s [s]", "l_s [cm]", "T_c [s]", "epsilon [deg]"]


def markdown(summaries: Sequence[dict[str, Any]]) -> str:
    """Table I as a Markdown table."""
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(row) + " |" for row in _rows_for_display(summaries)]
    return "\n".join(lines) + "\n"


def write_table_i(store: ResultsStore) -> tuple[list[dict[str, Any]], Path, Path]:
    """Write ``table1.md`` and ``table1.csv`` into the store's folder; returns the summaries and paths."""
    summaries = table_i(store)
    md = store.directory / "table1.md"
    _write_text(md, markdown(summaries))
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    stats = [f"{m}_{k}" for m in METRICS for k in ("mean", "std")]
    writer.writerow(["method", "source", "n", "successes", "rho_ci95_low", "rho_ci95_high", *stats])
    for s in summaries:
        writer.writerow([s["method"], "this run", s["n"], s["successes"], *s["success_rate_ci95"],
                         *(s[k] for k in stats)])  # fmt: skip
        paper = PAPER_TABLE_I.get(s["method"])
        if paper is not None:
            values = [v for m in METRICS for v in (paper[m] or (None, None))]
            writer.writerow([s["method"], "paper", paper["n"], paper["successes"],
                             *wilson_interval(paper["successes"], paper["n"]), *values])  # fmt: skip
    path_csv = store.directory / "table1.csv"
    _write_text(path_csv, buffer.getvalue())
    return summaries, md, path_csv


def _write_text(path: Path, text: str) -> None:
    """Write a table's file under a temporary name, renamed into place."""
    with replacing(path) as partial:
        partial.write_text(text)


def write_study_table(directory: Path, allow_missing: bool = False) -> tuple[dict[str, Any], Path, Path]:
    """Write a study's ``study.md`` and ``study.csv`` into its folder.

    Per level and method: n, successes, the 95 % Wilson interval, T_s, l_s, T_c and epsilon. A
    level without results (``missing`` in :func:`~peg_search.experiment.study.study_table`) is
    refused unless ``allow_missing``; then both files give it a row that says why (in the CSV, its
    ``missing`` column). Returns the table and the two paths.

    Raises:
        MissingLevelsError: A level has no results and ``allow_missing`` is False; nothing is
            written.
    """
    from peg_search.experiment.study import MissingLevelsError, study_table

    table = study_table(directory)
    missing = [level for level in table["levels"] if level["missing"]]
    if missing and not allow_missing:
        listed = "; ".join(f"{table['axis']}={level['label']} ({level['missing']})" for level in missing)
        raise MissingLevelsError(
            f"{directory}: {len(missing)} of {len(table['levels'])} levels have no results: {listed}; run the "
            "study again with its flags to fill them, or report the others with --allow-missing"
        )
    unit = f" [{table['unit']}]" if table["unit"] else ""
    stats = [f"{m}_{k}" for m in METRICS for k in ("mean", "std")]
    lines = [f"| {table['axis']}{unit} | method | n | rho [95% CI] | T_s [s] | l_s [cm] | T_c [s] | epsilon [deg] |",
             "|" + "---|" * 8]  # fmt: skip
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(
        [
            table["axis"],
            "unit",
            "method",
            "n",
            "successes",
            "rho_ci95_low",
            "rho_ci95_high",
            *stats,
            "missing",
        ]
    )
    for level in table["levels"]:
        if level["missing"]:
            lines.append(f"| {level['label']} | missing: {level['missing']} |" + " - |" * 6)
            writer.writerow([level["label"], table["unit"], *[""] * (5 + len(stats)), level["missing"]])
        for s in level["methods"]:
            lo, hi = s["success_rate_ci95"]
            cells = [format_mean_std(mean, std, n=count) for mean, std, count in metric_stats(s)]
            lines.append(f"| {level['label']} | {s['method']} | {s['n']} | {s['successes']}/{s['n']} "
                         f"[{lo:.3f}, {hi:.3f}] | " + " | ".join(cells) + " |")  # fmt: skip
            writer.writerow([level["label"], table["unit"], s["method"], s["n"], s["successes"], lo, hi,
                             *(s[k] for k in stats), ""])  # fmt: skip
    md, path_csv = directory / "study.md", directory / "study.csv"
    _write_text(md, "\n".join(lines) + "\n")
    _write_text(path_csv, buffer.getvalue())
    return table, md, path_csv
