"""Measure the figures quoted in ``docs/belief.md`` with the project's own code.

Run from the repository root, all sections (a few minutes on one core) or some of them::

    python docs/belief_figures.py
    python docs/belief_figures.py push move

Sections: push (time to a confirmed tilt against s, for three ramps), move (the Move's line keeping
against speed), likelihood (the fitted tilt line against the model), cost (the strategy's time per
tick), shape-cost and shape-likelihood (the same two on the square and rectangular pegs), loop
(the trial loop against bare ``mj_step``), tilts (what a confirmed tilt looks like, ideal and
under the realistic preset), calibration (how often b's credible regions hold the truth, and
the tilt line's z-scores, on a calibration set of draws of its own), ablation (each component off
in turn, under the realistic preset, on held-out draws), push-order (the greedy push order against a
one-step lookahead, on the geometric model). The full sweeps of ``docs/belief.md`` are
``peg-search sweep`` commands; they are not repeated here. The trials are
:class:`peg_search.experiment.trial.TrialRunner` with default settings unless the line says
otherwise; the truth (the hole's position) is read only here, to score what the strategy did.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from peg_search.control.dynamics import ControllerModel
from peg_search.experiment.bench import run_benchmark
from peg_search.experiment.conditions import Conditions, preset
from peg_search.experiment.displacements import Displacement, random_displacements
from peg_search.experiment.sweep import PAPER_DR_RANGE_MM
from peg_search.experiment.trial import TrialConfig, TrialRunner, run_trial
from peg_search.sim.config import SceneConfig, WorldConditions
from peg_search.strategies import BeliefConfig, BeliefSearch
from peg_search.strategies.belief_model import (
    MoveObservation,
    PushObservation,
    chord_offset,
    tilt_probability,
)
from peg_search.strategies.belief_move import MoveTuning
from peg_search.strategies.polygon_model import PolygonPushObservation, support_chord
from peg_search.strategies.tilt_detector import PushTuning

R_PEG, R_HOLE = 0.010, 0.0105


def _first_push(config: TrialConfig) -> tuple[TrialRunner, Any, np.ndarray]:
    """Run a trial up to its first push's observation; also the true v at its reference [m].

    The observation is a :class:`PushObservation`, or for a square or rectangular peg a
    :class:`PolygonPushObservation`.
    """
    runner = TrialRunner(config)
    strategy = runner.strategy
    assert isinstance(strategy, BeliefSearch)
    while not (strategy.belief is not None and strategy.belief.observations) and not runner.done:
        runner.tick()
    assert strategy.belief is not None
    observation = strategy.belief.observations[0]
    assert isinstance(observation, PushObservation | PolygonPushObservation)
    hole = np.array(config.scene.hole_position[:2])
    return runner, observation, hole - observation.peg_centre_xy_in_world


def _past_chord(v: np.ndarray, angle: float) -> float:
    """s: how far the rim point at ``angle`` lies past the chord of v [m]."""
    d = float(np.linalg.norm(v))
    return R_PEG * math.cos(angle - math.atan2(v[1], v[0])) - float(chord_offset(np.array(d), R_PEG, R_HOLE))


def push() -> None:
    """Time from the end of the seat to a confirmed o_t, against s, for ramps of 0.1, 0.2, 0.3 s."""
    confirmed: dict[str, float] = {}
    detect = BeliefSearch._detect

    def spy(self: BeliefSearch, p: Any, t: float, kin: Any, rim: np.ndarray) -> None:
        was = p.tilted
        detect(self, p, t, kin, rim)
        confirmed["max"] = max(confirmed.get("max", 0.0), p.filtered)
        if p.tilted and not was:
            confirmed["t"] = t

    BeliefSearch._detect = spy  # type: ignore[method-assign]
    rng = np.random.default_rng(5)
    cases = [(rng.uniform(6.67, 15), rng.uniform(-180, 180)) for _ in range(12)]
    bins = [(-20, 0), (0, 0.5), (0.5, 1), (1, 1.5), (1.5, 2), (2, 3), (3, 5), (5, 8)]
    try:
        for ramp in (0.1, 0.2, 0.3):
            rows = []
            for dr, theta in cases:
                for offset in (0.0, 20.0, 35.0, 50.0):
                    confirmed.clear()
                    strategy = BeliefConfig(ramp_time=ramp, hold_time=1.5, n_angles=1, max_probes=1,
                                            first_angle=math.radians(theta + offset),
                                            push=PushTuning(release_tilt=0.0, fit_offset_target=1.0))  # fmt: skip
                    config = TrialConfig(
                        method="belief", dr=dr * 1e-3, theta=math.radians(theta), strategy=strategy
                    )
                    _, observation, v = _first_push(config)
                    s = _past_chord(v, observation.angle)
                    rows.append(
                        (s * 1e3, confirmed.get("t", math.nan), math.degrees(confirmed.get("max", 0.0)))
                    )
            a = np.array(rows)
            print(f"push: ramp {ramp} s")
            for low, high in bins:
                m = (a[:, 0] >= low) & (a[:, 0] < high)
                if not m.any():
                    continue
                t = a[m, 1]
                seen = np.isfinite(t)
                timing = f"{np.nanmean(t):.2f} / {np.nanmax(t):.2f} s" if seen.any() else "never"
                quiet = f", filtered tilt <= {a[m][~seen, 2].max():.3f} deg" if (~seen).any() else ""
                print(
                    f"  s in [{low}, {high}) mm: n={m.sum()}, confirmed {seen.sum()}: mean / max {timing}{quiet}"
                )
    finally:
        BeliefSearch._detect = detect  # type: ignore[method-assign]


def move() -> None:
    """The Move's largest distance from its line (before the stop), its time and misses, per profile."""
    deviation: list[float] = []
    moving = BeliefSearch._moving

    def spy(self: BeliefSearch, t: float, kin: Any) -> Any:
        m = self._move
        if m is not None and m.t_stopped is None:
            rel = kin.position_peg_in_world[:2] - m.start_xy
            if rel @ m.direction < m.stop - 0.0015:
                deviation.append(abs(rel @ np.array([-m.direction[1], m.direction[0]])))
        return moving(self, t, kin)

    BeliefSearch._moving = spy  # type: ignore[method-assign]
    rng = np.random.default_rng(9)
    cases = [(rng.uniform(6.67, 15), rng.uniform(-180, 180)) for _ in range(8)]
    try:
        for speed, accel in [(5, 0.1), (10, 0.1), (20, 0.1), (40, 0.3), (80, 1.0), (150, 3.0)]:
            ok, times, worst, move_time, misses = 0, [], 0.0, [], 0
            for dr, theta in cases:
                deviation.clear()
                strategy = BeliefConfig(move_speed=speed * 1e-3, move=MoveTuning(move_accel=accel))
                runner = TrialRunner(TrialConfig(method="belief", dr=dr * 1e-3, theta=math.radians(theta),
                                                 strategy=strategy))  # fmt: skip
                while not runner.tick():
                    pass
                result = runner.result()
                ok += result.metrics.success
                if result.metrics.search_time_s is not None:
                    times.append(result.metrics.search_time_s)
                worst = max([worst, *deviation])
                tl = result.log.timeline
                move_time.append(
                    sum(tl[i + 1][0] - tl[i][0] for i in range(len(tl) - 1) if tl[i][1] == "Move")
                )
                belief = runner.strategy.belief  # type: ignore[attr-defined]
                misses += sum(isinstance(o, MoveObservation) for o in belief.observations)
            print(f"move: {speed} mm/s, {accel} m/s^2: {ok}/{len(cases)}, mean T_s {np.mean(times):.2f} s, "
                  f"max deviation {worst * 1e6:.0f} um, mean Move {np.mean(move_time):.2f} s, misses {misses}")  # fmt: skip
    finally:
        BeliefSearch._moving = moving  # type: ignore[method-assign]


