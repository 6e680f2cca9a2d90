"""The ``peg-search`` command line: flags in the paper's units mapped onto the library's configs.

Importing this package loads nothing: :func:`run`, the console script, applies the numeric
environment (:mod:`peg_search.numeric`) in the process the command owns before NumPy loads, then
runs the app; ``main`` and ``make_app`` are loaded on first use.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING, Any

from peg_search.numeric import apply_numeric_environment

if TYPE_CHECKING:
    from peg_search.cli.app import main, make_app

__all__ = ["main", "make_app", "run"]


def run() -> None:
    """Console-script entry point: the numeric environment, then :func:`~peg_search.cli.app.main`.

    The command draws its figures to files only, so it also takes Matplotlib's file backend
    (``MPLBACKEND=Agg``, unless set); importing the package chooses none.
    """
    apply_numeric_environment()
    os.environ.setdefault("MPLBACKEND", "Agg")
    from peg_search.cli.app import main

    sys.exit(main())


def __getattr__(name: str) -> Any:
    if name in ("main", "make_app"):
        from peg_search.cli import app

        return getattr(app, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
