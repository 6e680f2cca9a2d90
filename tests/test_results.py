"""The committed results are what the present code computes.

``docs/results/results.sqlite`` holds the full default sweep behind ``docs/results.md``. A few of
its rows are recomputed here from their grid configurations and must agree to the last digit, so
a change that alters what a trial does cannot land without the sweep being rerun.
"""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from peg_search import NUMERIC_ENVIRONMENT
from peg_search.cli.flags import sweep_config
from peg_search.experiment.rig import Rig
from peg_search.experiment.sweep import grid
from peg_search.experiment.trial import run_trial

STORE = Path(__file__).resolve().parents[1] / "docs" / "results" / "results.sqlite"
#: (method, radius index, angle index): the smallest and largest radii, and a short spiral.
ROWS = [("tilt", 0, 0), ("tilt", 9, 31), ("tilt", 4, 47), ("spiral", 0, 12)]


def test_committed_rows_are_what_the_code_computes():
    if not STORE.exists():
        pytest.skip("no committed results (an installed package without docs/)")
    db = sqlite3.connect(f"file:{STORE}?mode=ro", uri=True)
    config = sweep_config()  # what ``peg-search sweep`` runs by default
    stored_hash = db.execute("SELECT value FROM meta WHERE key = 'params_hash'").fetchone()[0]
    assert stored_hash == config.experiment_hash(), "the default sweep's parameters changed"
    tasks = {(t.method, t.i_r, t.i_theta): t for t in grid(config)}
    rig = None
    for key in ROWS:
        task = tasks[key]
        rig = rig or Rig.build(task.config.scene, task.config.noise, task.config.seed)  # as a worker
        result = run_trial(task.config, rig)
        stored = db.execute(
            "SELECT outcome, search_time_s, search_length_cm, cycle_time_s, direction_error_deg "
            "FROM trials WHERE method = ? AND i_r = ? AND i_theta = ?",
            key,
        ).fetchone()
        m = result.metrics
        now = (result.outcome, m.search_time_s, m.search_length_cm, m.cycle_time_s, m.direction_error_deg)
        assert now == tuple(stored), key


#: Prints the OpenBLAS kernel numpy runs, in a fresh interpreter that imports peg_search first.
CORENAME = """
import ctypes, glob, os, warnings
warnings.simplefilter("error")
import peg_search, numpy
libs = glob.glob(os.path.dirname(numpy.__file__) + ".libs/libscipy_openblas*")
lib = ctypes.CDLL(libs[0])
lib.scipy_openblas_get_corename64_.restype = ctypes.c_char_p
print(lib.scipy_openblas_get_corename64_().decode())
"""


def _fresh_python(code: str) -> subprocess.CompletedProcess[str]:
    """``code`` in a new interpreter whose environment sets none of the kernel variables."""
    env = {k: v for k, v in os.environ.items() if k not in NUMERIC_ENVIRONMENT}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False)


def test_importing_the_package_pins_the_blas_kernel_the_stored_rows_were_computed_with():
    """Where the machine leaves the kernel to OpenBLAS (an AVX-512 CPU would get SkylakeX, whose
    sums differ in the last bits), importing peg_search first gives every process Haswell's."""
    done = _fresh_python(CORENAME)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "Haswell"


def test_numpy_imported_first_is_warned_of():
    done = _fresh_python("import numpy, warnings; warnings.simplefilter('error'); import peg_search")
    assert done.returncode != 0
    assert "numpy was imported before peg_search" in done.stderr
