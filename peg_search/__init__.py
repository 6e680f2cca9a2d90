"""peg-search: POMDP-guided active force-based search for robotic insertion, in MuJoCo + Pinocchio."""

import os as _os

# MuJoCo picks its OpenGL platform when it is first imported: without a display, offscreen EGL.
if not _os.environ.get("DISPLAY"):
    _os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