def likelihood() -> None:
    """The fitted tilt line of first pushes towards the hole against the two-circle chord."""
    rng = np.random.default_rng(11)
    config = BeliefConfig()
    rows = []
    for _ in range(16):
        dr, theta = rng.uniform(0.0067, 0.015), rng.uniform(-math.pi, math.pi)
        strategy = BeliefConfig(n_angles=1, first_angle=theta + rng.uniform(-0.5, 0.5), max_probes=1)
        _, observation, v = _first_push(TrialConfig(method="belief", dr=dr, theta=theta, strategy=strategy))
        if observation.line is None:
            print(f"likelihood: no tilt at s = {_past_chord(v, observation.angle) * 1e3:.2f} mm")
            continue
        sigma_angle, sigma_offset = observation.sigmas()
        d = float(np.linalg.norm(v))
        angle_error = math.remainder(math.atan2(v[1], v[0]) - observation.line.normal_angle, math.tau)
        offset_error = observation.line.offset - float(chord_offset(np.array(d), R_PEG, R_HOLE))
        rows.append((angle_error, offset_error, sigma_angle, sigma_offset))
    a = np.array(rows)
    bias = config.observation.offset_bias
    print(f"likelihood: n={len(a)}, angle error mean {math.degrees(a[:, 0].mean()):+.3f} deg, rms "
          f"{math.degrees(float(np.sqrt((a[:, 0] ** 2).mean()))):.3f}, max {math.degrees(abs(a[:, 0]).max()):.3f}; "
          f"offset error mean {a[:, 1].mean() * 1e3:+.3f} mm, rms {np.sqrt((a[:, 1] ** 2).mean()) * 1e3:.3f}, max "
          f"{abs(a[:, 1]).max() * 1e3:.3f}; largest |z| angle {np.max(abs(a[:, 0]) / a[:, 2]):.2f}, offset "
          f"{np.max(abs(a[:, 1] - bias) / a[:, 3]):.2f}")  # fmt: skip


