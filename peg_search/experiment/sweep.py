"""The sweep runner: the paper's displacement grid for each method, in parallel, resumable.

Every finished trial is written at once to the folder's :class:`~peg_search.experiment.storage.ResultsStore`
by this (the main) process; a backend (:mod:`peg_search.experiment.backends`: worker processes
here, or a Ray cluster) only simulates and, where it shares this filesystem, writes the trial's log
beside it (to a temporary folder renamed into place). A rerun of the same sweep skips what is
stored, so nothing runs twice and nothing is lost after Ctrl-C or kill -9. A trial whose worker
raises is stored as failed with the reason; one whose worker is lost is stored as failed by the
backend (the local one retries it once first).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from peg_search.control.fsm import FsmConfig
from peg_search.control.sensing import SensorNoise
from peg_search.errors import InvalidParameterError, UnknownNameError
from peg_search.experiment.backends import Backend, make_backend
from peg_search.experiment.conditions import Conditions
from peg_search.experiment.storage import ResultsStore, TrialRow, log_folder, write_files
from peg_search.experiment.trial import TrialConfig, check_strategy_for_scene, strategy_parameters
from peg_search.experiment.worker import SweepTask, TaskOutput
from peg_search.sim.config import SceneConfig, WorldConditions, without_later_defaults
from peg_search.sim.robots import DEFAULT_ROBOT, joint_friction, robot_named
from peg_search.strategies import STRATEGIES
from peg_search.validation import BOUND_KEY, Bound, bounded, validate

__all__ = [
    "PAPER_DR_RANGE_MM", "PAPER_PEG_RADIUS", "SweepConfig", "grid", "paper_dr_range", "run_sweep", "video_keys",
]  # fmt: skip


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: methods times the displacement grid of the paper (Sec. VI-A).

    Attributes:
        methods: Strategy names, run in this order.
        radii: Number of dr values, evenly from ``dr_min`` to ``dr_max`` [-].
        angles: Number of theta values, ``numpy.linspace(-pi, pi, angles)`` (both ends, as the
            paper's grid) [-].
        dr_min: Smallest |e| [m].
        dr_max: Largest |e| [m].
        scene: Geometry and contact parameters.
        fsm: FSM parameters.
        time_limit: Time limit of each trial [s].
        noise: Sensor noise of every trial.
        strategies: Each method's strategy config (its own dataclass); a method not named here runs
            with its defaults.
        seed: Seed of each trial [-].
        workers: Worker processes [-].
        logs: Whether each trial's log is written beside the store.
        conditions: Reality conditions of every trial; the default is the ideal world.
        video_every: Render a video of every this many-th trial of the grid, in :func:`grid`'s
            order (the first, the (N+1)-th, ...; :func:`video_keys`), from its log once the sweep's
            trials are done (:func:`peg_search.viz.video.render_sweep_videos`); those trials keep
            their logs without ``logs`` too. None renders none [-].
    """

    methods: tuple[str, ...] = ("tilt", "spiral")
    radii: int = bounded(10, low=1, integer=True)
    angles: int = bounded(60, low=1, integer=True)
    dr_min: float = bounded(0.00667, unit="m", low=0.0)
    dr_max: float = bounded(0.015, unit="m", low=0.0)
    scene: SceneConfig = field(default_factory=SceneConfig)
    fsm: FsmConfig = field(default_factory=FsmConfig)
    time_limit: float = bounded(150.0, unit="s", low=0.0, low_open=True)
    noise: SensorNoise = field(default_factory=SensorNoise)
    strategies: dict[str, Any] = field(default_factory=dict)
    seed: int = bounded(0, low=0, integer=True)
    workers: int = field(
        default_factory=lambda: os.cpu_count() or 1, metadata={BOUND_KEY: Bound(low=1, integer=True)}
    )
    logs: bool = True
    conditions: Conditions = field(default_factory=Conditions)
    video_every: int | None = bounded(None, low=1, integer=True, optional=True)

    def __post_init__(self) -> None:
        known = ", ".join(sorted(STRATEGIES))
        if not self.methods:
            raise InvalidParameterError("methods", "", f"one or more of {known}", owner=SweepConfig)
        for method in self.methods:
            if method not in STRATEGIES:
                raise UnknownNameError("method", method, STRATEGIES)
        if len(set(self.methods)) != len(self.methods):
            repeated = sorted({m for m in self.methods if self.methods.count(m) > 1})
            raise InvalidParameterError(
                "methods", ",".join(self.methods), f"each of {known} at most once (repeated: {', '.join(repeated)})",
                owner=SweepConfig,
            )  # fmt: skip
        validate(self)
        overlap = self.scene.overlap_reach()  # the least over the grid's every direction
        for name in ("dr_min", "dr_max"):
            low = self.dr_min if name == "dr_max" else 0.0
            bound = Bound(unit="m", low=low, high=overlap, high_open=True)
            bound.check(name, getattr(self, name), SweepConfig)
        for config in self.strategies.values():
            check_strategy_for_scene(config, self.scene)
        joint_friction(robot_named(self.scene.robot), self.conditions.world.joint_friction, WorldConditions)

    def experiment(self) -> dict[str, Any]:
        """What defines the trials' results (not the methods, workers, logs or videos), as JSON values.

        Ideal ``conditions`` are left out, so that sweeps stored before conditions existed keep
        their hash.
        """
        d = without_later_defaults(dataclasses.asdict(self))
        for key in ("methods", "workers", "logs", "video_every"):
            d.pop(key)
        if d["scene"]["robot"] == DEFAULT_ROBOT:
            # The robot field came after the committed sweeps; with its default it is left out,
            # so that their experiment hash (tests/test_results.py) stays what it was.
            d["scene"].pop("robot")
        if self.conditions.ideal:
            d.pop("conditions")
        d["strategies"] = {m: strategy_parameters(c) for m, c in sorted(self.strategies.items())}
        return d

    def experiment_hash(self) -> str:
        """SHA-256 of :meth:`experiment`: trials of one folder share it."""
        return hashlib.sha256(json.dumps(self.experiment(), sort_keys=True).encode()).hexdigest()[:16]


