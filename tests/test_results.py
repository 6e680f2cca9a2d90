"""The committed results are what the present code computes.

Each committed store (``docs/``) holds a sweep behind a table of the docs. A few of its rows are
recomputed here from the grid configurations the CLI gives for that sweep:

- on any supported release of the dependencies, every outcome must be the stored one and every
  metric within :data:`TOLERANCE` of it, so a change that alters what a trial does cannot land
  without the store being rerun;
- where this process computes with what the rows were computed with (the same MuJoCo,
  Pinocchio and NumPy, and the same BLAS kernel, :mod:`peg_search.numeric`), the metrics must
  agree to the last bit; elsewhere that check is skipped, saying why.

The environment is this test suite's own (the root ``conftest.py`` applies the numeric
environment before NumPy loads); nothing here depends on how NumPy was installed.
"""

from __future__ import annotations

import json
import math
import platform
import sqlite3
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from peg_search.cli.flags import sweep_config
from peg_search.experiment.rig import Rig
from peg_search.experiment.storage import versions
from peg_search.experiment.sweep import grid
from peg_search.experiment.trial import run_trial
from peg_search.numeric import NUMERIC_ENVIRONMENT

DOCS = Path(__file__).resolve().parents[1] / "docs"
#: The stored metrics compared, in the store's column names.
METRICS = ("search_time_s", "search_length_cm", "cycle_time_s", "direction_error_deg")
#: How far a recomputed metric may lie from the stored one on another release or kernel, in the
#: metric's unit: a few 50 Hz ticks of time, a fraction of a millimetre of path, a fraction of a
#: degree of direction. Outcomes must agree exactly.
TOLERANCE = {"search_time_s": 0.1, "search_length_cm": 0.05, "cycle_time_s": 0.1, "direction_error_deg": 0.5}
#: Versions that decide the bits.
EXACT_KEYS = ("mujoco", "pinocchio", "numpy")


@dataclass(frozen=True)
class PinnedStore:
    """A committed store, the CLI flags of its sweep, and the rows recomputed from it.

    Attributes:
        path: The store's folder under ``docs/``.
        flags: :func:`~peg_search.cli.flags.sweep_config` arguments that give its sweep.
        rows: (method, radius index, angle index) of the rows recomputed.
        blas_core: The BLAS kernel its rows were computed with where the rows do not record one
            (stores written before rows carried a fingerprint), or None where it is not known.
    """

    path: str
    flags: dict[str, Any]
    rows: tuple[tuple[str, int, int], ...]
    blas_core: str | None = None


STORES = (
    # The tilt search's and belief's, on the paper's grid of distinct directions; their rows record
    # their fingerprint.
    PinnedStore("results", {"methods": "tilt"}, (("tilt", 0, 0), ("tilt", 9, 31), ("tilt", 4, 47))),
    PinnedStore("belief-results", {"methods": "belief"}, (("belief", 0, 5), ("belief", 7, 44))),
    PinnedStore("results/spiral", {"methods": "spiral"}, (("spiral", 0, 12), ("spiral", 6, 40))),
    PinnedStore("results/panda-tilt", {"methods": "tilt", "robot": "panda"}, (("tilt", 2, 17),)),
    PinnedStore(
        "shapes/square-spiral",
        {"methods": "spiral", "peg_shape_name": "square", "peg_size": "20"},
        (("spiral", 0, 17),),
    ),
    # Rows that record their fingerprint (stored since it exists).
    PinnedStore(
        "shapes/square-belief",
        {"methods": "belief", "peg_shape_name": "square", "peg_size": "20"},
        (("belief", 5, 29),),
    ),
    # The held-out set (docs/results.md): a random grid's rows are keyed (method, draw, 0).
    PinnedStore(
        "held-out",
        {"methods": "tilt,belief,spiral", "grid": "random", "grid_seed": 2026, "n": 300},
        (("tilt", 17, 0), ("belief", 123, 0), ("spiral", 76, 0)),
    ),
)


_RECOMPUTED: dict[str, Any] = {}


def _recomputed(
    store: PinnedStore,
) -> tuple[
    dict[tuple[str, int, int], tuple[Any, ...]], dict[tuple[str, int, int], dict[str, Any]], list[Any]
]:
    """(stored rows, each row's recorded versions, recomputed rows) for ``store``; each store once per session."""
    if store.path not in _RECOMPUTED:
        _RECOMPUTED[store.path] = _recompute(store)
    return _RECOMPUTED[store.path]