CASES = [(10, 60), (15, 170), (6.67, -137), (12, 120)]


def _strategy_ms(config: TrialConfig) -> np.ndarray:
    """The strategy's own time (start and step) at each 50 Hz tick of one trial [ms].

    CPU time of this thread (``time.thread_time``), so that other jobs sharing the machine do not
    count.
    """
    runner = TrialRunner(config)
    strategy = runner.strategy
    seconds: list[float] = []

    def timed(f: Callable[..., Any]) -> Callable[..., Any]:
        def g(*args: Any) -> Any:
            t0 = time.thread_time()
            out = f(*args)
            seconds.append(time.thread_time() - t0)
            return out

        return g

    strategy.step = timed(strategy.step)  # type: ignore[method-assign]
    strategy.start = timed(strategy.start)  # type: ignore[method-assign]
    while not runner.tick():
        pass
    return np.array(seconds) * 1e3


def _print_cost(label: str, ms: np.ndarray) -> None:
    print(f"cost: {label}: {len(ms)} ticks, mean {ms.mean():.3f} ms, "
          f"p99 {np.percentile(ms, 99):.2f} ms, max {ms.max():.2f} ms")  # fmt: skip


def cost() -> None:
    """The strategy's own time per 50 Hz tick (start and step), belief and tilt.

    Over 4 trials, and belief on 2 more under ``--preset realistic`` (where it goes back to the start).
    """
    for method in ("belief", "tilt"):
        for dr, theta in CASES:
            ms = _strategy_ms(TrialConfig(method=method, dr=dr * 1e-3, theta=math.radians(theta)))
            _print_cost(f"{method} dr={dr} theta={theta}", ms)
    realistic = preset("realistic")
    for dr, theta in ((6.67, 180.0), (15.0, 155.6)):
        config = TrialConfig(method="belief", dr=dr * 1e-3, theta=math.radians(theta),
                             conditions=realistic.conditions, noise=realistic.noise)  # fmt: skip
        _print_cost(f"belief, realistic, dr={dr} theta={theta}", _strategy_ms(config))


