"""The one line that says under which conditions a result was made, for every figure and table.

:func:`conditions_line` reads it off the stored parameters alone (a trial's ``trial.json`` config,
a sweep store's parameters, a study level's): the robot, the peg's shape and size, the preset the
conditions are nearest to, and every parameter that departs from that preset's and the defaults,
in the CLI's units (mm, deg, ms), e.g. ``iiwa14, round peg r = 10 mm, preset realistic; joint
friction 0.3x``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from peg_search.control.dynamics import ControllerModel
from peg_search.control.fsm import FsmConfig
from peg_search.control.sensing import SensingConditions, SensorNoise
from peg_search.experiment.conditions import PRESETS
from peg_search.experiment.trial import flat_parameters
from peg_search.sim.config import SOLIMP_SETS, SceneConfig, WorldConditions
from peg_search.sim.robots import DEFAULT_ROBOT
from peg_search.strategies import STRATEGIES
from peg_search.validation import bound_of

__all__ = ["conditions_line"]

#: A trial's and a sweep's time limit unless set [s].
_TIME_LIMIT = 150.0
#: The scene's fields the peg's own words already say, or that follow the robot's choice.
_PEG_FIELDS = ("robot", "peg_shape", "peg_size", "peg_radius", "peg_sides")
#: How a field is named and in which unit it is shown, where its name and SI unit would not do:
#: (label, factor from the field's unit, unit shown).
_NAMES: dict[str, tuple[str, float, str]] = {
    "joint_friction": ("joint friction", 1.0, "x"),
    "mass_error": ("model error", 100.0, "%"),
    "delay": ("sensor delay", 1e3, "ms"),
    "q_std": ("q noise", 1.0, "rad"),
    "dq_std": ("dq noise", 1.0, "rad/s"),
    "tau_ext_std": ("tau noise", 1.0, "N m"),
    "tau_ext_source": ("tau_ext", 1.0, ""),
    "hole_tilt_direction": ("tilt direction", 180.0 / math.pi, "deg"),
    "latency_tuned": ("latency tuning", 1.0, ""),
    "delay_prediction": ("delay prediction", 1.0, ""),
}
#: The units shown for the fields' SI units: (factor, unit shown).
_UNITS = {"m": (1e3, "mm"), "rad": (180.0 / math.pi, "deg"), "m/s": (1e3, "mm/s")}


def _json(value: Any) -> Any:
    """``value`` as JSON values (tuples as lists), so that stored and fresh parameters compare."""
    return json.loads(json.dumps(value))


def _changed(stored: Mapping[str, Any], reference: Mapping[str, Any], owner: type | None,
             prefix: str = "") -> Iterator[str]:  # fmt: skip
    """The words for each field of ``stored`` that differs from ``reference`` (nested ones too)."""
    for name, value in stored.items():
        if name not in reference:
            continue
        ref = reference[name]
        if isinstance(value, dict) and isinstance(ref, dict):
            yield from _changed(value, ref, None, f"{prefix}{name.replace('_', ' ')} ")
        elif _json(value) != _json(ref):
            yield _words(f"{prefix}{name}", name, value, owner, stored.get("mode"))


def _words(label: str, name: str, value: Any, owner: type | None, mode: Any = None) -> str:
    """One field's value in words, in the CLI's unit (``clearance 0.5 mm``).

    A unit that depends on the config's mode (the spiral's speed: ``rad/s or m/s``) is the first
    in ``angular`` mode (or none given), the second otherwise.
    """
    bound = bound_of(owner, name) if owner is not None else None
    unit = bound.unit if bound is not None else ""
    if " or " in unit:
        unit = unit.split(" or ")[0 if mode in (None, "angular") else 1]
    if name in _NAMES:
        label, scale, unit = _NAMES[name]
    else:
        label = label.replace("_", " ")
        scale, unit = _UNITS.get(unit, (1.0, unit))
    if isinstance(value, bool):
        return f"{label} {'on' if value else 'off'}"
    if name == "contact_solimp":
        named = next((k for k, v in SOLIMP_SETS.items() if _json(v) == _json(value)), None)
        return f"solimp {named or ','.join(f'{x:g}' for x in value)}"
    suffix = f" {unit}" if unit and unit != "x" else unit
    if isinstance(value, int | float):
        return f"{label} {value * scale:.4g}{suffix}"
    if isinstance(value, list | tuple) and all(isinstance(x, int | float) for x in value):
        return f"{label} ({', '.join(f'{x * scale:.4g}' for x in value)}){suffix}"
    return f"{label} {value}"


def _peg(scene: Mapping[str, Any]) -> str:
    """The peg in words: ``round peg r = 10 mm``, ``square peg 20 mm``, ``rect peg 20 x 30 mm``."""
    shape = scene.get("peg_shape", "round")
    if shape == "round":
        return f"round peg r = {scene.get('peg_radius', 0.010) * 1e3:g} mm"
    size = scene.get("peg_size") or [2 * scene.get("peg_radius", 0.010)] * 2
    widths = [f"{w * 1e3:g}" for w in size]
    return f"square peg {widths[0]} mm" if shape == "square" else f"{shape} peg {' x '.join(widths)} mm"


def _layers(params: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The conditions and the noise of ``params``, by layer (``world``, ``sensing``, ``model``, ``noise``).

    Stored parameters leave out the ideal world's conditions and the fields added later at their
    defaults; those take the defaults here.
    """
    stored = params.get("conditions") or {}
    out = _reference("ideal")
    for name in ("world", "sensing", "model"):
        out[name] |= dict(stored.get(name) or {})
    out["noise"] |= dict(params.get("noise") or {})
    return out


