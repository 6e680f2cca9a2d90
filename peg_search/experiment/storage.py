"""What a trial and a sweep leave on disk, written and read here alone.

- A sweep's store: one SQLite file, one :class:`TrialRow` per finished trial. SQLite makes each
  write atomic (a trial's row is committed whole or not at all), survives kill -9, and is an open
  format that any language reads. Only the sweep's main process writes it. The store keeps the
  sweep's parameters and their hash: trials of other parameters are refused, so a folder always
  holds one experiment. The table's columns derive from :class:`TrialRow`'s fields.
- A trial's folder: ``trial.json`` (parameters, the result's summary, versions), ``log.npz``
  (the time series) and, when the strategy keeps a belief, ``belief.npz`` (:class:`BeliefLog`),
  written by :func:`save_trial` and read back by :func:`load_trial`. Each file is written under a
  temporary name and renamed into place, ``trial.json`` last, so that a folder holds a whole
  result or no ``trial.json``. A trial writes only into a new or empty folder or over an earlier
  result of the same configuration, whose figures and videos stay (:func:`check_trial_folder`):
  nothing peg-search did not write is ever replaced.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import os
import platform
import sqlite3
import types
import typing
import zipfile
import zlib
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from peg_search import __version__
from peg_search.errors import PegSearchError
from peg_search.numeric import fingerprint

if TYPE_CHECKING:
    from peg_search.experiment.conditions import Conditions
    from peg_search.experiment.trial import TrialConfig, TrialResult
    from peg_search.sim.config import SceneConfig

__all__ = [
    "BELIEF_FILE",
    "COLUMNS",
    "DATABASE",
    "FIGURES",
    "LOG_FILE",
    "META_FILE",
    "RESULT_FILES",
    "STILL_SUFFIXES",
    "VIDEO_SUFFIXES",
    "BeliefLog",
    "ResultsStore",
    "SavedTrial",
    "StoreError",
    "TrialFiles",
    "TrialRow",
    "check_trial_folder",
    "load_trial",
    "log_folder",
    "replacing",
    "save_trial",
    "state_names",
    "trial_files",
    "trial_folder_name",
    "trial_parameters",
    "trial_summary",
    "versions",
    "video_file",
    "write_files",
]

#: The store's file in a sweep's folder.
DATABASE = "results.sqlite"
#: A trial folder's metadata: parameters, the result's summary, versions.
META_FILE = "trial.json"
#: A trial folder's time series.
LOG_FILE = "log.npz"
#: A trial folder's belief over the hole's position, when its strategy keeps one.
BELIEF_FILE = "belief.npz"
#: A trial folder's result files, which a rerun of the same trial replaces (:data:`META_FILE` last).
RESULT_FILES = (LOG_FILE, BELIEF_FILE, META_FILE)
#: The folder ``peg-search plot`` draws a trial's, a sweep's or a study's figures into.
FIGURES = "figures"
#: File types a video may be written as (``peg-search video``, ``trial --video``).
VIDEO_SUFFIXES = (".mp4", ".mkv", ".gif")
#: File types a still frame may be written as (``peg-search video --at``).
STILL_SUFFIXES = (".png", ".jpg")

#: A trial folder's files, by name, as bytes (what a worker without a shared filesystem returns).
TrialFiles = dict[str, bytes]


class StoreError(PegSearchError, ValueError):
    """A results folder or a trial folder cannot be used (unreadable, or holds another experiment)."""


class BeliefLog(NamedTuple):
    """A strategy's belief b(h) over a trial: every update, as :data:`BELIEF_FILE` keeps it.

    Each hypothesis set (the belief's grid; a re-approach that drops b begins a new one) is kept
    once, and each update's weights as float32.

    Attributes:
        time: When each update took effect, on the log's clock [s], (u,).
        grid: The hypothesis set each update weighs, an index into ``points_xy_in_world`` [-], (u,).
        points_xy_in_world: The hypothesis sets, hole centres in {W}'s xy [m], each (n_g, 2).
        weights: b after each update, normalised [-], float32, each as long as its set.
    """

    time: np.ndarray
    grid: np.ndarray
    points_xy_in_world: tuple[np.ndarray, ...]
    weights: tuple[np.ndarray, ...]

    def index_at(self, time: float) -> int | None:
        """The update in force at ``time`` [s] (the last at or before it, to 1 ns); None before the first."""
        k = int(np.searchsorted(self.time, time + 1e-9, side="right")) - 1
        return None if k < 0 else k

    def points_of(self, k: int) -> np.ndarray:
        """The hypotheses of update ``k`` [m], (n, 2)."""
        return self.points_xy_in_world[int(self.grid[k])]

    def to_bytes(self) -> bytes:
        """:data:`BELIEF_FILE`'s bytes: each set's points once, the weights of every update in a row."""
        buffer = io.BytesIO()
        np.savez_compressed(
            buffer,
            time=np.asarray(self.time, dtype=np.float64),
            grid=np.asarray(self.grid, dtype=np.int64),
            grid_sizes=np.array([len(p) for p in self.points_xy_in_world], dtype=np.int64),
            points_xy_in_world=np.concatenate(self.points_xy_in_world).astype(np.float64),
            weights=np.concatenate(self.weights).astype(np.float32),
        )
        return buffer.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> BeliefLog:
        """A belief read back from :meth:`to_bytes`'s bytes."""
        with np.load(io.BytesIO(data)) as f:
            time, grid, sizes = f["time"], f["grid"], f["grid_sizes"]
            points = tuple(np.split(f["points_xy_in_world"], np.cumsum(sizes)[:-1]))
            weights = tuple(np.split(f["weights"], np.cumsum(sizes[grid])[:-1]))
        return cls(time, grid, points, weights)


def _vector(name: str) -> Any:
    """A column that is one component of the summary's vector ``name``; None by default."""
    return field(default=None, metadata={"vector": name})


@dataclass(frozen=True, kw_only=True)
class TrialRow:
    """One finished trial as the store keeps it: one field per column, in the table's order.

    A column's SQL type derives from its field's type (``str``: TEXT, ``int`` and ``bool``:
    INTEGER, ``float``: REAL; NOT NULL unless the field may be None). The fields a result fills
    (:func:`trial_summary`) make, with the state timeline, the trial's JSON summary.

    Attributes:
        method: Strategy name.
        i_r: Index of dr in the sweep's grid [-].
        i_theta: Index of theta in the sweep's grid [-].
        dr_mm: |e|, distance of the hole from the peg's start [mm].
        theta_deg: Direction of e about {W}'s z from +x [deg].
        outcome: ``success``, ``fail``, ``timeout``, ``diverged`` or ``error``.
        reason: Why it ended so, in words.
        success: Whether the trial ended fully inserted.
        search_time_s: T_s [s], or None.
        search_length_cm: l_s [cm], or None.
        cycle_time_s: T_c [s], or None (a trial that did not run).
        direction_error_deg: epsilon [deg], or None (no estimate).
        e_true_x_mm: The true displacement's x [mm], or None (a trial that did not run).
        e_true_y_mm: The true displacement's y [mm], or None.
        e_estimate_x_mm: The strategy's estimate's x [mm], or None.
        e_estimate_y_mm: The strategy's estimate's y [mm], or None.
        sim_time_s: Simulated time [s], or None.
        wall_time_s: Wall time the trial took [s], or None.
        seed: Seed of the trial [-].
        params_hash: Hash of the sweep's parameters
            (:meth:`~peg_search.experiment.sweep.SweepConfig.experiment_hash`).
        versions: Versions of the package and its simulators (:func:`versions`) as JSON, or None.
        log_dir: The trial's folder (``log.npz``, ``trial.json``), or None (no log written).
        finished_at: When the row was stored, UTC ``YYYY-MM-DD HH:MM:SS``; None until stored (the
            database fills it).
    """

    method: str
    i_r: int
    i_theta: int
    dr_mm: float
    theta_deg: float
    outcome: str
    reason: str
    success: bool
    search_time_s: float | None = None
    search_length_cm: float | None = None
    cycle_time_s: float | None = None
    direction_error_deg: float | None = None
    e_true_x_mm: float | None = _vector("e_true_mm")
    e_true_y_mm: float | None = _vector("e_true_mm")
    e_estimate_x_mm: float | None = _vector("e_estimate_mm")
    e_estimate_y_mm: float | None = _vector("e_estimate_mm")
    sim_time_s: float | None = None
    wall_time_s: float | None = None
    seed: int | None = None
    params_hash: str
    versions: str | None = None
    log_dir: str | None = None
    finished_at: str | None = field(default=None, metadata={"sql_default": "CURRENT_TIMESTAMP"})

    @property
    def key(self) -> tuple[str, int, int]:
        """(method, i_r, i_theta): the trial's key in the store."""
        return (self.method, self.i_r, self.i_theta)

    @classmethod
    def from_result(
        cls,
        result: TrialResult,
        *,
        i_r: int,
        i_theta: int,
        params_hash: str,
        seed: int | None = None,
        versions: str | None = None,
        log_dir: str | None = None,
    ) -> TrialRow:
        """The row of a trial's result, with the columns a result does not know."""
        return cls(
            **_result_columns(result), i_r=i_r, i_theta=i_theta, params_hash=params_hash, seed=seed,
            versions=versions, log_dir=log_dir,
        )  # fmt: skip

    @classmethod
    def from_columns(cls, columns: Mapping[str, Any]) -> TrialRow:
        """A row from the values of its columns as SQLite returns them (a flag as 0 or 1)."""
        values: dict[str, Any] = {name: bool(v) if name in _FLAGS else v for name, v in columns.items()}
        return cls(**values)

    def to_columns(self) -> dict[str, Any]:
        """The row's values by column, as SQLite stores them (a flag as 0 or 1)."""
        return {
            name: int(value) if name in _FLAGS else value for name, value in dataclasses.asdict(self).items()
        }


def _column_types() -> dict[str, str]:
    """Each :class:`TrialRow` field's SQL type, from the field's Python type."""
    sql = {str: "TEXT", int: "INTEGER", bool: "INTEGER", float: "REAL"}
    hints = typing.get_type_hints(TrialRow)
    columns = {}
    for f in dataclasses.fields(TrialRow):
        kind = hints[f.name]
        optional = isinstance(kind, types.UnionType) and type(None) in typing.get_args(kind)
        base = next(a for a in typing.get_args(kind) if a is not type(None)) if optional else kind
        columns[f.name] = sql[base] + ("" if optional else " NOT NULL")
        if "sql_default" in f.metadata:
            columns[f.name] += f" DEFAULT {f.metadata['sql_default']}"
    return columns


#: Columns of the ``trials`` table, with their SQL types (from :class:`TrialRow`).
COLUMNS: dict[str, str] = _column_types()
#: The columns stored as 0 or 1 and read back as bool.
_FLAGS = frozenset(name for name, kind in typing.get_type_hints(TrialRow).items() if kind is bool)


def _result_columns(result: TrialResult) -> dict[str, Any]:
    """The columns of :class:`TrialRow` that a trial's result fills."""
    e, e_hat = result.e_true_mm, result.e_estimate_mm
    return dict(
        method=result.method, dr_mm=result.dr_mm, theta_deg=result.theta_deg, outcome=result.outcome,
        reason=result.reason, **result.metrics._asdict(), e_true_x_mm=float(e[0]), e_true_y_mm=float(e[1]),
        e_estimate_x_mm=None if e_hat is None else float(e_hat[0]),
        e_estimate_y_mm=None if e_hat is None else float(e_hat[1]),
        sim_time_s=result.sim_time_s, wall_time_s=result.wall_time_s,
    )  # fmt: skip


def trial_summary(result: TrialResult) -> dict[str, Any]:
    """A trial's result as one flat JSON-able mapping (no time series).

    The mapping holds the row's columns that a result fills, each vector's components as one list
    (None without a value), and the state timeline as ``[time [s], state]`` pairs.
    """
    columns = _result_columns(result)
    summary: dict[str, Any] = {}
    for f in dataclasses.fields(TrialRow):
        if f.name not in columns:
            continue
        vector = f.metadata.get("vector")
        if vector is None:
            summary[f.name] = columns[f.name]
        elif columns[f.name] is None:
            summary[vector] = None
        else:
            summary.setdefault(vector, []).append(columns[f.name])
    summary["timeline"] = [[t, s] for t, s in result.log.timeline]
    return summary


def _differing(stored: Any, asked: Any, prefix: str = "") -> list[str]:
    """Where two JSON values differ: the dotted keys of the nested mappings (``scene.clearance``)."""
    if isinstance(stored, dict) and isinstance(asked, dict):
        keys = sorted(set(stored) | set(asked))
        return [d for k in keys for d in _differing(stored.get(k), asked.get(k), f"{prefix}{k}.")]
    return [] if stored == asked else [prefix.rstrip(".")]


class ResultsStore:
    """Open (or create) the store in ``directory``.

    Args:
        directory: The sweep's folder.
        create: Create the folder and the database if missing; otherwise they must exist.
    """

    def __init__(self, directory: Path, create: bool = True) -> None:
        self.directory = Path(directory)
        path = self.directory / DATABASE
        if not create and not path.is_file():
            raise StoreError(f"{self.directory} holds no sweep results ({DATABASE} not found)")
        try:
            if create:
                self.directory.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(path, timeout=30.0)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            columns = ", ".join(f"{name} {kind}" for name, kind in COLUMNS.items())
            with self._db:
                self._db.execute(
                    f"CREATE TABLE IF NOT EXISTS trials ({columns}, PRIMARY KEY (method, i_r, i_theta))"
                )
                self._db.execute(
                    "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)"
                )
        except (OSError, sqlite3.Error) as exc:
            raise StoreError(
                f"cannot use {path} as a results store ({exc}); if it is damaged, run the sweep again into "
                "another --out"
            ) from None

    def close(self) -> None:
        """Close the database."""
        self._db.close()

    def claim(self, params: Mapping[str, Any], params_hash: str) -> None:
        """Record the sweep's parameters, or refuse if the folder holds a sweep of other ones."""
        row = self._db.execute("SELECT value FROM meta WHERE key = 'params_hash'").fetchone()
        if row is not None and row[0] != params_hash:
            changed = _differing(self.params(), json.loads(json.dumps(params)))  # tuples as the lists stored
            raise StoreError(
                f"{self.directory} holds a sweep with other parameters (differing: {', '.join(changed)}); "
                "use another --out, or the same parameters to resume"
            )
        with self._db:
            self._db.execute("INSERT OR REPLACE INTO meta VALUES ('params_hash', ?)", (params_hash,))
            self._db.execute(
                "INSERT OR REPLACE INTO meta VALUES ('params', ?)", (json.dumps(params, sort_keys=True),)
            )

    def params(self) -> dict[str, Any]:
        """The parameters of the sweep stored here."""
        row = self._db.execute("SELECT value FROM meta WHERE key = 'params'").fetchone()
        return {} if row is None else json.loads(row[0])

    def done(self) -> set[tuple[str, int, int]]:
        """Keys (method, i_r, i_theta) of the trials already stored."""
        return set(self._db.execute("SELECT method, i_r, i_theta FROM trials"))

    def add(self, row: TrialRow) -> None:
        """Store one finished trial (atomically; a repeated key keeps the first).

        A column left None is stored as NULL, or as its SQL default where it has one.
        """
        values = {name: value for name, value in row.to_columns().items() if value is not None}
        placeholders = ", ".join("?" for _ in values)
        with self._db:
            self._db.execute(
                f"INSERT OR IGNORE INTO trials ({', '.join(values)}) VALUES ({placeholders})",
                list(values.values()),
            )

    def rows(self, methods: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Every stored trial as a mapping of its columns, ordered by method, radius and angle."""
        try:
            cursor = self._db.execute(
                f"SELECT {', '.join(COLUMNS)} FROM trials ORDER BY method, i_r, i_theta"
            )
            rows = [dict(zip(COLUMNS, r, strict=True)) for r in cursor]
        except sqlite3.DatabaseError as exc:
            raise StoreError(
                f"{self.directory / DATABASE} is damaged ({exc}); run the sweep again into another --out"
            ) from None
        wanted = set(methods) if methods is not None else None
        return [r for r in rows if wanted is None or r["method"] in wanted]

    def trials(self, methods: Iterable[str] | None = None) -> list[TrialRow]:
        """Every stored trial as a :class:`TrialRow`, in the order of :meth:`rows`."""
        return [TrialRow.from_columns(r) for r in self.rows(methods)]


def log_folder(directory: Path, method: str, i_r: int, i_theta: int) -> Path:
    """Where a sweep's trial writes its folder, under the sweep's folder ``directory``."""
    return directory / "logs" / method / f"r{i_r:02d}_t{i_theta:02d}"


def video_file(directory: Path, method: str, i_r: int, i_theta: int) -> Path:
    """Where a sweep renders a trial's video (``--video-every``), under the sweep's folder ``directory``."""
    return directory / "videos" / method / f"r{i_r:02d}_t{i_theta:02d}.mp4"


def state_names() -> tuple[str, ...]:
    """Every state name, in a fixed order: a trial's log stores a state as its index here (and the names).

    Approach, every registered strategy's phases in registration order, then the FSM's other states
    (for the built-ins: Approach, Tilt, Move, Spiral, Lissajous, Insert, Finish, Fail, Reset). A
    log read back uses the names saved with it, so it reads whatever is registered now.
    """
    # Imported here: reading stored results needs neither the strategies nor a simulator.
    from peg_search.control.fsm import State
    from peg_search.strategies import STRATEGIES

    phases = [p for entry in STRATEGIES.values() for p in entry.phases]
    return (State.APPROACH.value, *phases, *(s.value for s in State if s != State.APPROACH))


def versions() -> dict[str, str]:
    """What computed a result, for the metadata: versions, the CPU and the kernels in use.

    The package's, its simulators' and Python's versions, and the numeric fingerprint
    (:func:`peg_search.numeric.fingerprint`: ``cpu``, ``blas_core``, ``npy_cpu_features``), so that
    a comparison with a stored row knows whether the bits can agree.
    """
    import mujoco
    import pinocchio

    return {
        "peg_search": __version__,
        "mujoco": mujoco.__version__,
        "pinocchio": pinocchio.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        **fingerprint(),
    }


def trial_files(result: TrialResult, config: TrialConfig) -> TrialFiles:
    """A trial folder's files as bytes: :data:`META_FILE`, :data:`LOG_FILE`, and :data:`BELIEF_FILE`.

    :data:`META_FILE` holds the parameters, the summary and the versions; :data:`BELIEF_FILE` is
    written only when the log holds a belief.
    """
    log = result.log
    arrays = {name: value for name, value in log._asdict().items() if name not in ("timeline", "belief")}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, state_names=np.array(state_names()), **arrays)
    meta = {"config": config.to_dict(), "result": trial_summary(result), "versions": versions()}
    files = {
        LOG_FILE: buffer.getvalue(),
        META_FILE: (json.dumps(meta, indent=2, default=float) + "\n").encode(),
    }
    if log.belief is not None:
        files[BELIEF_FILE] = log.belief.to_bytes()
    return files


def trial_parameters(config: TrialConfig) -> dict[str, Any]:
    """A trial's parameters as its :data:`META_FILE` holds them (``config``, read back from JSON)."""
    return dict(json.loads(json.dumps(config.to_dict(), default=float)))


def trial_folder_name(config: TrialConfig) -> str:
    """A folder name unique to a trial's configuration, e.g. ``trial-tilt-dr6.6-theta-137-1a2b3c4d``.

    The method, dr [mm] and theta [deg], then the first 8 hex digits of the SHA-256 of every
    parameter (:func:`trial_parameters`), so that trials under other conditions never share one.
    """
    digest = hashlib.sha256(json.dumps(trial_parameters(config), sort_keys=True).encode()).hexdigest()[:8]
    return f"trial-{config.method}-dr{config.dr * 1e3:g}-theta{math.degrees(config.theta):g}-{digest}"


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """A temporary sibling of the file ``path`` to write, renamed onto ``path`` at the block's end.

    If the block raises (or is interrupted), the sibling is removed and ``path`` is left as it was:
    never a truncated file under its final name. The sibling is hidden and keeps ``path``'s suffix,
    for writers that choose a format by it: ``.NAME.partial-PID.SUFFIX``.
    """
    partial = path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")
    try:
        yield partial
        partial.replace(path)
    finally:
        partial.unlink(missing_ok=True)


def _written_by_trial(path: Path) -> bool:
    """Whether an entry of a trial folder is one that peg-search writes there.

    A result file, ``plot``'s figures, a ``video`` or still (by its suffix), or a temporary file
    of :func:`replacing`.
    """
    if path.name == FIGURES:
        return path.is_dir()
    pictures = path.suffix.lower() in (*VIDEO_SUFFIXES, *STILL_SUFFIXES)
    partial = path.name.startswith(".") and ".partial-" in path.name
    return path.is_file() and (path.name in RESULT_FILES or pictures or partial)


#: What reading a damaged trial file raises: bad JSON or a missing key, a truncated or garbled npz.
_DAMAGE = (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, zlib.error)


@contextmanager
def _damaged(path: Path) -> Iterator[None]:
    """Re-raise the error of reading a damaged trial file as one :class:`StoreError` naming it and the fix."""
    try:
        yield
    except _DAMAGE as exc:
        raise StoreError(
            f"{path} is unreadable ({type(exc).__name__}: {exc}); run the trial again into another --out, or "
            "into this folder once that file is deleted"
        ) from None


def check_trial_folder(directory: Path, parameters: Mapping[str, Any]) -> None:
    """Refuse a folder that a trial of ``parameters`` (:func:`trial_parameters`) may not write.

    A trial writes into a folder not there yet, an empty one, or an earlier result of the same
    parameters: its :data:`RESULT_FILES` (replaced), beside the figures and videos that ``plot``
    and ``video`` drew there (kept, never touched).

    Raises:
        StoreError: ``directory`` is a file, holds anything else (a sweep's store, a study, files
            that peg-search does not write into a trial folder), holds a trial of other parameters,
            or holds a :data:`META_FILE` that cannot be read; the message names the folder and what
            to do.
    """
    if not directory.exists():
        return
    if not directory.is_dir():
        raise StoreError(f"{directory} is a file, not a folder: give the trial's --out a folder")
    foreign = sorted(p.name for p in directory.iterdir() if not _written_by_trial(p))
    if foreign:
        shown = ", ".join(foreign[:4]) + (", ..." if len(foreign) > 4 else "")
        what = (
            f"a sweep's store ({DATABASE})"
            if DATABASE in foreign
            else f"files a trial does not write ({shown})"
        )
        raise StoreError(
            f"{directory} holds {what}; a trial writes only into a new or empty folder or over an earlier "
            "result of the same trial: use another --out"
        )
    if not (directory / META_FILE).is_file():
        return  # empty, or a result interrupted before its META_FILE: nothing of another trial
    with _damaged(directory / META_FILE):
        stored = json.loads((directory / META_FILE).read_bytes())["config"]
    changed = _differing(stored, json.loads(json.dumps(parameters)))
    if changed:
        raise StoreError(
            f"{directory} holds a trial with other parameters (differing: {', '.join(changed[:6])}); "
            "use another --out, or delete that trial's files"
        )


def write_files(files: TrialFiles, directory: Path) -> Path:
    """Write a trial folder's files (:func:`trial_files`) into ``directory``; returns it.

    ``directory`` is checked first (:func:`check_trial_folder`) and made if missing. Its old
    :data:`META_FILE` is removed, each file is written through :func:`replacing`, a result file the
    new trial lacks is removed, and :data:`META_FILE` comes last: at every moment the folder holds
    a whole result or no :data:`META_FILE`. Nothing else in the folder is touched.

    Raises:
        StoreError: The folder holds something a trial may not replace.
    """
    check_trial_folder(directory, json.loads(files[META_FILE])["config"])
    directory.mkdir(parents=True, exist_ok=True)
    (directory / META_FILE).unlink(missing_ok=True)
    for name in RESULT_FILES:  # META_FILE last
        if name not in files:
            (directory / name).unlink(missing_ok=True)
            continue
        with replacing(directory / name) as partial:
            partial.write_bytes(files[name])
    return directory


def save_trial(result: TrialResult, config: TrialConfig, directory: Path) -> Path:
    """Write a trial's folder (:func:`trial_files`, :func:`write_files`); returns it.

    Raises:
        StoreError: ``directory`` holds something a trial may not replace (:func:`check_trial_folder`).
    """
    return write_files(trial_files(result, config), directory)


@dataclass(frozen=True)
class SavedTrial:
    """A trial read back from its folder (:func:`load_trial`).

    Attributes:
        folder: The trial's folder.
        config: Its parameters (:meth:`~peg_search.experiment.trial.TrialConfig.to_dict`; SI units).
        result: Its summary (:func:`trial_summary`; units as named in the keys).
        versions: Versions of what produced it.
        log: The time series by name (:class:`~peg_search.experiment.trial.TrialLog`'s fields with
            their units, and ``state_names``).
        belief: The strategy's belief over the trial, or None (its strategy keeps none).
    """

    folder: Path
    config: dict[str, Any]
    result: dict[str, Any]
    versions: dict[str, str]
    log: dict[str, np.ndarray]
    belief: BeliefLog | None = None

    @property
    def hole(self) -> np.ndarray:
        """The hole's position in {W} [m], (3,)."""
        return np.array(self.config["scene"]["hole_position"])

    @property
    def e_true(self) -> np.ndarray:
        """The true displacement [m], (2,)."""
        return np.array(self.result["e_true_mm"]) * 1e-3

    @property
    def e_hat(self) -> np.ndarray | None:
        """The strategy's estimate of the displacement [m], (2,), or None."""
        e_hat = self.result["e_estimate_mm"]
        return None if e_hat is None else np.array(e_hat) * 1e-3

    @property
    def start_xy(self) -> np.ndarray:
        """Where the peg starts, p_hat = hole - e, in {W}'s xy [m], (2,)."""
        return self.hole[:2] - self.e_true

    @property
    def label(self) -> str:
        """e.g. ``tilt, dr 6.60 mm, theta -137.0 deg``."""
        r = self.result
        return f"{r['method']}, dr {r['dr_mm']:.2f} mm, theta {r['theta_deg']:.1f} deg"

    @property
    def scene_config(self) -> SceneConfig:
        """The trial's scene configuration, as it was run.

        Raises:
            StoreError: ``trial.json``'s scene does not fit this version's scene configuration.
        """
        from peg_search.sim.config import SceneConfig  # here: reading results needs no simulator

        scene = dict(self.config["scene"])
        scene["hole_position"] = tuple(scene["hole_position"])
        try:
            return SceneConfig(**scene)
        except TypeError as exc:  # a field this version does not know, or lacks
            raise StoreError(f"{self.folder}: the trial's scene does not fit this version: {exc}") from None

    @property
    def conditions(self) -> Conditions:
        """The trial's reality conditions (the ideal world's where ``trial.json`` names none)."""
        from peg_search.experiment.conditions import Conditions

        return Conditions.from_dict(self.config.get("conditions") or {})

    @classmethod
    def from_files(cls, files: Mapping[str, bytes], folder: Path = Path(".")) -> SavedTrial:
        """A trial from the bytes of its files (:func:`trial_files`), as :func:`load_trial` reads them.

        Raises:
            StoreError: A file is damaged; the message names it (in ``folder``) and what to do.
        """
        with _damaged(folder / META_FILE):
            meta = json.loads(files[META_FILE])
            config, result, versions = meta["config"], meta["result"], dict(meta.get("versions", {}))
        with _damaged(folder / LOG_FILE), np.load(io.BytesIO(files[LOG_FILE])) as log:
            arrays = {k: log[k] for k in log.files}
        belief = None
        if BELIEF_FILE in files:
            with _damaged(folder / BELIEF_FILE):
                belief = BeliefLog.from_bytes(files[BELIEF_FILE])
        return cls(folder, config, result, versions, arrays, belief)


def load_trial(folder: Path) -> SavedTrial:
    """Read a trial folder.

    Raises:
        StoreError: A file is missing, or one is damaged (the message names the file and what to do).
    """
    if not (folder / META_FILE).is_file() or not (folder / LOG_FILE).is_file():
        raise StoreError(f"{folder} is not a trial folder ({META_FILE} and {LOG_FILE} expected)")
    files = {}
    for name in RESULT_FILES:
        if (folder / name).is_file():
            with _damaged(folder / name):
                files[name] = (folder / name).read_bytes()
    return SavedTrial.from_files(files, folder)