def shape_cost() -> None:
    """The belief search's time per tick on the 20 mm square and the 20 x 30 mm rectangle (``docs/shapes.md``)."""
    for shape, size in (("square", (0.020, 0.020)), ("rect", (0.020, 0.030))):
        scene = SceneConfig(peg_shape=shape, peg_size=size)
        for dr, theta in CASES:
            config = TrialConfig(method="belief", dr=dr * 1e-3, theta=math.radians(theta), scene=scene)
            _print_cost(f"belief {shape} dr={dr} theta={theta}", _strategy_ms(config))


def shape_likelihood() -> None:
    """The first push's fitted line on the square against the polygon model's chord, 12 displacements.

    The first push goes to the corner (+x, +y) (b_0 is symmetric), so the holes lie towards it:
    odd trials in the quadrant (an L, a diagonal chord), even ones along an axis (a strip).
    """
    rng = np.random.default_rng(0)
    scene = SceneConfig(peg_shape="square", peg_size=(0.020, 0.020))
    config = BeliefConfig(max_probes=1)
    for k in range(12):
        dr = rng.uniform(6.67, 15.0)
        if k % 2:
            theta = rng.uniform(0.05, 1.52)
        else:
            theta = rng.choice([0.0, math.pi / 2]) + rng.uniform(-0.002, 0.002)
        trial = TrialConfig(method="belief", dr=dr * 1e-3, theta=theta, scene=scene, strategy=config)
        _, observation, v = _first_push(trial)
        assert isinstance(observation, PolygonPushObservation)
        n_hat, offset, length = support_chord(observation.peg_footprint, observation.hole_footprint, v[None])
        line = observation.line
        if line is None:
            print(f"shape-likelihood: dr={dr:.2f} theta={math.degrees(theta):.1f}: no tilt")
            continue
        kind = "strip" if np.abs(n_hat[0]).min() < 1e-6 else "L"
        sigma_angle = math.hypot(line.angle_std, config.observation.angle_floor, config.yaw_std)
        sigma_offset = math.hypot(
            line.offset_std, config.observation.offset_floor, 0.5 * config.yaw_std * float(length[0])
        )
        angle_error = math.remainder(line.normal_angle - math.atan2(n_hat[0, 1], n_hat[0, 0]), math.tau)
        offset_error = line.offset - float(offset[0])
        print(f"shape-likelihood: dr={dr:.2f} theta={math.degrees(theta):.1f} {kind}: angle error "
              f"{math.degrees(angle_error):.2f} deg (z {angle_error / sigma_angle:.2f}), offset error "
              f"{offset_error * 1e3:.3f} mm (z {offset_error / sigma_offset:.2f})")  # fmt: skip


def loop() -> None:
    """The trial loop per 1 ms step while searching and over whole trials, against bare mj_step."""
    bench = run_benchmark()
    bare = bench["bare_step_us"]
    print(f"loop: bare mj_step {bare:.1f} us, spiral's control step {bench['control_step_us']:.1f} us")
    for method in ("belief", "tilt"):
        search = [0.0, 0]
        whole = [0.0, 0]
        for dr, theta in [*CASES, (8, -30), (13, 100)]:
            runner = TrialRunner(TrialConfig(method=method, dr=dr * 1e-3, theta=math.radians(theta)))
            steps = round(0.02 / runner.sim.timestep)
            done = False
            while not done:
                searching = runner.fsm.state not in ("Approach", "Insert", "Finish", "Fail", "Reset")
                t0 = time.perf_counter()
                done = runner.tick()
                dt = time.perf_counter() - t0
                whole[0] += dt
                whole[1] += steps
                if searching:
                    search[0] += dt
                    search[1] += steps
        s, w = search[0] / search[1] * 1e6, whole[0] / whole[1] * 1e6
        print(f"loop: {method}: searching {s:.1f} us/step ({s / bare:.2f}x bare), whole trials {w:.1f} us/step "
              f"({w / bare:.2f}x)")  # fmt: skip


