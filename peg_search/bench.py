"""The benchmark: the cost of one 1 ms step, bare and with the whole control loop, same scene, same run.

:func:`run_benchmark` presses the peg on the plate partly over the hole (the FSM's Approach), saves
the physics state, then times from that state:

- ``bare_step_us``: plain ``mj_step`` with the last torques held;
- ``control_step_us``: the trial loop itself (:class:`~peg_search.trial.TrialRunner.tick`):
  sensing, the 50 Hz FSM's share, the impedance law with Pinocchio, logging, ``mj_step1`` /
  ``mj_step2``, with the peg in contact (the FSM is in its search).

It prints figures; it is never a timed test.
"""

from __future__ import annotations

import math
import time
from typing import Any

from peg_search.config import SceneConfig
from peg_search.trial import TrialConfig, TrialRunner

__all__ = ["run_benchmark"]


def run_benchmark(steps: int = 2000, repeats: int = 3, scene: SceneConfig | None = None) -> dict[str, Any]:
    """Time bare and full steps with the peg pressed on the plate.

    Args:
        steps: 1 ms steps per timing [-].
        repeats: Timings per kind; the fastest is reported [-].
        scene: Scene to time; the default scene if None.

    Returns:
        ``bare_step_us``, ``control_step_us``, ``ratio`` (control / bare), ``rtf`` (simulated
        seconds per wall second of the control step), ``contacts`` (mean active contacts while the
        control step was timed), ``contacts_at_press`` (where the bare timing starts), and the set-up.
    """
    config = TrialConfig(method="tilt", dr=0.010, theta=math.radians(30.0), scene=scene or SceneConfig())
    control, contact_counts = math.inf, []
    for _ in range(repeats):  # a fresh, identical trial each time, timed from the moment of contact
        runner = TrialRunner(config)
        while runner.fsm.state == "Approach" and not runner.tick():
            pass
        sim = runner.sim
        pressed = sim.save_state()
        ticks = max(1, steps // runner.steps_per_tick)
        n_steps = ticks * runner.steps_per_tick
        start = time.perf_counter()
        for _ in range(ticks):
            if runner.tick():
                raise RuntimeError(f"the benchmark trial ended early: {runner.reason}")
            contact_counts.append(sim.n_contacts)
        control = min(control, (time.perf_counter() - start) / n_steps)
    state = runner.fsm.state
    bare, bare_contacts = math.inf, sim.n_contacts
    for _ in range(repeats):
        sim.restore_state(pressed)
        bare_contacts = sim.n_contacts
        start = time.perf_counter()
        sim.step_bare(n_steps)
        bare = min(bare, (time.perf_counter() - start) / n_steps)
    return {
        "bare_step_us": bare * 1e6,
        "control_step_us": control * 1e6,
        "ratio": control / bare,
        "rtf": sim.timestep / control,
        "contacts": sum(contact_counts) / len(contact_counts),
        "contacts_at_press": bare_contacts,
        "steps": n_steps,
        "n_segments": config.scene.n_segments,
        "state_at_end": state,
    }
