"""Loaded before tests/conftest.py: the suite pins NumPy's kernels before NumPy loads.

The test suite owns its process, as the ``peg-search`` command owns its own, so it applies the
numeric environment (:mod:`peg_search.numeric`) that the stored rows were computed with.
"""

import os

from peg_search.numeric import apply_numeric_environment

apply_numeric_environment()
os.environ.setdefault("MPLBACKEND", "Agg")  # figures to files, as the command draws them