def tilts() -> None:
    """Every confirmed tilt of the 3 x 12 grid, ideal and under ``--preset realistic``.

    For each: how far the face turned, how much of that the fit saw, the line's offset deviation.
    """
    for name in ("ideal", "realistic"):
        world = preset(name)
        records: list[tuple[float, float, float]] = []
        for dr in np.linspace(6.67, 15.0, 3):
            for theta in np.linspace(-180.0, 180.0, 12):
                config = TrialConfig(method="belief", dr=dr * 1e-3, theta=math.radians(theta),
                                     conditions=world.conditions, noise=world.noise)  # fmt: skip
                runner = TrialRunner(config)
                strategy = runner.strategy
                assert isinstance(strategy, BeliefSearch)
                end_push = strategy._end_push

                def recording(push: Any, t: float, rim: np.ndarray, end_push: Any = end_push, s: Any = strategy,
                              records: list[tuple[float, float, float]] = records) -> None:  # fmt: skip
                    if push.tilted:
                        line = s._fit(push)
                        records.append(
                            (math.degrees(push.peak), math.degrees(line.tilt), line.offset_std * 1e3)
                        )
                    end_push(push, t, rim)

                strategy._end_push = recording  # type: ignore[method-assign]
                while not runner.tick():
                    pass
        table = np.array(sorted(records))
        for low, high in ((0.0, 0.5), (0.5, 1.5), (1.5, 90.0)):
            rows = table[(table[:, 0] >= low) & (table[:, 0] < high)]
            if len(rows):
                print(f"tilts: {name}: peak {low}-{high} deg: {len(rows)} tilts, turned {rows[:, 0].min():.2f}-"
                      f"{rows[:, 0].max():.2f} deg, {rows[:, 1].min():.2f}-{rows[:, 1].max():.2f} deg within the fit, "
                      f"offset deviation {rows[:, 2].min():.2f}-{rows[:, 2].max():.2f} mm")  # fmt: skip


#: The calibration set's seed: draws of their own, disjoint from the paper's grid, the study
#: subgrid and the held-out set (``--grid-seed 2026``), none of which the calibration reads.
CALIBRATION_SEED = 7
#: Credible levels the coverage is read at [-].
LEVELS = (0.5, 0.9)


def _annulus_draws(seed: int, n: int) -> list[Displacement]:
    """The first ``n`` draws of ``--grid random --grid-seed SEED`` over the paper's annulus."""
    return random_displacements(seed, n, PAPER_DR_RANGE_MM[0] * 1e-3, PAPER_DR_RANGE_MM[1] * 1e-3)


def _truth_rank(belief: Any, hole_xy: np.ndarray) -> float:
    """u: b's mass on the cells likelier than the truth's (the truth's highest-density level) [-].

    For a calibrated b, u is uniform on [0, 1]: the truth lies in the 90 % credible region (the
    likeliest cells that hold 90 % of b) nine times in ten.
    """
    w = belief.weights()
    nearest = int(np.argmin(np.linalg.norm(belief.points_xy_in_world - hole_xy, axis=1)))
    return float(w[w > w[nearest]].sum() + 0.5 * w[w == w[nearest]].sum())  # ties: their midpoint