def _recompute(
    store: PinnedStore,
) -> tuple[
    dict[tuple[str, int, int], tuple[Any, ...]], dict[tuple[str, int, int], dict[str, Any]], list[Any]
]:
    path = DOCS / store.path / "results.sqlite"
    if not path.exists():
        pytest.skip(f"no committed store {path} (an installed package without docs/)")
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    config = sweep_config(**store.flags)
    stored_hash = db.execute("SELECT value FROM meta WHERE key = 'params_hash'").fetchone()[0]
    assert stored_hash == config.experiment_hash(), f"{store.path}: the sweep's parameters changed"
    tasks = {t.key: t for t in grid(config)}
    stored, now = {}, []
    recorded: dict[tuple[str, int, int], dict[str, Any]] = {}
    rig = None
    for key in store.rows:
        row = db.execute(
            f"SELECT outcome, {', '.join(METRICS)}, versions FROM trials WHERE method = ? AND i_r = ? AND i_theta = ?",
            key,
        ).fetchone()
        assert row is not None, (store.path, key)
        stored[key] = tuple(row[:-1])
        recorded[key] = json.loads(row[-1]) if row[-1] else {}
        task = tasks[key]
        rig = rig or Rig.build(task.config.scene, task.config.noise, task.config.seed, task.config.conditions)
        result = run_trial(task.config, rig)
        m = result.metrics
        now.append(
            (
                key,
                (result.outcome, m.search_time_s, m.search_length_cm, m.cycle_time_s, m.direction_error_deg),
            )
        )
    return stored, recorded, now


def _close(stored: Any, now: Any, tolerance: float) -> bool:
    if stored is None or now is None:
        return stored is None and now is None
    return math.isfinite(now) and abs(now - stored) <= tolerance


@pytest.mark.parametrize("store", STORES, ids=[s.path for s in STORES])
def test_committed_outcomes_and_metrics_are_what_the_code_computes(store):
    stored, _, now = _recomputed(store)
    for key, values in now:
        assert values[0] == stored[key][0], (store.path, key, "outcome")
        for name, old, new in zip(METRICS, stored[key][1:], values[1:], strict=True):
            assert _close(old, new, TOLERANCE[name]), (store.path, key, name, old, new)


def exact_mismatch(recorded: dict[str, Any], here: dict[str, Any], blas_core: str | None) -> str | None:
    """Why bits cannot be expected to agree between a row's recorded environment and this one, or None."""
    for key in EXACT_KEYS:
        if recorded.get(key) != here.get(key):
            return f"{key} {here.get(key)} here, {recorded.get(key)} in the stored rows"
    core = recorded.get("blas_core", blas_core)
    if core is None:
        return "the stored rows do not record their BLAS kernel"
    if core != here.get("blas_core"):
        return f"BLAS kernel {here.get('blas_core')} here, {core} in the stored rows"
    return None


@pytest.mark.parametrize("store", STORES, ids=[s.path for s in STORES])
def test_committed_rows_reproduce_to_the_bit_where_the_environment_matches(store):
    stored, recorded, now = _recomputed(store)
    here = versions()
    why = {key: exact_mismatch(recorded[key], here, store.blas_core) for key, _ in now}
    if any(why.values()):  # each row by its own record: one that differs skips the store's check
        pytest.skip(f"bit-exact comparison needs the rows' environment: {next(w for w in why.values() if w)}")
    for key, values in now:
        assert values == stored[key], (store.path, key)


def test_the_exact_check_knows_when_bits_cannot_agree():
    here = {"mujoco": "4.0.1", "pinocchio": "4.1.0", "numpy": "2.4.6", "blas_core": "Haswell"}
    assert exact_mismatch(dict(here), here, None) is None
    assert "mujoco" in str(exact_mismatch({**here, "mujoco": "4.2.0"}, here, None))
    assert "kernel" in str(exact_mismatch({**here, "blas_core": "SkylakeX"}, here, None))
    unrecorded = {k: v for k, v in here.items() if k != "blas_core"}
    assert "do not record" in str(exact_mismatch(unrecorded, here, None))
    assert exact_mismatch(unrecorded, here, "Haswell") is None


def _fresh_python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    """``code`` in a new interpreter whose environment sets none of the kernel or display variables."""
    import os

    clean = {k: v for k, v in os.environ.items() if k not in {*NUMERIC_ENVIRONMENT, "DISPLAY", "MUJOCO_GL"}}
    return subprocess.run(
        [sys.executable, "-c", code], env={**clean, **env}, capture_output=True, text=True, check=False
    )


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="the pinned kernels are x86-64's")
def test_the_command_runs_on_the_pinned_kernel_and_records_it(tmp_path):
    """The ``peg-search`` entry point applies the numeric environment before NumPy loads, and the
    trial it stores says which kernel computed it."""
    out = tmp_path / "t"
    code = (
        f"import sys; sys.argv = ['peg-search', 'trial', '--time-limit', '0.2', '--out', {str(out)!r}]; "
        + ("from peg_search.cli import run; run()")
    )
    done = _fresh_python(code)
    assert done.returncode == 0, done.stderr
    meta = json.loads((out / "trial.json").read_text())
    assert meta["versions"]["blas_core"] == "Haswell"
    assert meta["versions"]["npy_cpu_features"] == NUMERIC_ENVIRONMENT["NPY_DISABLE_CPU_FEATURES"]
    assert meta["versions"]["cpu"]


def test_importing_numpy_first_is_warned_of_when_the_environment_is_applied():
    done = _fresh_python(
        "import numpy, warnings; warnings.simplefilter('error'); "
        "from peg_search.numeric import apply_numeric_environment; apply_numeric_environment()"
    )
    assert done.returncode != 0
    assert "numpy was imported before the numeric environment was applied" in done.stderr
