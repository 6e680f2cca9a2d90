"""The Ray backend: trials as Ray tasks, one CPU each.

The driver (this process) keeps the results store: workers return each trial's row and, as no
shared filesystem is assumed, its log files too; the driver writes them, so resume, report and plot
work as for a local sweep. The package and the models travel to the workers as the job's
``working_dir`` (the checkout this package runs from); the workers need the package's dependencies
installed (``docs/guide/cluster.md``). A task whose worker or node dies is retried by Ray
(``max_retries``); one that still fails is stored as failed with Ray's reason, never dropped.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from peg_search.errors import PegSearchError
from peg_search.experiment.backends.base import Backend, StoreOutput
from peg_search.experiment.worker import SweepTask, TaskOutput, error_row, run_task
from peg_search.numeric import NUMERIC_ENVIRONMENT

__all__ = ["RayBackend", "RayUnavailableError"]

#: Retries of a task whose worker process or node died.
MAX_RETRIES = 2
#: What of the checkout does not travel to the workers.
EXCLUDES = ["runs/", ".git/", ".venv/", "**/__pycache__/", "*.sqlite*", "tests/", "docs/", ".ci/", "*.mp4"]


class RayUnavailableError(PegSearchError, ValueError):
    """Ray is not installed (or cannot start)."""


def _checkout() -> Path:
    root = Path(__file__).resolve().parents[3]
    if not (root / "models" / "scene.xml").is_file():
        raise RayUnavailableError(
            f"the Ray backend ships the checkout the package runs from, and {root} has no models/: "
            'install peg-search from its source folder (pip install -e ".[ray]")'
        )
    return root


def _run_remote(task: SweepTask) -> TaskOutput:
    """On a Ray worker: run the task, returning its files (no shared filesystem is assumed)."""
    return run_task(task, return_files=True)


@dataclass(frozen=True)
class RayBackend(Backend):
    """A Ray cluster (``--workers`` does not apply: Ray schedules one trial per CPU).

    Attributes:
        address: The cluster (``"auto"``, ``"HOST:PORT"``); None starts a local one.
    """

    name = "ray"
    address: str | None = None

    @classmethod
    def from_options(cls, workers: int, address: str | None) -> RayBackend:
        """Connect to ``address`` (``workers`` does not apply)."""
        return cls(address)

    def run(self, tasks: Sequence[SweepTask], store_output: StoreOutput) -> None:
        """Run ``tasks`` as Ray tasks and hand each output to ``store_output`` as it arrives."""
        if not tasks:
            return
        try:
            import ray
        except ImportError:
            raise RayUnavailableError(
                '--backend ray needs Ray: install the extra with pip install -e ".[ray]" (or "peg-search[ray]")'
            ) from None
        started_here = not ray.is_initialized()
        # The cluster's workers are peg-search's own processes: they get the pinned kernels
        # (peg_search.numeric), whatever the driver's process runs.
        env_vars = dict(NUMERIC_ENVIRONMENT)
        runtime_env = {"working_dir": str(_checkout()), "excludes": EXCLUDES, "env_vars": env_vars}
        if started_here:
            try:
                ray.init(
                    address=self.address,
                    runtime_env=runtime_env,
                    log_to_driver=False,
                    include_dashboard=False,
                )
            except Exception as exc:
                raise RayUnavailableError(
                    f"could not connect to or start Ray at {self.address or 'a local instance'}: {exc}"
                ) from None
        remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(_run_remote)
        if not started_here:
            remote = remote.options(runtime_env=runtime_env)
        refs = {remote.remote(task): task for task in tasks}
        try:
            pending = list(refs)
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    task = refs.pop(ref)
                    try:
                        output: TaskOutput = ray.get(ref)
                    except Exception as exc:  # the worker or its node died beyond the retries
                        reason = f"lost on Ray after {MAX_RETRIES} retries: {type(exc).__name__}: {exc}"
                        output = TaskOutput(error_row(task, reason[:500]))
                    store_output(output)
        except KeyboardInterrupt:
            for ref in refs:
                ray.cancel(ref, force=True)
            raise
        finally:
            if started_here:
                ray.shutdown()
