"""What a local worker process does as it starts: the numeric environment, and an end with its parent.

The local backend's pool (:mod:`peg_search.experiment.backends.local`) names :func:`worker_setup`
as its initializer. A spawned worker imports this module to find it, so the module imports
nothing that loads NumPy (the numeric environment must be applied before NumPy is first
imported, :mod:`peg_search.numeric`).
"""

from __future__ import annotations

import os
import sys
import threading
import time

from peg_search.numeric import spawned_worker_setup

__all__ = ["PARENT_POLL", "worker_setup"]

#: How often a worker looks whether its parent still lives [s].
PARENT_POLL = 1.0


def worker_setup(parent_pid: int) -> None:
    """A worker's initializer: the numeric environment, and an end of its own once its parent is gone.

    The parent is the process that made the pool; once it has died (killed, so that it could not
    shut its pool down) the worker's parent id changes, to init's or a subreaper's, which a daemon
    thread checks every :data:`PARENT_POLL` seconds.
    """
    spawned_worker_setup()
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True).start()


def _exit_with_parent(parent_pid: int) -> None:
    """Poll the parent id; leave the process at once (nothing is its to clean up) when it changed."""
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL)
    try:
        sys.stderr.write("peg-search worker: the process that started it is gone; stopping\n")
    except (OSError, ValueError):  # its stderr may have gone with the parent
        pass
    finally:
        os._exit(1)
