"""The worker side of a sweep, shared by every backend: one task in, one stored row out.

A backend hands :class:`SweepTask` s to :func:`run_task` wherever it runs them (a local process,
a Ray worker) and gives each :class:`TaskOutput` back to the sweep's main process, which alone
writes the store. A task whose worker died is recorded with :func:`error_row`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import traceback
from pathlib import Path
from typing import NamedTuple

from peg_search.control.sensing import SensorNoise
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.rig import Rig
from peg_search.experiment.storage import TrialFiles, TrialRow, save_trial, trial_files, versions
from peg_search.experiment.trial import TrialConfig, run_trial
from peg_search.sim.config import SceneConfig

__all__ = ["SweepTask", "TaskOutput", "error_row", "run_task"]


class SweepTask(NamedTuple):
    """One trial of a sweep, with what its worker needs to know.

    Attributes:
        method: Strategy name.
        i_r: Index of dr in the grid [-].
        i_theta: Index of theta in the grid [-].
        config: The trial.
        params_hash: Hash of the sweep's parameters, stored with the row.
        log_dir: The trial's folder under the sweep's, or None to write no log.
    """

    method: str
    i_r: int
    i_theta: int
    config: TrialConfig
    params_hash: str
    log_dir: str | None = None

    @property
    def key(self) -> tuple[str, int, int]:
        """(method, i_r, i_theta): the trial's key in the store."""
        return (self.method, self.i_r, self.i_theta)


class TaskOutput(NamedTuple):
    """What a worker hands back for one task.

    Attributes:
        row: The trial's row, to store.
        files: The trial folder's files, for the main process to write into ``row.log_dir`` (a
            worker without a shared filesystem), or None (written by the worker, or no log).
    """

    row: TrialRow
    files: TrialFiles | None = None


#: A worker's rigs, by what they are built from; the most recently built few only (a random grid
#: gives every trial its own seed, hence its own rig of about 2 MB).
_RIGS: dict[tuple[SceneConfig, SensorNoise, Conditions, int], Rig] = {}
#: How many rigs a worker keeps [-].
MAX_RIGS = 4


def error_row(task: SweepTask, reason: str, versions: str | None = None) -> TrialRow:
    """The row of a task that ended in an error before it had a result."""
    config = task.config
    return TrialRow(
        method=task.method, i_r=task.i_r, i_theta=task.i_theta, dr_mm=config.dr * 1e3,
        theta_deg=math.degrees(config.theta), outcome="error", reason=reason, success=False,
        seed=config.seed, params_hash=task.params_hash, versions=versions,
    )  # fmt: skip


def run_task(task: SweepTask, return_files: bool = False) -> TaskOutput:
    """Run one task to its row (never raises for the trial's own failures).

    Args:
        task: The trial.
        return_files: With a ``task.log_dir``: return the trial folder's files in the output for
            the main process to write (no shared filesystem) instead of writing them here.
    """
    config = task.config
    row = error_row(task, "not run", json.dumps(versions()))  # until the trial has a result
    files = None
    try:
        rig_key = (config.scene, config.noise, config.conditions, config.seed)  # seed: model error's signs
        rig = _RIGS.get(rig_key)
        if rig is None:
            while len(_RIGS) >= MAX_RIGS:
                del _RIGS[next(iter(_RIGS))]  # the oldest
            rig = _RIGS[rig_key] = Rig.build(config.scene, config.noise, config.seed, config.conditions)
        result = run_trial(config, rig)
        row = TrialRow.from_result(
            result, i_r=task.i_r, i_theta=task.i_theta, params_hash=task.params_hash, seed=config.seed,
            versions=row.versions,
        )  # fmt: skip
        if task.log_dir is not None:
            if return_files:
                files = trial_files(result, config)
            else:
                save_trial(result, config, Path(task.log_dir))
            row = dataclasses.replace(row, log_dir=task.log_dir)
    except Exception as exc:  # the trial failed in a way run_trial does not catch: record why
        last = traceback.extract_tb(exc.__traceback__)[-1]
        reason = f"{type(exc).__name__}: {exc} (at {Path(last.filename).name}:{last.lineno})"
        row = dataclasses.replace(row, outcome="error", reason=reason)
    return TaskOutput(row, files)