#: The paper's peg radius, which its displacement grid was made for [m].
PAPER_PEG_RADIUS = 0.010
#: The paper's displacement range for that peg, smallest and largest |e| [mm] (Sec. VI-A).
PAPER_DR_RANGE_MM = (6.67, 15.0)


def paper_dr_range(scene: SceneConfig) -> tuple[float, float]:
    """The paper's displacement range scaled to the scene's peg, (dr_min, dr_max) [m].

    .. math:: [d_{min}, d_{max}] = \\frac{w}{r_0} \\, [6.67, 15] \\ \\text{mm}

    with w the peg's least half width (the radius of a round peg,
    :attr:`~peg_search.sim.config.SceneConfig.peg_half_width`) and r_0 = 10 mm the paper's: the
    same partial overlaps relative to the peg's width, between the aligned start and none
    (``docs/shapes.md``). The round 10 mm peg's is the paper's own.
    """
    ratio = scene.peg_half_width / PAPER_PEG_RADIUS
    return PAPER_DR_RANGE_MM[0] * ratio * 1e-3, PAPER_DR_RANGE_MM[1] * ratio * 1e-3


def grid(config: SweepConfig) -> Iterator[SweepTask]:
    """Every trial of the sweep, method by method, radius by radius, angle by angle (no logs)."""
    radii = np.linspace(config.dr_min, config.dr_max, config.radii)
    angles = np.linspace(-math.pi, math.pi, config.angles)
    params_hash = config.experiment_hash()
    for method in config.methods:
        for i_r, dr in enumerate(radii):
            for i_theta, theta in enumerate(angles):
                trial = TrialConfig(
                    method=method, dr=float(dr), theta=float(theta), scene=config.scene, fsm=config.fsm,
                    time_limit=config.time_limit, seed=config.seed, noise=config.noise,
                    strategy=config.strategies.get(method), conditions=config.conditions,
                )  # fmt: skip
                yield SweepTask(method, i_r, i_theta, trial, params_hash)


def video_keys(config: SweepConfig) -> list[tuple[str, int, int]]:
    """The keys (method, i_r, i_theta) of the trials whose videos the sweep renders, in grid order.

    Every ``config.video_every``-th trial of :func:`grid`, from the first; none without it. The
    whole grid counts, so a resumed sweep picks the same trials.
    """
    every = config.video_every
    if every is None:
        return []
    return [task.key for k, task in enumerate(grid(config)) if k % every == 0]


def run_sweep(
    config: SweepConfig,
    directory: Path,
    on_result: Callable[[TrialRow], None] | None = None,
    on_start: Callable[[int, int], None] | None = None,
    backend: str | Backend = "local",
    address: str | None = None,
) -> ResultsStore:
    """Run (or resume) a sweep into ``directory``.

    Args:
        config: The sweep.
        directory: Its folder: the store and, with ``config.logs``, the logs.
        on_result: Called in the main process after each trial is stored, with its row.
        on_start: Called once with (trials to run now, trials already stored).
        backend: A backend, or its registry name (:data:`~peg_search.experiment.backends.BACKENDS`:
            ``"local"``, worker processes here, ``config.workers`` of them; ``"ray"``, a Ray
            cluster).
        address: Ray only: the cluster (``"auto"``, ``"HOST:PORT"``); None starts a local one.

    Returns:
        The store, open.
    """
    runner = backend if isinstance(backend, Backend) else make_backend(backend, config.workers, address)
    store = ResultsStore(directory)
    store.claim(config.experiment(), config.experiment_hash())
    done = store.done()
    filmed = set(video_keys(config))
    tasks = [
        t._replace(
            log_dir=str(log_folder(store.directory, *t.key)) if config.logs or t.key in filmed else None
        )
        for t in grid(config)
        if t.key not in done
    ]
    if on_start is not None:
        on_start(len(tasks), len(done))

    def store_output(output: TaskOutput) -> None:
        """Write the files a worker returned, then store the row, then report it."""
        row = output.row
        if output.files is not None and row.log_dir is not None:
            write_files(output.files, Path(row.log_dir))
        store.add(row)
        if on_result is not None:
            on_result(row)

    runner.run(tasks, store_output)
    return store
