"""Search strategies behind one interface (:class:`SearchStrategy`) and a registry of entries.

The built-ins register here; plugins register through the entry-point group
``peg_search.strategies`` (:mod:`peg_search.strategies.registry`, ``docs/guide/strategies.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from peg_search.strategies.base import (
    BeliefSnapshot,
    SceneGeometry,
    SearchAction,
    SearchContext,
    SearchStrategy,
)
from peg_search.strategies.belief import MOVE as BELIEF_MOVE
from peg_search.strategies.belief import PROBE, SETTLE, SWEEP, BeliefConfig, BeliefSearch
from peg_search.strategies.blind import BlindPathSearch
from peg_search.strategies.lissajous import LissajousConfig, LissajousSearch
from peg_search.strategies.registry import (
    ENTRY_POINT_GROUP,
    STRATEGIES,
    PluginError,
    StrategyEntry,
    StrategyOption,
    make_strategy,
    register,
)
from peg_search.strategies.spiral import SpiralConfig, SpiralSearch
from peg_search.strategies.tilt import MOVE, TILT, TiltConfig, TiltSearch

__all__ = [
    "ENTRY_POINT_GROUP",
    "STRATEGIES",
    "BeliefConfig",
    "BeliefSearch",
    "BeliefSnapshot",
    "BlindPathSearch",
    "LissajousConfig",
    "LissajousSearch",
    "PluginError",
    "SceneGeometry",
    "SearchAction",
    "SearchContext",
    "SearchStrategy",
    "SpiralConfig",
    "SpiralSearch",
    "StrategyEntry",
    "StrategyOption",
    "TiltConfig",
    "TiltSearch",
    "make_strategy",
    "register",
]


def _spiral_speed_scale(values: Mapping[str, Any]) -> float:
    """--spiral-speed is in rad/s in angular mode (as the field) and in mm/s in linear mode."""
    return 1.0 if values.get("mode", SpiralConfig.mode) == "angular" else 1e-3


register(
    StrategyEntry(
        name=TiltSearch.name,
        factory=TiltSearch,
        config_type=TiltConfig,
        phases={TILT: "#ff9800", MOVE: "#2196f3"},
        options=(
            StrategyOption(
                "--geometry",
                "geometry",
                "Tilt: chord geometry, exact (two radii) or equal (paper).",
                kind=str,
            ),
        ),
        summary="the paper's active tilt search: push rim points, fit the tilt axis, move there",
    )
)
register(
    StrategyEntry(
        name=SpiralSearch.name,
        factory=SpiralSearch,
        config_type=SpiralConfig,
        phases={SpiralSearch.phase: "#9c27b0"},
        options=(
            StrategyOption("--spiral-pitch", "pitch", "Spiral: gap between turns [mm].", 1e-3, "mm"),
            StrategyOption(
                "--spiral-speed",
                "speed",
                "Spiral: angular speed [rad/s] (mode angular) or path speed [mm/s] (linear).",
                _spiral_speed_scale,
                "rad/s or mm/s",
            ),
            StrategyOption(
                "--spiral-mode", "mode", "Spiral: constant 'angular' or 'linear' speed.", kind=str
            ),
        ),
        summary="the paper's blind baseline: an Archimedean spiral about the estimate",
    )
)
register(
    StrategyEntry(
        name=LissajousSearch.name,
        factory=LissajousSearch,
        config_type=LissajousConfig,
        phases={LissajousSearch.phase: "#795548"},
        options=(
            StrategyOption("--lissajous-speed", "speed", "Lissajous: mean path speed [mm/s].", 1e-3, "mm/s"),
        ),
        summary="a blind Lissajous curve filling the square around the estimate",
    )
)
register(
    StrategyEntry(
        name=BeliefSearch.name,
        factory=BeliefSearch,
        config_type=BeliefConfig,
        phases={PROBE: "#e65100", SETTLE: "#8d6e63", BELIEF_MOVE: "#2196f3", SWEEP: "#9c27b0"},
        options=(
            StrategyOption("--belief-force", "force", "Belief: peak rim force of a push [N].", unit="N"),
            StrategyOption("--belief-ramp", "ramp_time", "Belief: rim force ramp time [s].", unit="s"),
            StrategyOption("--belief-hold", "hold_time", "Belief: rim force hold time [s].", unit="s"),
            StrategyOption(
                "--belief-move-speed", "move_speed", "Belief: peak Move speed [mm/s].", 1e-3, "mm/s"
            ),
            StrategyOption(
                "--belief-grid", "grid_step", "Belief: spacing of the belief grid [mm].", 1e-3, "mm"
            ),
            StrategyOption(
                "--belief-confidence",
                "move_confidence",
                "Belief: mass near the mode needed to Move [-].",
            ),
            StrategyOption("--belief-max-probes", "max_probes", "Belief: pushes per approach [-].", kind=int),
            StrategyOption(
                "--belief-yaw-std",
                "yaw_std",
                "Belief, square or rect peg: assumed std of the hole's unknown yaw [deg].",
                math.pi / 180.0,
                "deg",
            ),
            StrategyOption(
                "--belief-sweep-speed",
                "sweep_speed",
                "Belief: path speed of the sweep of b's support once pushes fail; 0: fail [mm/s].",
                1e-3,
                "mm/s",
            ),
        ),
        summary="a kept belief over the hole: pushes chosen from it, Moves to its mode, misses counted",
    )
)
