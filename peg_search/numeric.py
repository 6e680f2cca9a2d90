"""The numeric environment: the same floating-point sums on every x86-64 CPU, where peg-search owns the process.

OpenBLAS and NumPy choose their kernels by the CPU they start on, and OpenBLAS's AVX-512 and AVX2
kernels sum in different orders: the same trial then differs in its last bits on two machines,
which contact can grow into a different tick. :data:`NUMERIC_ENVIRONMENT` pins the AVX2 kernels,
which every x86-64 CPU with AVX2 runs. Both variables are read once, when NumPy is first imported,
so they must be set before that.

Importing peg_search sets nothing. The environment is applied where peg-search owns the process:
the ``peg-search`` command (:func:`peg_search.cli.run`), the local backend's spawned worker
processes, Ray's workers, and the test suite (its ``conftest.py``). A Python user who wants stored
rows to the bit calls :func:`apply_numeric_environment` before anything imports NumPy (or sets the
two variables in the shell). Every stored row records :func:`fingerprint`, the kernels it was
computed with, so a comparison knows whether bits can agree.

This module imports nothing that loads NumPy at import time.
"""

from __future__ import annotations

import os
import platform
import sys
import warnings
from collections.abc import MutableMapping

__all__ = [
    "NUMERIC_ENVIRONMENT",
    "apply_numeric_environment",
    "cpu_model",
    "fingerprint",
    "spawned_worker_setup",
]

#: The variables and values that pin the kernels (read by OpenBLAS and NumPy at NumPy's import).
NUMERIC_ENVIRONMENT: dict[str, str] = {
    "OPENBLAS_CORETYPE": "Haswell",
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
}


def apply_numeric_environment(environ: MutableMapping[str, str] | None = None) -> None:
    """Set :data:`NUMERIC_ENVIRONMENT` in ``environ`` (default ``os.environ``), keeping values already set.

    Call it before NumPy is imported; afterwards it still sets the variables (for child processes)
    but warns that this process's kernels are the ones its CPU chose.
    """
    env = os.environ if environ is None else environ
    if (
        environ is None
        and "numpy" in sys.modules
        and any(env.get(k) != v for k, v in NUMERIC_ENVIRONMENT.items())
    ):
        warnings.warn(
            "numpy was imported before the numeric environment was applied, so its kernels are the ones "
            "this CPU chose: trials may differ in the last digits from stored ones",
            stacklevel=2,
        )
    for name, value in NUMERIC_ENVIRONMENT.items():
        env.setdefault(name, value)


def spawned_worker_setup() -> None:
    """A worker process's initializer: the numeric environment, if NumPy is not loaded yet.

    A spawned worker starts without NumPy, so the variables take effect; a forked one has its
    parent's NumPy already and is left as it is (its rows' :func:`fingerprint` says which kernels
    it ran).
    """
    if "numpy" not in sys.modules:
        apply_numeric_environment()


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else the platform's word) [-]."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def fingerprint() -> dict[str, str]:
    """What decides a trial's last bits besides the versions: the CPU and the kernels in use.

    ``blas_core`` is the kernel OpenBLAS runs (threadpoolctl's ``architecture``: ``Haswell``,
    ``SkylakeX``, ...), or the BLAS library's name where it reports none; ``npy_cpu_features``
    the NumPy dispatch setting this process was started with.
    """
    import numpy  # noqa: F401  (threadpoolctl sees only the libraries already loaded)
    from threadpoolctl import threadpool_info

    blas = [info for info in threadpool_info() if info.get("user_api") == "blas"]
    core = ",".join(sorted({str(b.get("architecture") or b.get("internal_api")) for b in blas})) or "none"
    return {
        "cpu": cpu_model(),
        "blas_core": core,
        "npy_cpu_features": os.environ.get("NPY_DISABLE_CPU_FEATURES", ""),
    }
