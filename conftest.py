"""Loaded before tests/conftest.py: peg_search fixes NumPy's kernels on import, before NumPy loads."""

import peg_search  # noqa: F401
