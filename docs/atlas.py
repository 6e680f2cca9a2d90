"""The robustness atlas: one table and one figure per axis, every method side by side.

Reads the committed study tables ``docs/robustness/NAME.csv`` (each written by ``peg-search report``
from a study's stores) and writes ``docs/robustness/atlas.md`` and one ``atlas-AXIS.png`` per axis.
Which file gives each method's levels on each axis is the table ``AXES`` below: for every
(axis, method) a list of files in order, the first that holds a level giving it; every method's
ideal level comes from its ideal-world store (``IDEAL``) where the axis's files do not hold it.
Every cell names its file in the atlas.

    python docs/atlas.py            # from the repository's root, or from anywhere
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
STUDIES = HERE / "robustness"
METHODS = ("tilt", "belief", "spiral")
COLOURS = {"tilt": "tab:blue", "belief": "tab:green", "spiral": "tab:orange"}

#: Each method's ideal world on the 10 x 12 subgrid, at today's code: (file, level of that file).
IDEAL = {
    "tilt": ("x-tilt-dq-noise", "0"),
    "belief": ("x-belief-dq-noise", "0"),
    "spiral": ("s12-spiral-q-noise", "0"),
}


@dataclass(frozen=True)
class Axis:
    """One axis of the atlas.

    Attributes:
        name: The study's axis, as ``peg-search study`` names it.
        title: The heading of its table.
        unit: The levels' unit.
        ideal: The level that is the ideal world on this axis, or None where none is.
        sources: For each method, the study files (``docs/robustness/NAME``) in order of
            preference; a file given as ``(NAME, LEVEL)`` is read with its one level renamed.
        note: What the reader must know about the rows (shared conditions, an old code).
        flag: The flag the levels set, where it is not ``name`` (an axis measured twice).
    """

    name: str
    title: str
    unit: str
    ideal: str | None
    sources: dict[str, tuple[str | tuple[str, str], ...]] = field(default_factory=dict)
    note: str = ""
    flag: str = ""

    @property
    def label(self) -> str:
        """The levels' flag and unit, as a column heading or an axis label."""
        flag = self.flag or self.name
        return f"{flag} [{self.unit}]" if self.unit else flag


