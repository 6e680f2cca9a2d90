"""The benchmark: the cost of one 1 ms step, bare and with the whole control loop, same scene, same run.

:func:`run_benchmark` presses the peg on the plate partly over the hole (the FSM's Approach), saves
the physics state, then times from that state:

- ``bare_step_us``: plain ``mj_step`` over the very same trajectory: the control step's torques,
  recorded in an identical untimed run, are replayed from the same state, so both timings see the
  same contacts (the mean active contacts of each timing are reported too);
- ``control_step_us``: the trial loop itself (:class:`~peg_search.trial.TrialRunner.tick`):
  sensing, the 50 Hz FSM's share, the impedance law with Pinocchio, logging, ``mj_step``, with the peg in contact: the spiral search, the costliest part of a sweep, sliding
  pressed on the plate.

It prints figures; it is never a timed test.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from peg_search.config import SceneConfig
from peg_search.trial import TrialConfig, TrialRunner

__all__ = ["run_benchmark"]


def run_benchmark(steps: int = 2000, repeats: int = 3, scene: SceneConfig | None = None) -> dict[str, Any]:
    """Time bare and full steps with the peg sliding pressed on the plate.

    Args:
        steps: 1 ms steps per timing [-].
        repeats: Timings per kind; the fastest is reported [-].
        scene: Scene to time; the default scene if None.

    Returns:
        ``bare_step_us``, ``control_step_us``, ``ratio`` (control / bare), ``rtf`` (simulated
        seconds per wall second of the control step), the mean active contacts in each timing, and
        the set-up.
    """
    config = TrialConfig(method="spiral", dr=0.010, theta=math.radians(30.0), scene=scene or SceneConfig())

    def pressed_runner() -> TrialRunner:
        runner = TrialRunner(config)  # deterministic: every runner reaches the same state
        while runner.fsm.state == "Approach" and not runner.tick():
            pass
        return runner

    # The trajectory once, untimed, recording the torques, so that bare mj_step can replay them.
    runner = pressed_runner()
    sim, law, per_tick = runner.sim, runner._law, runner.steps_per_tick
    pressed = sim.save_state()
    ticks = max(1, steps // per_tick)
    n_steps = ticks * per_tick
    controls: list[np.ndarray] = []

    def recording_law(q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
        law(q, dq, out)
        controls.append(out.copy())

    runner._law = recording_law
    for _ in range(ticks):
        runner.tick()
    torques = np.array(controls)

    # Timings interleaved (control, bare, control, ...) so that a change in the machine's load
    # weighs on both; the fastest of each is kept.
    control, bare, contact_counts, bare_counts = math.inf, math.inf, [], []
    for _ in range(repeats):
        runner = pressed_runner()
        start = time.perf_counter()
        for _ in range(ticks):
            if runner.tick():
                raise RuntimeError(f"the benchmark trial ended early: {runner.reason}")
            contact_counts.append(runner.sim.n_contacts)
        control = min(control, (time.perf_counter() - start) / n_steps)
        state = runner.fsm.state
        sim.restore_state(pressed)
        start = time.perf_counter()
        for k in range(ticks):
            sim.step_bare(per_tick, torques[k * per_tick : (k + 1) * per_tick])
            bare_counts.append(sim.n_contacts)
        bare = min(bare, (time.perf_counter() - start) / n_steps)
    return {
        "bare_step_us": bare * 1e6,
        "control_step_us": control * 1e6,
        "ratio": control / bare,
        "rtf": sim.timestep / control,
        "contacts_control": sum(contact_counts) / len(contact_counts),
        "contacts_bare": sum(bare_counts) / len(bare_counts),
        "steps": n_steps,
        "n_segments": config.scene.n_segments,
        "state_at_end": state,
    }


def run_throughput(trials: int = 8, worker_counts: tuple[int, ...] = (1, 2)) -> dict[str, float]:
    """Sweep throughput in trials per minute, for tilt and spiral, for each worker count.

    Each measurement is a real :func:`~peg_search.sweep.run_sweep` (process start-up, store and logs
    included) of the same ``trials`` displacements spread over the paper's grid, into a temporary
    folder.

    Returns:
        ``{method}_trials_per_min_{n}w`` for each method and worker count, and the scaling
        ``{method}_scaling_{n}w`` relative to one worker.
    """
    import tempfile
    from pathlib import Path

    from peg_search.sweep import SweepConfig, run_sweep

    figures: dict[str, float] = {}
    for method in ("tilt", "spiral"):
        for workers in worker_counts:
            config = SweepConfig(methods=(method,), radii=trials, angles=1, workers=workers)
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                run_sweep(config, Path(tmp) / "sweep").close()
                elapsed = time.perf_counter() - start
            figures[f"{method}_trials_per_min_{workers}w"] = 60.0 * trials / elapsed
        base = figures[f"{method}_trials_per_min_{worker_counts[0]}w"]
        for workers in worker_counts[1:]:
            figures[f"{method}_scaling_{workers}w"] = figures[f"{method}_trials_per_min_{workers}w"] / base
    return figures