def _calibration_trial(trial: TrialConfig) -> tuple[list[tuple[str, float]], list[tuple[float, float]]]:
    """One trial's truth ranks after each update (by what was observed) and its tilts' z-scores."""
    runner = TrialRunner(trial)
    while not runner.tick():
        pass
    strategy = runner.strategy
    assert isinstance(strategy, BeliefSearch)
    hole = np.array(trial.scene.hole_position[:2])
    belief = strategy.belief
    if belief is None:  # aligned at the start: nothing searched
        return [], []
    replay = dataclasses.replace(belief)  # the same grid, b_0 again
    ranks, scores = [], []
    for observation in belief.observations:
        replay.update(observation)
        kind = (
            "move" if isinstance(observation, MoveObservation) else "tilt" if observation.tilted else "flat"
        )
        ranks.append((kind, _truth_rank(replay, hole)))
        if isinstance(observation, PushObservation) and observation.line is not None:
            v = hole - observation.peg_centre_xy_in_world
            sigma_angle, sigma_offset = observation.sigmas()
            predicted = (
                float(chord_offset(np.array(float(np.linalg.norm(v))), R_PEG, R_HOLE))
                + observation.offset_bias
            )
            angle = math.remainder(observation.line.normal_angle - math.atan2(v[1], v[0]), math.tau)
            scores.append((angle / sigma_angle, (observation.line.offset - predicted) / sigma_offset))
    return ranks, scores