AXES = (
    Axis(
        "clearance",
        "Clearance",
        "mm, diametral",
        "1",
        {
            "tilt": ("tilt-clearance",),
            "belief": ("z-belief-clearance", "r-belief-clearance", "x-belief-clearance"),
            "spiral": ("spiral-clearance",),
        },
        "The spiral's pitch is 0.8 of the clearance.",
    ),
    Axis(
        "contact-timeconst",
        "Contact time constant (solref)",
        "s",
        "0.002",
        {
            "tilt": ("tilt-contact-timeconst",),
            "belief": ("y-belief-contact-timeconst", "r-belief-contact-timeconst"),
            "spiral": ("s12-spiral-contact-timeconst",),
        },
    ),
    Axis(
        "contact-solimp",
        "Contact solimp, at solref 0.002 s",
        "named set",
        "stiff",
        {
            "tilt": ("x-tilt-contact-solimp",),
            "belief": ("x-belief-contact-solimp",),
            "spiral": ("x-spiral-contact-solimp",),
        },
    ),
    Axis(
        "contact-solimp-5ms",
        "Contact solimp, at solref 0.005 s",
        "named set",
        None,
        {
            "tilt": ("x-tilt-contact-solimp-5ms",),
            "belief": ("x-belief-contact-solimp-5ms",),
            "spiral": ("x-spiral-contact-solimp-5ms",),
        },
        "Every level with `--contact-timeconst 0.005`.",
        "contact-solimp",
    ),
    Axis(
        "friction",
        "Peg-plate friction",
        "mu",
        "0.4",
        {
            "tilt": ("tb-friction",),
            "belief": ("x-belief-friction",),
            "spiral": ("s12-spiral-friction",),
        },
    ),
    Axis(
        "joint-friction",
        "Joint friction",
        "x the identified iiwa 14's",
        "0",
        {
            "tilt": ("z-tilt-joint-friction", "tilt-joint-friction"),
            "belief": ("y-belief-joint-friction", "r-belief-joint-friction", "x-belief-joint-friction"),
            "spiral": ("s12-spiral-joint-friction",),
        },
    ),
    Axis(
        "hole-tilt",
        "Hole tilt (towards +x)",
        "deg",
        "0",
        {
            "tilt": ("z-tilt-hole-tilt", "tilt-hole-tilt"),
            "belief": (
                "z-belief-hole-tilt",
                "z-belief-hole-tilt-low",
                "y-belief-hole-tilt",
                "r-belief-hole-tilt",
                "x-belief-hole-tilt",
            ),
            "spiral": ("s12-spiral-hole-tilt",),
        },
        "The spiral's rows ran under MuJoCo 4.2.0.",
    ),
    Axis(
        "hole-tilt-dir",
        "Direction of the hole's tilt",
        "deg, downhill azimuth",
        None,
        {
            "tilt": ("x-tilt-hole-tilt-dir",),
            "belief": ("x-belief-hole-tilt-dir",),
            "spiral": ("x-spiral-hole-tilt-dir",),
        },
        "The tilt search's hole tilted 0.1 deg (at 1 deg it has no success); belief's and the"
        " spiral's 1 deg.",
    ),
    Axis(
        "hole-height-error",
        "Hole lower than estimated",
        "mm",
        "0",
        {
            "tilt": ("w-hole-height-error",),
            "belief": ("w-hole-height-error",),
            "spiral": ("w-spiral-hole-height-error",),
        },
        "Measured with the plate found by contact, on the subgrid of distinct directions (the "
        "spiral at 0, 3 and 5 mm only, for time). Before the plate was found by contact every "
        "method failed every trial at 3 mm (`CHANGELOG.md`).",
    ),
    Axis(
        "peg-radius",
        "Peg radius (the displacements scaled with it)",
        "mm",
        "10",
        {
            "tilt": ("tb-peg-radius",),
            "belief": ("x-belief-peg-radius",),
            "spiral": ("s12-spiral-peg-radius",),
        },
    ),
    Axis(
        "q-noise",
        "Joint position noise",
        "rad",
        "0",
        {
            "tilt": ("v2-q-noise",),
            "belief": ("z-belief-q-noise", "r-belief-q-noise", "x-belief-q-noise"),
            "spiral": ("s12-spiral-q-noise",),
        },
    ),
    Axis(
        "dq-noise",
        "Joint velocity noise",
        "rad/s",
        "0",
        {
            "tilt": ("x-tilt-dq-noise",),
            "belief": ("x-belief-dq-noise",),
            "spiral": ("x-spiral-dq-noise",),
        },
    ),
    Axis(
        "tau-noise",
        "Joint torque noise",
        "N m",
        "0",
        {
            "tilt": ("v2-tau-noise",),
            "belief": ("z-belief-tau-noise", "r-belief-tau-noise", "x-belief-tau-noise"),
            "spiral": ("s12-spiral-tau-noise",),
        },
    ),
    Axis(
        "tau-bias",
        "Joint torque bias",
        "N m",
        "0",
        {
            "tilt": ("y-tilt-tau-bias", ("w-hole-height-error", "0", "0")),
            "belief": ("y-belief-tau-bias-3", "w-tau-bias", ("w-hole-height-error", "0", "0")),
            "spiral": ("w-spiral-tau-bias", ("w-spiral-hole-height-error", "0", "0")),
        },
        "A link-side sensor's offset, on the reading and on the arm (`--tau-bias-path both`, the "
        "default), calibrated in free air and cancelled in joint space; the subgrid of distinct "
        "directions. belief's 0.2-1.5 N m and the spiral's 1.5 N m (the only level it ran) are from "
        "before the joint-space cancellation, when the felt wrench came off the Cartesian "
        "feed-forward (`w-tau-bias`, `w-spiral-tau-bias`). Before the calibration the offset biased "
        "the reading only and belief failed every trial from 0.5 N m (`CHANGELOG.md`).",
    ),
    Axis(
        "tau-bias-reading",
        "Joint torque bias on the reading only (`--tau-bias-path reading`)",
        "N m",
        "0",
        {
            "tilt": ("w-tau-bias-reading", ("w-hole-height-error", "0", "0")),
            "belief": ("w-tau-bias-reading", ("w-hole-height-error", "0", "0")),
        },
        "An offset that moves nothing, calibrated in free air; the subgrid of distinct directions.",
        "tau-bias",
    ),
    Axis(
        "tau-ext",
        "Source of tau_ext",
        "",
        "ideal",
        {
            "tilt": ("tilt-tau-ext",),
            "belief": ("r-belief-tau-ext",),
            "spiral": ("s12-spiral-tau-ext",),
        },
        "The tilt search's rows ran at the FSM before its noise-aware contact test.",
    ),
    Axis(
        "model-error",
        "Model error, ideal tau_ext",
        "%",
        "0",
        {
            "tilt": ("tilt-model-error",),
            "belief": ("y-belief-model-error", "x-belief-model-error-12", "x-belief-model-error"),
            "spiral": ("s12-spiral-model-error",),
        },
    ),
    Axis(
        "model-error-observer",
        "Model error, `--tau-ext observer`",
        "%",
        None,
        {
            "belief": (
                ("r-belief-tau-ext", "observer", "0"),
                "x-belief-model-error-observer",
                "r-belief-model-error-observer",
            ),
        },
        "Only the belief search ran this axis; its 0 % is the observer with an exact model.",
        "model-error",
    ),
    Axis(
        "sensor-delay",
        "Sensor delay, the latency-tuned law",
        "ms",
        "0",
        {
            "tilt": ("w-sensor-delay",),
            "belief": ("w-sensor-delay",),
            "spiral": ("w-spiral-sensor-delay", ("w-spiral-hole-height-error", "0", "0")),
        },
        "The law with its damping caps and the prediction over the delay (`docs/conditions.md`), on "
        "the subgrid of distinct directions (the spiral at 3 and 5 ms only). Before the prediction "
        "tilt kept 104/120 and belief 92/120 at 2 ms and no method survived 3 ms (`CHANGELOG.md`).",
    ),
    Axis(
        "sensor-delay-untuned",
        "Sensor delay, the untuned law (`--latency-tuning off`)",
        "ms",
        "0",
        {
            "tilt": (("x-tilt-untuned-1ms", "off", "1"),),
            "spiral": (("x-spiral-untuned-1ms", "off", "1"), ("x-spiral-untuned-3ms", "off", "3")),
        },
        "The law's damping as set, which rings under a delay.",
        "sensor-delay",
    ),
    Axis(
        "preset",
        "`--preset realistic`, the full 600 displacements",
        "",
        None,
        {
            "tilt": ("y-tilt-realistic", "w-realistic"),
            "belief": ("y-belief-realistic", "w-realistic"),
            "spiral": ("q-spiral-realistic",),
        },
        "Each method's ideal world on the same 600 is Table I (`docs/results.md`). tilt and belief: "
        "the preset with its 0.5 N m sensor offset, calibrated in free air and cancelled in joint "
        "space, the plate found by contact and the law's prediction, on the grid of distinct "
        "directions; the spiral's row is the preset before all these (no offset) on the earlier "
        "grid, not rerun (`CHANGELOG.md`).",
    ),
)


