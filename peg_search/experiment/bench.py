"""The benchmark: the cost of one 1 ms step, bare and with the whole control loop, same scene, same run.

:func:`run_benchmark` presses the peg on the plate partly over the hole (the FSM's Approach), saves
the physics state, then times from that state:

- ``bare_step_us``: plain ``mj_step`` over the very same trajectory: the control step's torques,
  recorded in an identical untimed run, are replayed from the same state, so both timings see the
  same contacts (the mean active contacts of each timing are reported too);
- ``control_step_us``: the trial loop itself (:class:`~peg_search.experiment.trial.TrialRunner.tick`):
  sensing, the 50 Hz FSM's share, the impedance law with Pinocchio, logging, ``mj_step``, with the
  peg in contact: the spiral search, the costliest part of a sweep, sliding pressed on the plate.

:func:`run_benchmark` with ``profile`` splits the control step into its parts on the same
trajectory, in the same repeats. It prints figures; it is never a timed test.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from peg_search.control.sensing import SensorNoise
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.trial import TrialConfig, TrialRunner
from peg_search.sim.config import SceneConfig

__all__ = ["run_benchmark", "run_throughput"]


class _Recording(NamedTuple):
    """One untimed run of the benchmark's trajectory, to replay and to time against."""

    pressed_runner: Callable[[], TrialRunner]
    runner: TrialRunner  # after the recorded ticks
    pressed_state: np.ndarray
    torques: np.ndarray  # (n_steps, 7)
    states: list[tuple[np.ndarray, np.ndarray]]  # (q, dq) the law saw at each step
    ticks: int


