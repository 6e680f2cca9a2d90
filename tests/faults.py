"""Fault injection for the sweep tests: task runners that a test puts in place of the real one.

A test monkeypatches the name a backend calls (``local.run_task``, ``ray._run_remote``) with one of
these; they are picklable, so they reach the worker processes, and the production code has no
hook of its own. Each misbehaves on one task's key and runs every other task as usual.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from peg_search.control.impedance import ImpedanceController
from peg_search.experiment.worker import SweepTask, TaskOutput, run_task


@dataclass(frozen=True)
class CrashOn:
    """Kills the worker process (exit 13, no clean-up) when it is handed the task ``key``."""

    key: tuple[str, int, int]

    def __call__(self, task: SweepTask, return_files: bool = False) -> TaskOutput:
        if task.key == self.key:
            os._exit(13)
        return run_task(task, return_files)


@dataclass(frozen=True)
class DivergeOn:
    """Runs the task ``key`` under an impedance law that returns NaN torques: the trial diverges."""

    key: tuple[str, int, int]

    def __call__(self, task: SweepTask, return_files: bool = False) -> TaskOutput:
        if task.key != self.key:
            return run_task(task, return_files)
        law = ImpedanceController.write_torque

        def nan_law(controller, q, dq, out):
            law(controller, q, dq, out)
            out[:] = math.nan

        ImpedanceController.write_torque = nan_law  # type: ignore[method-assign]
        try:
            return run_task(task, return_files)
        finally:
            ImpedanceController.write_torque = law  # type: ignore[method-assign]


def remote_crash_on(key: tuple[str, int, int]):
    """The Ray backend's task function (a plain function, as ``ray.remote`` wants), crashing on ``key``."""

    def run(task: SweepTask) -> TaskOutput:
        if task.key == key:
            os._exit(13)
        return run_task(task, return_files=True)

    return run