@dataclass(frozen=True)
class Cell:
    """One method at one level: the study row and the file it came from."""

    n: int
    successes: int
    low: float
    high: float
    search_time_s: float | None
    search_time_std: float | None
    source: str


def number(text: str) -> float | None:
    """A level or a metric as a number, or None where it is not one (a name, an empty cell)."""
    try:
        value = float(text)
    except ValueError:
        return None
    return None if math.isnan(value) else value


def same_level(a: str, b: str) -> bool:
    """Levels compared as ``peg-search study`` compares them: by value where both are numbers."""
    x, y = number(a), number(b)
    return x == y if x is not None and y is not None else a == b


def read_study(name: str) -> list[dict[str, str]]:
    """The rows of ``docs/robustness/NAME.csv``."""
    with (STUDIES / f"{name}.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def cell(row: dict[str, str], source: str) -> Cell:
    """A study row as a cell."""
    return Cell(
        n=int(row["n"]),
        successes=int(row["successes"]),
        low=float(row["rho_ci95_low"]),
        high=float(row["rho_ci95_high"]),
        search_time_s=number(row["search_time_s_mean"]),
        search_time_std=number(row["search_time_s_std"]),
        source=source,
    )


def method_levels(axis: Axis, method: str) -> dict[str, Cell]:
    """Every level of one method on one axis, each from the first file that holds it."""
    levels: dict[str, Cell] = {}

    def add(level: str, value: Cell) -> None:
        if not any(same_level(level, known) for known in levels):
            levels[level] = value

    for source in axis.sources.get(method, ()):
        name, rename = (source, None) if isinstance(source, str) else (source[0], source[1:])
        for row in read_study(name):
            if row["method"] != method:
                continue
            level = row[next(iter(row))]
            if rename and rename[0] is not None:
                if not same_level(level, rename[0]):
                    continue
                level = rename[1]
            add(level, cell(row, name))
    if axis.ideal is not None and method in axis.sources:
        name, ideal_level = IDEAL[method]
        for row in read_study(name):
            if row["method"] == method and same_level(row[next(iter(row))], ideal_level):
                add(axis.ideal, cell(row, name))
    return levels


def sort_key(level: str) -> tuple[int, float, str]:
    """Numbers in order, then names in the order given."""
    value = number(level)
    return (0, value, "") if value is not None else (1, 0.0, "")


def axis_table(axis: Axis) -> tuple[list[str], dict[str, dict[str, Cell]]]:
    """The levels of an axis in order and, per method, its cells."""
    cells = {method: method_levels(axis, method) for method in METHODS if method in axis.sources}
    levels: list[str] = []
    for by_level in cells.values():
        for level in by_level:
            if not any(same_level(level, known) for known in levels):
                levels.append(level)
    levels.sort(key=sort_key)
    return levels, cells


def find(by_level: dict[str, Cell], level: str) -> Cell | None:
    """The cell of ``level``, compared by value."""
    return next((c for known, c in by_level.items() if same_level(known, level)), None)


def markdown(axis: Axis, prefix: str = "", level: int = 2) -> str:
    """The axis's table: a row per level, a column pair per method, and the files.

    Args:
        axis: The axis.
        prefix: Folder of the study files and figures as seen from the page written.
        level: The heading's level.
    """
    levels, cells = axis_table(axis)
    methods = list(cells)
    head = f"| {axis.label} | " + " | ".join(f"{m}: successes | {m}: T_s [s]" for m in methods)
    lines = ["#" * level + f" {axis.title}", "", head + " |", "|---" * (1 + 2 * len(methods)) + "|"]
    used: dict[str, list[str]] = {}
    for level in levels:
        row = [level + (" (ideal)" if axis.ideal is not None and same_level(level, axis.ideal) else "")]
        for method in methods:
            c = find(cells[method], level)
            if c is None:
                row += ["", ""]
                continue
            used.setdefault(method, [])
            if c.source not in used[method]:
                used[method].append(c.source)
            row.append(f"{c.successes}/{c.n}")
            row.append("-" if c.search_time_s is None else f"{c.search_time_s:.2f}")
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    files = "; ".join(
        f"{m}: " + ", ".join(f"[{s}]({prefix or './'}{s}.md)" for s in used.get(m, [])) for m in methods
    )
    lines.append(f"Files: {files}." + (f" {axis.note}" if axis.note else ""))
    lines.append("")
    lines.append(f"![{axis.title}]({prefix}atlas-{axis.name}.png)")
    lines.append("")
    return "\n".join(lines)


def figure(axis: Axis, path: Path) -> None:
    """Success rate with its Wilson interval, and T_s, against the level, methods side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    levels, cells = axis_table(axis)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.0, 5.2), sharex=True, layout="constrained")
    width = 0.8 / max(len(cells), 1)
    for k, (method, by_level) in enumerate(cells.items()):
        xs, rate, low, high, ts, ts_std, tx = [], [], [], [], [], [], []
        for i, level in enumerate(levels):
            c = find(by_level, level)
            if c is None:
                continue
            x = i + (k - (len(cells) - 1) / 2) * width
            xs.append(x)
            r = c.successes / c.n
            rate.append(r)
            low.append(max(r - c.low, 0.0))  # the interval's ends as stored, rounded
            high.append(max(c.high - r, 0.0))
            if c.search_time_s is not None:
                tx.append(x)
                ts.append(c.search_time_s)
                ts_std.append(c.search_time_std or 0.0)
        colour = COLOURS[method]
        top.bar(xs, rate, width=width * 0.9, color=colour, alpha=0.75, label=method)
        top.errorbar(xs, rate, yerr=[low, high], fmt="none", ecolor="black", capsize=2, lw=0.8)
        bottom.errorbar(tx, ts, yerr=ts_std, fmt="o", color=colour, capsize=2, label=method)
    top.set_ylim(0, 1.3)
    top.set_ylabel("success rate (95 % Wilson)")
    top.legend(loc="upper center", fontsize=8, ncols=len(cells), frameon=False)
    top.set_title(
        f"{axis.title}: every method side by side (iiwa 14, 10 x 12 subgrid unless noted)", fontsize=9
    )
    bottom.set_yscale("log")
    bottom.set_ylabel("T_s [s], mean +- std of successes")
    bottom.set_xticks(range(len(levels)), levels)
    bottom.set_xlabel(axis.label)
    for ax in (top, bottom):
        ax.grid(alpha=0.3, axis="y")
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def dominance(level: int = 2) -> str:
    """Belief against the blind spiral at every level both ran.

    The goal: as many successes at a fifth of the spiral's T_s, or more. The tables hold mean T_s
    over successes, not medians.
    """
    lines = [
        "#" * level + " Belief against the spiral",
        "",
        "Every level where both ran: successes of each, and belief's mean T_s over the spiral's",
        "(means over successes: the tables hold no medians). Short of the goal (at least as many",
        "successes, at most a fifth of the time) where marked.",
        "",
        "| axis | level | belief | spiral | T_s belief / spiral | |",
        "|---|---|---|---|---|---|",
    ]
    short = 0
    for axis in AXES:
        levels, cells = axis_table(axis)
        if "belief" not in cells or "spiral" not in cells:
            continue
        for lv in levels:
            b, s = find(cells["belief"], lv), find(cells["spiral"], lv)
            if b is None or s is None:
                continue
            fewer = b.successes / b.n < s.successes / s.n
            ratio = None
            if b.search_time_s is not None and s.search_time_s is not None:
                ratio = b.search_time_s / s.search_time_s
            slow = ratio is not None and ratio > 0.2
            mark = "short" if fewer or slow else ""
            short += bool(mark)
            shown = "-" if ratio is None else f"{ratio:.2f}"
            lines.append(
                f"| {axis.name} | {lv} | {b.successes}/{b.n} | {s.successes}/{s.n} | {shown} | {mark} |"
            )
    lines += ["", f"{short} level(s) short of the goal.", ""]
    return "\n".join(lines)


def atlas() -> str:
    """The whole atlas as Markdown."""
    head = [
        "# Robustness atlas",
        "",
        "Written by `python docs/atlas.py` from the study tables in this folder; do not edit by hand.",
        "Each table is one axis: per level, each method's successes of its trials and its mean T_s",
        "over the successes. Unless a note says otherwise: the iiwa 14, the 10 x 12 subgrid of the",
        "paper's displacements (120 trials), seed 0, 150 s limit, 1 mm clearance, the stiff contact",
        "and every other condition ideal, at today's code. A method's ideal level comes from its",
        "ideal-world study (" + ", ".join(f"{m}: `{f}`" for m, (f, _) in IDEAL.items()) + ") where",
        "the axis's own files do not hold it. The files of each table are named under it.",
        "",
    ]
    return "\n".join(head) + "\n" + "\n".join(markdown(axis) for axis in AXES) + "\n" + dominance()


#: The block of ``docs/robustness.md`` that holds the atlas's tables, between these two lines.
BEGIN, END = "<!-- atlas: written by python docs/atlas.py -->", "<!-- atlas end -->"


def write(path: Path, text: str) -> None:
    """Write ``text`` under a temporary name, then rename it into place."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def main() -> None:
    """Write ``docs/robustness/atlas.md``, the figures and the tables of ``docs/robustness.md``."""
    out = STUDIES / "atlas.md"
    write(out, atlas())
    page = HERE / "robustness.md"
    text = page.read_text(encoding="utf-8")
    if BEGIN in text and END in text:
        tables = "\n".join(markdown(axis, prefix="robustness/", level=3) for axis in AXES)
        tables += "\n" + dominance(level=3)
        head, rest = text.split(BEGIN, 1)
        write(page, head + BEGIN + "\n\n" + tables + "\n" + END + rest.split(END, 1)[1])
    for axis in AXES:
        figure(axis, STUDIES / f"atlas-{axis.name}.png")
    print(f"wrote {out.relative_to(HERE.parent)} and {len(AXES)} figures")


if __name__ == "__main__":
    main()