def _record(
    steps: int,
    scene: SceneConfig | None,
    conditions: Conditions | None = None,
    noise: SensorNoise | None = None,
) -> _Recording:
    """Press the peg (a spiral trial's Approach), then run ``steps`` recording the law's in and out."""
    config = TrialConfig(
        method="spiral", dr=0.010, theta=math.radians(30.0), scene=scene or SceneConfig(),
        conditions=conditions or Conditions(), noise=noise or SensorNoise(),
    )  # fmt: skip

    def pressed_runner() -> TrialRunner:
        runner = TrialRunner(config)  # deterministic: every runner reaches the same state
        while runner.fsm.state == "Approach" and not runner.tick():
            pass
        return runner

    runner = pressed_runner()
    pressed = runner.sim.save_state()
    law = runner._law
    torques: list[np.ndarray] = []
    states: list[tuple[np.ndarray, np.ndarray]] = []

    def recording_law(q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
        law(q, dq, out)
        torques.append(out.copy())
        states.append((q.copy(), dq.copy()))

    runner._law = recording_law
    ticks = max(1, steps // runner.steps_per_tick)
    for _ in range(ticks):
        if runner.tick():
            raise RuntimeError(f"the benchmark trial ended early: {runner.reason}")
    return _Recording(pressed_runner, runner, pressed, np.array(torques), states, ticks)


def _time_ticks(runner: TrialRunner, ticks: int) -> tuple[float, list[int]]:
    """Wall time of ``ticks`` trial ticks [s] and the active contacts after each."""
    contacts = []
    start = time.perf_counter()
    for _ in range(ticks):
        if runner.tick():
            raise RuntimeError(f"the benchmark trial ended early: {runner.reason}")
        contacts.append(runner.sim.n_contacts)
    return time.perf_counter() - start, contacts


def _time_bare(rec: _Recording) -> tuple[float, list[int]]:
    """Wall time of plain ``mj_step`` replaying the recorded torques from the pressed state [s]."""
    sim, per_tick = rec.runner.sim, rec.runner.steps_per_tick
    sim.restore_state(rec.pressed_state)
    contacts = []
    start = time.perf_counter()
    for k in range(rec.ticks):
        sim.step_bare(per_tick, rec.torques[k * per_tick : (k + 1) * per_tick])
        contacts.append(sim.n_contacts)
    return time.perf_counter() - start, contacts


def _replaying_law(torques: np.ndarray) -> Callable[[np.ndarray, np.ndarray, np.ndarray], None]:
    """A law that ignores its input and plays back recorded torques, one row per step."""
    replay = iter(torques)

    def law(q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
        out[:] = next(replay)

    return law


def run_benchmark(
    steps: int = 2000,
    repeats: int = 3,
    scene: SceneConfig | None = None,
    profile: bool = False,
    conditions: Conditions | None = None,
    noise: SensorNoise | None = None,
) -> dict[str, Any]:
    """Time bare and full steps with the peg sliding pressed on the plate.

    Timings are interleaved (control, bare, control, ...) so that a change in the machine's load
    weighs on both; the fastest of each counts.

    Args:
        steps: 1 ms steps per timing [-].
        repeats: Timings per kind; the fastest is reported [-].
        scene: Scene to time; the default scene if None.
        profile: Also split the control step into its parts, in the same repeats, per 1 ms step
            [us]:

            - ``profile_loop_without_law_us``: the trial loop with the law replaced by a replay of
              its recorded torques (the FSM's share, sensing, logging, the divergence check,
              ``mj_step``);
            - ``profile_law_in_loop_us``: the control step minus the loop without the law: the law
              as it costs inside the loop (its caches shared with MuJoCo's);
            - ``profile_law_alone_us``: the law over the recorded states, alone (warm caches), and
              its parts ``profile_pinocchio_us``
              (:meth:`~peg_search.control.dynamics.Dynamics.peg_terms`) and ``profile_kernel_us`` (the
              compiled arithmetic, {P}'s pose and Jacobian included, its call included);
            - ``profile_fsm_tick_us``: one 50 Hz FSM update (per tick, not per step).
        conditions: Reality conditions of the timed trial (joint friction, the momentum observer,
            ...); the ideal world if None. The bare step replays on the same model (with its
            friction rows).
        noise: Sensor noise of the timed trial (a preset's); none if None.

    Returns:
        ``bare_step_us``, ``control_step_us``, ``ratio`` (control / bare), ``rtf`` (simulated
        seconds per wall second of the control step), the mean active contacts in each timing, the
        set-up, and with ``profile`` the parts above.
    """
    rec = _record(steps, scene, conditions, noise)
    n_steps = len(rec.torques)
    best: dict[str, float] = {}

    def keep(name: str, seconds: float, count: int = n_steps) -> None:
        best[name] = min(best.get(name, math.inf), seconds / count * 1e6)

    contact_counts: list[int] = []
    bare_counts: list[int] = []
    for _ in range(repeats):
        runner = rec.pressed_runner()
        elapsed, counts = _time_ticks(runner, rec.ticks)
        keep("control_step_us", elapsed)
        state = runner.fsm.state
        contact_counts += counts
        elapsed, counts = _time_bare(rec)
        keep("bare_step_us", elapsed)
        bare_counts += counts
        if profile:
            _profile_parts(rec, keep)
    control, bare = best.pop("control_step_us"), best.pop("bare_step_us")
    figures: dict[str, Any] = {
        "bare_step_us": bare,
        "control_step_us": control,
        "ratio": control / bare,
        "rtf": rec.runner.sim.timestep / (control * 1e-6),
        "contacts_control": sum(contact_counts) / len(contact_counts),
        "contacts_bare": sum(bare_counts) / len(bare_counts),
        "steps": n_steps,
        "n_segments": rec.runner.config.scene.n_segments,
        "robot": rec.runner.config.scene.robot,
        "state_at_end": state,
    }
    if profile:
        best["profile_law_in_loop_us"] = control - best["profile_loop_without_law_us"]
    return figures | best


def _profile_parts(rec: _Recording, keep: Callable[..., None]) -> None:
    """One repeat of the profile's timings (see :func:`run_benchmark`), each given to ``keep``."""
    from peg_search.control._kernel import law_kernel

    n_steps = len(rec.torques)
    controller = rec.runner.rig.controller
    dynamics = controller.dynamics
    runner = rec.pressed_runner()
    runner._law = _replaying_law(rec.torques)
    keep("profile_loop_without_law_us", _time_ticks(runner, rec.ticks)[0])
    out = np.empty(7)
    start = time.perf_counter()
    for q, dq in rec.states:
        controller.write_torque(q, dq, out)
    keep("profile_law_alone_us", time.perf_counter() - start)
    start = time.perf_counter()
    for q, dq in rec.states:
        dynamics.peg_terms(q, dq)
    keep("profile_pinocchio_us", time.perf_counter() - start)
    q, dq = rec.states[-1]
    terms = dynamics.peg_terms(q, dq)
    params, work = controller._params, controller._work
    start = time.perf_counter()
    for _ in range(n_steps):
        law_kernel(q, dq, *terms, params, work, out)
    keep("profile_kernel_us", time.perf_counter() - start)
    fsm, observation = runner.fsm, runner.sim.observe()
    start = time.perf_counter()
    for _ in range(rec.ticks):
        fsm.update(observation)  # the same instant again: the search's state does not change
    keep("profile_fsm_tick_us", time.perf_counter() - start, rec.ticks)


#: Tilt trials last about a tenth of spiral ones: the tilt figures time this many times more trials.
TILT_TRIALS_FACTOR = 8


def run_throughput(
    trials: int = 8,
    worker_counts: tuple[int, ...] = (1, 2),
    time_limit: float = 150.0,
    scene: SceneConfig | None = None,
) -> dict[str, float]:
    """Sweep throughput in trials per minute, for tilt and spiral, for each worker count.

    Each measurement is a real :func:`~peg_search.experiment.sweep.run_sweep` (process start-up, store and logs
    included) of displacements spread over the paper's grid's radii, into a temporary folder:
    ``trials`` spiral trials, and :data:`TILT_TRIALS_FACTOR` times as many of the far shorter tilt
    trials, so that start-up and the last trial running alone weigh alike on both.

    Args:
        trials: Spiral trials per measurement [-].
        worker_counts: Worker processes of each measurement, the first the reference [-].
        time_limit: Each trial's time limit [s] (the sweep's default; shorter only for tests).
        scene: The scene of every trial (its robot included); the default scene if None.

    Returns:
        ``{method}_trials_per_min_{n}w`` for each method and worker count, and the scaling
        ``{method}_scaling_{n}w`` relative to the first worker count.
    """
    import tempfile
    from pathlib import Path

    from peg_search.experiment.sweep import SweepConfig, run_sweep

    figures: dict[str, float] = {}
    for method, n in (("tilt", TILT_TRIALS_FACTOR * trials), ("spiral", trials)):
        for workers in worker_counts:
            config = SweepConfig(
                methods=(method,), radii=n, angles=1, workers=workers, time_limit=time_limit,
                scene=scene or SceneConfig(),
            )  # fmt: skip
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                store = run_sweep(config, Path(tmp) / "sweep")
                elapsed = time.perf_counter() - start
                done = len(store.rows())
                store.close()
            if done != n:
                raise RuntimeError(f"the throughput sweep stored {done} of {n} {method} trials")
            figures[f"{method}_trials_per_min_{workers}w"] = 60.0 * n / elapsed
        base = figures[f"{method}_trials_per_min_{worker_counts[0]}w"]
        for workers in worker_counts[1:]:
            figures[f"{method}_scaling_{workers}w"] = figures[f"{method}_trials_per_min_{workers}w"] / base
    return figures