def _reference(preset: str) -> dict[str, Any]:
    """A preset's conditions and noise by layer, as :func:`_layers` gives them."""
    p = PRESETS[preset]
    layers: dict[str, Any] = {"world": p.conditions.world, "sensing": p.conditions.sensing,
                              "model": p.conditions.model, "noise": p.noise}  # fmt: skip
    return {name: dataclasses.asdict(layer) for name, layer in layers.items()}


def _preset_of(values: Mapping[str, Mapping[str, Any]]) -> str:
    """The preset nearest the conditions and noise ``values`` (:func:`_layers`): the fewest fields differ.

    Ties go to the first preset, ``ideal``.
    """

    def distance(name: str) -> int:
        ref = _reference(name)
        return sum(_json(v) != _json(ref[layer].get(k, v)) for layer, fields in values.items()
                   for k, v in fields.items())  # fmt: skip

    return min(PRESETS, key=distance)


def _strategies(params: Mapping[str, Any]) -> dict[str, Any]:
    """Each method's stored strategy parameters: a trial's one, a sweep's every one."""
    if "strategies" in params:
        return dict(params["strategies"] or {})
    method = params.get("method")
    return {method: params.get("strategy")} if method else {}


def conditions_line(
    params: Mapping[str, Any] | Sequence[Mapping[str, Any]], vary: Sequence[Sequence[str]] = ()
) -> str:
    """What a result's conditions were, in one short line, from its stored parameters alone.

    Args:
        params: A trial's config (``trial.json``'s ``config``,
            :meth:`~peg_search.experiment.trial.TrialConfig.to_dict`) or a sweep's parameters (a
            store's, :meth:`~peg_search.experiment.sweep.SweepConfig.experiment`), SI units; or
            several (a study's levels): then the line says what they all share.
        vary: Paths of the fields a study varies (its axis, e.g. ``[("scene", "clearance")]``; an
            empty path: the preset), left out.

    Returns:
        The robot, the peg, ``preset NAME`` (the preset the conditions are nearest to), then after
        ``;`` each parameter away from that preset's and the defaults, e.g. ``panda, square peg 20
        mm, preset ideal; clearance 0.5 mm, spiral pitch 0.4 mm``; empty for no parameters.
    """
    varied = {tuple(path) for path in vary}
    every = [params] if isinstance(params, Mapping) else list(params)
    if not every:
        return ""
    parts = [_parts(p, varied) for p in every]
    head, changes = parts[0]
    shared = [c for c in changes if all(c in other for _, other in parts[1:])]
    return ", ".join(head) + (f"; {', '.join(shared)}" if shared else "")


def _parts(params: Mapping[str, Any], varied: set[tuple[str, ...]]) -> tuple[list[str], list[str]]:
    """:func:`conditions_line`'s words for one set of parameters: (robot, peg and preset; the changes)."""
    scene = dict(params.get("scene") or {})
    robot = scene.get("robot", DEFAULT_ROBOT)
    head = []
    if ("scene", "robot") not in varied:
        head.append(str(robot))
    if not varied & {("scene", name) for name in _PEG_FIELDS}:
        head.append(_peg(scene))
    changes: list[str] = []
    if () not in varied:
        values = _layers(params)
        preset = _preset_of(values)
        head.append(f"preset {preset}")
        reference = _reference(preset)
        owners = {"world": WorldConditions, "sensing": SensingConditions, "model": ControllerModel,
                  "noise": SensorNoise}  # fmt: skip
        for layer, owner in owners.items():
            fields = {k: v for k, v in values[layer].items() if (layer, k) not in varied
                      and ("conditions", layer, k) not in varied}  # fmt: skip
            if layer == "model" and values["sensing"]["delay"] == 0.0:
                for name in ("latency_tuned", "delay_prediction"):  # nothing to do without a delay
                    fields.pop(name, None)
            changes += _changed(fields, reference[layer], owner)
    try:
        reference_scene = dataclasses.asdict(SceneConfig(robot=robot))
    except ValueError:  # a robot no longer registered: its stored values stand as they are
        reference_scene = dict(scene)
    shared = {k: v for k, v in scene.items() if k not in _PEG_FIELDS and ("scene", k) not in varied}
    if () in varied:
        shared.pop("friction", None)  # a preset may set it
    changes[:0] = _changed(shared, reference_scene, SceneConfig)
    changes += _changed(dict(params.get("fsm") or {}), _json(dataclasses.asdict(FsmConfig())), FsmConfig)
    if "time_limit" in params and params["time_limit"] != _TIME_LIMIT:
        changes.append(f"time limit {params['time_limit']:g} s")
    for method, stored in _strategies(params).items():
        if method in STRATEGIES and isinstance(stored, dict):
            entry = STRATEGIES.entry(method, "method")
            reference = flat_parameters(entry.config({}))  # later fields too, at their defaults
            changes += (f"{method} {words}" for words in _changed(stored, reference, entry.config_type))
    return head, changes
