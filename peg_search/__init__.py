"""peg-search: POMDP-guided active force-based search for robotic insertion, in MuJoCo + Pinocchio."""

import os as _os
import sys as _sys
import warnings as _warnings

# MuJoCo picks its OpenGL platform when it is first imported: without a display, offscreen EGL.
if not _os.environ.get("DISPLAY"):
    _os.environ.setdefault("MUJOCO_GL", "egl")

#: The arithmetic a trial depends on, fixed across CPUs (docs/results.md, "The same bits on
#: every machine"). OpenBLAS and NumPy choose their kernels by the CPU they start on, and OpenBLAS's
#: AVX-512 and AVX2 kernels sum in different orders: the same trial then differs in its last bits
#: on an Intel and an AMD machine, which contact can grow to a different tick. These pin the AVX2
#: kernels, which every x86-64 CPU with AVX2 runs; both are read once, when NumPy is first
#: imported, and a value set beforehand is kept.
NUMERIC_ENVIRONMENT = {
    "OPENBLAS_CORETYPE": "Haswell",
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
}

if "numpy" in _sys.modules and any(_os.environ.get(k) != v for k, v in NUMERIC_ENVIRONMENT.items()):
    _warnings.warn(
        "numpy was imported before peg_search, so its kernels are the ones this CPU chose: trials may "
        "differ in the last digits from stored ones (import peg_search first)",
        stacklevel=2,
    )
for _name, _value in NUMERIC_ENVIRONMENT.items():
    _os.environ.setdefault(_name, _value)

__version__ = "0.1.0"
