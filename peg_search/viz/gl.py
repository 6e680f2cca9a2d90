"""The OpenGL platform of an offscreen renderer, chosen when one is created, never at import.

MuJoCo reads ``MUJOCO_GL`` once, when it is imported, and picks GLFW unless told otherwise; GLFW
needs a display. peg-search imports MuJoCo to simulate long before it renders, and sets nothing
then. When a renderer is made, :func:`offscreen_renderer` picks the platform:

- ``MUJOCO_GL`` set by the user: that one, as MuJoCo chose it.
- Linux without a display (no ``DISPLAY`` or ``WAYLAND_DISPLAY``): EGL (headless GPUs and Mesa's
  software EGL both provide it); ``MUJOCO_GL=osmesa`` works too, if set by hand.
- Anywhere else (a Linux desktop, macOS, Windows): the platform's default, as MuJoCo chose it.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

import mujoco

__all__ = ["gl_platform", "offscreen_renderer"]


def gl_platform(system: str | None = None, environ: Mapping[str, str] | None = None) -> str | None:
    """The platform peg-search picks for a renderer, or None to keep MuJoCo's own choice.

    Args:
        system: The operating system as :func:`platform.system` names it (default: this one's).
        environ: The environment (default: this process's).
    """
    system = platform.system() if system is None else system
    env = os.environ if environ is None else environ
    if env.get("MUJOCO_GL"):
        return None
    if system == "Linux" and not (env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")):
        return "egl"
    return None


@contextmanager
def _gl_context(name: str | None) -> Iterator[None]:
    """MuJoCo's renderer builds its context from ``name``'s class while inside (restored after)."""
    if name is None:
        yield
        return
    from mujoco.rendering.classic import gl_context  # where MuJoCo's Renderer looks the class up

    if name == "egl":
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # what mujoco.egl itself sets on import
        from mujoco.egl import GLContext
    else:  # pragma: no cover - gl_platform picks EGL only
        raise ValueError(name)
    chosen = getattr(gl_context, "GLContext", None)
    gl_context.GLContext = GLContext
    try:
        yield
    finally:
        gl_context.GLContext = chosen


def offscreen_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A MuJoCo renderer of ``height`` x ``width`` pixels on the platform :func:`gl_platform` picks."""
    with _gl_context(gl_platform()):
        return mujoco.Renderer(model, height, width)
