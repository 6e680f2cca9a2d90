"""A good citizen of the process: importing peg-search changes nothing, and rendering picks its
OpenGL platform only when a renderer is made, only where that platform supports it."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from peg_search.numeric import NUMERIC_ENVIRONMENT, spawned_worker_setup
from peg_search.viz.gl import gl_platform

#: What an import must leave alone, unset in the interpreter that checks it.
WATCHED = ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM", *NUMERIC_ENVIRONMENT)

EVERY_MODULE = """
import os, pkgutil, importlib
try:  # Gymnasium sets PYGAME_HIDE_SUPPORT_PROMPT on its own import: what peg_search does is checked
    import gymnasium
except ModuleNotFoundError:
    pass
import matplotlib
before = dict(os.environ), matplotlib.get_backend()  # MPLBACKEND=svg: any choice would show
import peg_search, peg_search.cli, peg_search.experiment.trial
for info in pkgutil.walk_packages(peg_search.__path__, "peg_search."):
    try:
        importlib.import_module(info.name)
    except ModuleNotFoundError as exc:  # a module of an optional extra that is not installed
        if exc.name not in ("gymnasium", "ray", "stable_baselines3"):
            raise
environ, backend = before
changed = {k for k in set(environ) | set(os.environ) if environ.get(k) != os.environ.get(k)}
assert not changed, changed
assert matplotlib.get_backend() == backend, (backend, matplotlib.get_backend())
print(len(list(pkgutil.walk_packages(peg_search.__path__, "peg_search."))))
"""

#: macOS as MuJoCo sees it (``platform.system()``), without a display: MuJoCo refuses
#: ``MUJOCO_GL=egl`` there, so a package that set it on import could not even import MuJoCo.
MACOS = """
import platform, os
platform.system = lambda: "Darwin"
import peg_search, peg_search.cli
from peg_search.experiment.trial import TrialConfig, run_trial
from peg_search.viz.gl import gl_platform
result = run_trial(TrialConfig(time_limit=0.3))
assert "MUJOCO_GL" not in os.environ and gl_platform() is None
print(result.outcome, round(result.sim_time_s, 2))
"""


def _fresh_python(code: str, **extra: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in WATCHED} | extra
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False)


def test_importing_every_module_leaves_the_environment_alone():
    done = _fresh_python(EVERY_MODULE, MPLBACKEND="svg")
    assert done.returncode == 0, done.stderr
    assert int(done.stdout.strip()) > 40  # every module was walked, not just the package


def test_a_trial_runs_on_an_emulated_mac_without_a_display():
    done = _fresh_python(MACOS)
    assert done.returncode == 0, done.stderr
    outcome, sim_time = done.stdout.split()
    assert outcome == "timeout" and float(sim_time) == pytest.approx(0.3, abs=0.03)


@pytest.mark.parametrize(
    ("system", "environ", "chosen"),
    [
        ("Linux", {}, "egl"),  # headless Linux: EGL
        ("Linux", {"DISPLAY": ":0"}, None),  # a desktop: MuJoCo's default (GLFW)
        ("Linux", {"WAYLAND_DISPLAY": "wayland-0"}, None),
        ("Linux", {"MUJOCO_GL": "osmesa"}, None),  # the user's choice stands
        ("Darwin", {}, None),  # macOS's native context
        ("Windows", {}, None),
    ],
)
def test_the_gl_platform_is_egl_only_on_a_headless_linux(system, environ, chosen):
    assert gl_platform(system, environ) == chosen


def test_a_spawned_worker_pins_the_kernels_before_numpy_loads():
    """The local pool's initializer, as a spawned worker finds it: importing it loads no NumPy."""
    done = _fresh_python(
        "import os, sys\nfrom peg_search.worker_process import worker_setup\nworker_setup(os.getppid())\n"
        "print(os.environ.get('OPENBLAS_CORETYPE'), 'numpy' in sys.modules)"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [NUMERIC_ENVIRONMENT["OPENBLAS_CORETYPE"], "False"]


def test_a_forked_worker_with_numpy_loaded_is_left_as_it_is(monkeypatch):
    """numpy is loaded in this process: the initializer must not pretend to change its kernels."""
    monkeypatch.delenv("OPENBLAS_CORETYPE", raising=False)
    assert "numpy" in sys.modules
    spawned_worker_setup()
    assert "OPENBLAS_CORETYPE" not in os.environ
