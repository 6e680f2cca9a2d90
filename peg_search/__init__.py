"""peg-search: POMDP-guided active force-based search for robotic insertion, in MuJoCo + Pinocchio.

Importing the package changes nothing in the process: no environment variable, no library state.
The numeric environment that makes stored rows bit-identical across CPUs is applied where
peg-search owns the process (:mod:`peg_search.numeric`).
"""

from peg_search.numeric import NUMERIC_ENVIRONMENT, apply_numeric_environment

__all__ = ["NUMERIC_ENVIRONMENT", "__version__", "apply_numeric_environment"]

__version__ = "0.1.0"