def calibration(n: int = 40) -> None:
    """How often b's credible regions hold the truth, and the tilt line's z-scores (calibration set).

    ``n`` draws of the calibration set (:data:`CALIBRATION_SEED`), each trial in every world; after every update of b, the truth's rank :func:`_truth_rank`;
    for every tilt, the fitted line's angle and offset against the two-circle chord at the true v,
    in the observation's own standard deviations. Four worlds: ideal, the realistic preset, and two
    where b empties (a contact time constant of 0.02 s; a 5 % model error with the ideal tau_ext,
    ``docs/robustness.md``). Writes ``docs/figures/belief_calibration.png``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    draws = _annulus_draws(CALIBRATION_SEED, n)
    ideal = preset("ideal")
    worlds = {
        "ideal": (ideal.conditions, ideal.noise),
        "realistic": (preset("realistic").conditions, preset("realistic").noise),
        "contact 0.02 s": (Conditions(world=WorldConditions(contact_timeconst=0.02)), ideal.noise),
        "model error 5 %": (Conditions(model=ControllerModel(mass_error=0.05)), ideal.noise),
    }
    fig, (ax_cov, ax_z) = plt.subplots(1, 2, figsize=(10, 4.2))
    levels = np.linspace(0.0, 1.0, 101)
    for (name, world), colour in zip(worlds.items(), ("C0", "C3", "C2", "C1"), strict=True):
        ranks: list[tuple[str, float]] = []
        scores: list[tuple[float, float]] = []
        for d in draws:
            r, z = _calibration_trial(TrialConfig(method="belief", dr=d.dr, theta=d.theta, seed=d.seed,
                                                  conditions=world[0], noise=world[1]))  # fmt: skip
            ranks += r
            scores += z
        u = np.array([rank for _, rank in ranks])
        ax_cov.plot(levels, [(u <= a).mean() for a in levels], colour, label=f"{name} ({len(u)} updates)")
        cover = ", ".join(f"{int(a * 100)} % region holds it {(u <= a).mean():.2f}" for a in LEVELS)
        by_kind = "; ".join(
            f"after {kind} ({sum(k == kind for k, _ in ranks)}): 90 % {np.mean([r <= 0.9 for k, r in ranks if k == kind]):.2f}"
            for kind in ("flat", "tilt", "move") if any(k == kind for k, _ in ranks)
        )  # fmt: skip
        print(f"calibration: {name}: n={n} trials, {len(u)} updates: {cover}; {by_kind}")
        if scores:
            z = np.array(scores)
            inside = (np.abs(z) <= 1.645).mean(axis=0)
            print(f"calibration: {name}: {len(z)} tilts: within +-1.645 (90 %): angle {inside[0]:.2f}, offset "
                  f"{inside[1]:.2f}; median |z| angle {np.median(np.abs(z[:, 0])):.2f}, offset "
                  f"{np.median(np.abs(z[:, 1])):.2f} (0.67 if calibrated); |z| > 5 (outliers): angle "
                  f"{(np.abs(z[:, 0]) > 5).mean():.2f}, offset {(np.abs(z[:, 1]) > 5).mean():.2f}")  # fmt: skip
            bins = np.linspace(-5, 5, 41)
            ax_z.hist(np.clip(z[:, 1], -5, 5), bins, density=True, histtype="step", color=colour,
                      label=f"{name}: offset z ({len(z)} tilts)")  # fmt: skip
            ax_z.hist(np.clip(z[:, 0], -5, 5), bins, density=True, histtype="step", color=colour, linestyle=":",
                      label=f"{name}: angle z")  # fmt: skip
    ax_cov.plot([0, 1], [0, 1], "k--", linewidth=0.8, label="calibrated")
    ax_cov.set(xlabel="credible level of b's region [-]", ylabel="how often it holds the true hole [-]",
               title="b's credible regions (after every update)")  # fmt: skip
    ax_cov.legend(fontsize=8)
    x = np.linspace(-5, 5, 201)
    ax_z.plot(x, np.exp(-0.5 * x**2) / math.sqrt(2 * math.pi), "k--", linewidth=0.8, label="N(0, 1)")
    ax_z.set(xlabel="(fitted - chord at the true v) / sigma [-], clipped to +-5", ylabel="density",
             title="the tilt line against its likelihood")  # fmt: skip
    ax_z.legend(fontsize=7)
    fig.suptitle(f"belief, round 20 mm peg, 1 mm clearance, iiwa14: {n} calibration draws (seed {CALIBRATION_SEED}), "
                 "four worlds", fontsize=9)  # fmt: skip
    fig.tight_layout()
    out = Path(__file__).parent / "figures" / "belief_calibration.png"
    fig.savefig(out, dpi=110)
    print(f"calibration: wrote {out}")


#: The project's held-out set (``--grid random --grid-seed 2026``); the ablation reads its first draws.
HELD_OUT_SEED = 2026


def _ablations() -> dict[str, BeliefConfig]:
    """Belief with each component off in turn (the full search first).

    Left out: the tare and ``keep_belief``, which do nothing here (after the FSM's free-air
    calibration the tare takes off a zero wrench; no trial retries by default), and the pivot
    rule, whose margin is also the tilt probability's s_0 (no switch turns off the one alone).
    """
    full = BeliefConfig()
    return {
        "full": full,
        "no flush seat (seat held level)": dataclasses.replace(full, flush_seat=False),
        "no harder round (escalate off)": dataclasses.replace(full, escalate=False),
        "no sweep of b's support": dataclasses.replace(full, sweep_speed=0.0),
        "no boost of a held tilt": dataclasses.replace(full, boost_force=full.force),
        "no going back to the start": dataclasses.replace(full, move=MoveTuning(reposition_gain=1.0)),
        "no unfounded tilt (every tilt o_t)": dataclasses.replace(
            full, observation=dataclasses.replace(full.observation, max_offset_std=1.0)
        ),
    }


def ablation(n: int = 40) -> None:
    """Belief with each component off in turn, under ``--preset realistic``, on held-out draws.

    The first ``n`` draws of the held-out set (:data:`HELD_OUT_SEED`, on which nothing was tuned),
    each with its own seed. Prints one Markdown row per variant: successes, median T_s, and the
    failures' reasons.
    """
    world = preset("realistic")
    draws = _annulus_draws(HELD_OUT_SEED, n)
    print(f"ablation: --preset realistic, the first {n} held-out draws (seed {HELD_OUT_SEED})")
    print("| belief | rho | median T_s [s] | failures |")
    print("|---|---|---|---|")
    for name, strategy in _ablations().items():
        ok, times, reasons = 0, [], []
        for d in draws:
            result = run_trial(TrialConfig(method="belief", dr=d.dr, theta=d.theta, seed=d.seed, strategy=strategy,
                                           conditions=world.conditions, noise=world.noise))  # fmt: skip
            if result.metrics.success:
                ok += 1
                times.append(result.metrics.search_time_s)
            else:
                reasons.append(result.reason.split(":")[0])
        counts = {r: reasons.count(r) for r in sorted(set(reasons))}
        failures = "; ".join(f"{k} ({v})" for k, v in counts.items()) or "-"
        median = f"{np.median(times):.2f}" if times else "-"
        print(f"| {name} | {ok}/{n} | {median} | {failures} |", flush=True)


def push_order(n: int = 1000) -> None:
    """Pushes to the first tilt on the geometric model: the greedy order against a one-step lookahead.

    No simulation: the true hole is drawn uniformly on the grid cells of the paper's annulus, a
    push tilts where its rim point lies past the chord by more than s_0, and b is updated with
    the push model's o_s likelihood as the strategy does. Greedy pushes at the largest
    P(o_t | b, phi); the lookahead at the largest P(o_t now) + P(o_s now) max P(o_t next | o_s).
    """
    from peg_search.strategies.belief_model import GridBelief

    c = BeliefConfig()
    margin, width = c.observation.tilt_margin, c.observation.tilt_width
    angles = c.first_angle + 2.0 * math.pi * np.arange(c.n_angles) / c.n_angles
    b0 = GridBelief(np.zeros(2), R_HOLE - R_PEG, R_HOLE + R_PEG, c.grid_step, c.observation.refine_step)
    points = b0.points_xy_in_world
    d = np.hypot(points[:, 0], points[:, 1])

    def per_angle(width: float, lapse: float) -> np.ndarray:
        """The push model's P(o_t) of every cell at every candidate angle, shape (cells, angles)."""
        return np.stack(
            [tilt_probability(points, a, R_PEG, R_HOLE, margin, width, lapse) for a in angles], axis=1
        )

    p_tilt = per_angle(width + c.grid_step, c.lapse)  # blurred by the cell, as on the grid
    tilts = per_angle(width, 0.0) > 0.5  # the truth: a tilt exactly where s > s_0
    lo, hi = PAPER_DR_RANGE_MM[0] * 1e-3, PAPER_DR_RANGE_MM[1] * 1e-3
    truths = np.random.default_rng(0).choice(np.flatnonzero((d > lo) & (d < hi)), n)

    def pushes(lookahead: bool, h: int) -> int:
        w = np.full(len(points), 1.0 / len(points))
        for k in range(1, c.max_probes + 1):
            p = w @ p_tilt
            if k == 1:
                i = 0  # b_0 is uniform in direction
            elif lookahead:
                after = w[:, None] * (1.0 - p_tilt)  # b after o_s at each angle, unnormalised
                following = (after.T @ p_tilt) / after.sum(axis=0)[:, None]
                i = int(np.argmax(p + (1.0 - p) * following.max(axis=1)))
            else:
                i = int(np.argmax(p))
            if tilts[h, i]:
                return k
            w = w * (1.0 - p_tilt[:, i])
            w /= w.sum()
        return c.max_probes + 1

    for name, lookahead in (("greedy", False), ("one-step lookahead", True)):
        counts = np.array([pushes(lookahead, h) for h in truths])
        print(f"push-order: {name}: {n} holes, pushes to the first tilt mean {counts.mean():.2f}, 90th "
              f"percentile {np.percentile(counts, 90):.0f}, most {counts.max()}")  # fmt: skip


SECTIONS: dict[str, Callable[[], None]] = {
    "push": push, "move": move, "likelihood": likelihood, "cost": cost, "shape-cost": shape_cost, "shape-likelihood": shape_likelihood, "loop": loop, "tilts": tilts, "calibration": calibration, "ablation": ablation, "push-order": push_order,
}  # fmt: skip

if __name__ == "__main__":
    for name in sys.argv[1:] or list(SECTIONS):
        SECTIONS[name]()
