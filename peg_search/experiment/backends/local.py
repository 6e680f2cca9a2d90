"""The local backend: trials in a pool of worker processes on this machine.

A worker process that dies is replaced: the trials that were in flight run again, each alone, so
that a second death is its own; a trial that kills a worker twice is handed back as failed. A
worker whose parent dies (killed, so that it could not shut its pool down) ends too, instead of
running on, orphaned, with nothing to hand its trials to (:mod:`peg_search.worker_process`).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_all_start_methods, get_context

from peg_search.experiment.backends.base import Backend, StoreOutput
from peg_search.experiment.worker import SweepTask, TaskOutput, error_row, run_task
from peg_search.worker_process import worker_setup

__all__ = ["LocalBackend"]

#: Deaths of a worker process running one trial after which the trial is stored as failed [-].
MAX_CRASHES = 2


@dataclass(frozen=True)
class LocalBackend(Backend):
    """Worker processes on this machine.

    Attributes:
        workers: Worker processes [-].
    """

    name = "local"
    workers: int = 1

    @classmethod
    def from_options(cls, workers: int, address: str | None) -> LocalBackend:
        """Use ``workers`` processes (``address`` does not apply)."""
        return cls(workers)

    def run(self, tasks: Sequence[SweepTask], store_output: StoreOutput) -> None:
        """Run ``tasks`` in process pools, retrying the trials of a pool that broke."""
        crashes: dict[tuple[str, int, int], int] = {}
        pending = list(tasks)
        while pending:
            # A trial that was in flight when a worker died runs again alone, so a second death is its own.
            suspects = [t for t in pending if crashes.get(t.key)]
            others = [t for t in pending if not crashes.get(t.key)]
            pending = []
            for task in suspects:
                pending += _run_pool(1, [task], crashes, store_output)
            if others:
                pending += _run_pool(self.workers, others, crashes, store_output)


def _run_pool(
    workers: int,
    tasks: list[SweepTask],
    crashes: dict[tuple[str, int, int], int],
    store_output: StoreOutput,
) -> list[SweepTask]:
    """Run tasks in one process pool; returns those to retry after the pool broke."""
    retry: list[SweepTask] = []
    # fork where the platform has it and this process runs no other thread (forking a threaded
    # process can deadlock): workers then need no importable __main__ (a script without a main
    # guard, stdin) and start without re-importing the package. Otherwise spawn, and each worker
    # applies the numeric environment before NumPy loads (peg_search.numeric).
    safe_to_fork = "fork" in get_all_start_methods() and threading.active_count() == 1
    context = get_context("fork" if safe_to_fork else "spawn")
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(tasks)),
        mp_context=context,
        initializer=worker_setup,
        initargs=(os.getpid(),),
    )
    with pool:
        queue = iter(tasks)
        running: dict[Future[TaskOutput], SweepTask] = {}
        broken = [False]

        def submit() -> None:
            if broken[0]:
                return
            for task in queue:
                try:
                    running[pool.submit(run_task, task)] = task
                except BrokenProcessPool:
                    broken[0] = True
                    retry.append(task)
                return

        for _ in range(2 * workers):
            submit()
        try:
            while running:
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in finished:
                    task = running.pop(future)
                    try:
                        output = future.result()
                    except BrokenProcessPool:
                        broken[0] = True
                        crashes[task.key] = crashes.get(task.key, 0) + 1
                        if crashes[task.key] < MAX_CRASHES:
                            retry.append(task)
                            continue
                        output = TaskOutput(
                            error_row(task, "the worker process died twice running this trial")
                        )
                    store_output(output)
                    submit()
        except KeyboardInterrupt:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    retry.extend(queue)  # never submitted because the pool broke
    return retry
