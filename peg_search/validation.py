"""One validation system for every config of the package.

A config field that takes a number or a name declares what it allows next to its default, in SI
units, with :func:`bounded` (a :class:`Bound` in the field's metadata); the config's
``__post_init__`` calls :func:`validate`, which checks every such field. Checks that relate two
fields (a displacement below the overlap of two radii) stay in ``__post_init__`` and raise with a
:class:`Bound` too, so that every error carries the bound it broke.

The CLI converts its flags' units into SI, builds the configs, and when a config refuses a value it
names the flag and states the bound in the flag's unit (:mod:`peg_search.cli.flags`); the bounds
themselves live only here, next to the fields.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import Any

from peg_search.errors import InvalidParameterError

__all__ = [
    "BOUND_KEY",
    "Bound",
    "bound_of",
    "bounded",
    "check_finite",
    "check_positive",
    "validate",
    "validate_for_scene",
]

#: The metadata key under which a field's :class:`Bound` is stored.
BOUND_KEY = "bound"


@dataclass(frozen=True)
class Bound:
    """What a field allows: a finite number in an interval, an integer, or one of some names.

    Attributes:
        unit: The field's SI unit, e.g. ``"m"``, ``"N m"`` (empty: dimensionless).
        low: Smallest value allowed, or None.
        high: Largest value allowed, or None.
        low_open: Whether ``low`` itself is excluded.
        high_open: Whether ``high`` itself is excluded.
        integer: Whether the value must be an integer (bools refused).
        choices: The names allowed, for a text field; None for a number.
        optional: Whether None is allowed too.
        size: For a vector field, how many numbers it holds (each within the bounds); None for a
            single value.
        note: Why the bound is what it is, appended to the message, e.g. ``"peg and hole overlap"``.
        error: The error class raised for a refused value (a geometry that cannot be built raises
            :class:`~peg_search.errors.GeometryError`).
    """

    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    choices: tuple[str, ...] | None = None
    optional: bool = False
    size: int | None = None
    note: str = ""
    error: type[InvalidParameterError] = InvalidParameterError

    def allowed(self, scale: float = 1.0, unit: str | None = None) -> str:
        """What is allowed, in words, with the bounds multiplied by ``scale`` and shown in ``unit``.

        Args:
            scale: Factor from the field's unit to the unit shown (1e3 for m shown in mm).
            unit: The unit shown; the field's own unit if None.
        """
        if self.choices is not None:
            return "one of " + ", ".join(self.choices) + (", or None" if self.optional else "")
        kind = "an integer" if self.integer else "a finite number"
        if self.size is not None:
            kind = f"{self.size} {'integers' if self.integer else 'finite numbers'}, each"
        unit = self.unit if unit is None else unit
        suffix = f" [{unit}]" if unit else ""

        def g(x: float) -> str:
            return f"{round(x * scale)}" if self.integer else f"{x * scale:g}"

        low, high = self.low, self.high
        if low is not None and high is not None:
            text = f"{kind} in {'(' if self.low_open else '['}{g(low)}, {g(high)}{')' if self.high_open else ']'}"
        elif low is not None:
            text = f"{kind} {'>' if self.low_open else '>='} {g(low)}"
        elif high is not None:
            text = f"{kind} {'<' if self.high_open else '<='} {g(high)}"
        else:
            text = kind
        return (
            text + suffix + (", or None" if self.optional else "") + (f" ({self.note})" if self.note else "")
        )

    def admits(self, value: Any) -> bool:
        """Whether ``value`` is allowed."""
        if value is None:
            return self.optional
        if self.size is not None:
            if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != self.size:
                return False
            single = dataclasses.replace(self, size=None, optional=False)
            return all(single.admits(x) for x in value)
        if self.choices is not None:
            return isinstance(value, str) and value in self.choices
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        if self.integer and not isinstance(value, numbers.Integral):
            return False
        x = float(value)
        if not math.isfinite(x):
            return False
        if self.low is not None and (x < self.low or (self.low_open and x == self.low)):
            return False
        return not (self.high is not None and (x > self.high or (self.high_open and x == self.high)))

    def check(self, name: str, value: Any, owner: type | None = None) -> Any:
        """``value`` if allowed, else raise :class:`InvalidParameterError` naming ``name``.

        Args:
            name: The field's name.
            value: Its value.
            owner: The config class the field belongs to (kept on the error for the CLI).
        """
        if not self.admits(value):
            raise self.error(name, value, self.allowed(), bound=self, owner=owner)
        return value


def bounded(default: Any = dataclasses.MISSING, **bound: Any) -> Any:
    """A dataclass field with ``default`` and the :class:`Bound` of ``bound``'s keywords.

    Example: ``clearance: float = bounded(0.001, unit="m", low=0.0, low_open=True)``.
    """
    return dataclasses.field(default=default, metadata={BOUND_KEY: Bound(**bound)})


def bound_of(config_type: type, name: str) -> Bound | None:
    """The :class:`Bound` that field ``name`` of the dataclass ``config_type`` declares, if any.

    A field whose default is itself a config (a record of constants) is searched too.
    """
    for f in dataclasses.fields(config_type):
        if f.name == name:
            bound = f.metadata.get(BOUND_KEY)
            return bound if isinstance(bound, Bound) else None
    for f in dataclasses.fields(config_type):
        record = f.default_factory
        if isinstance(record, type) and dataclasses.is_dataclass(record):
            inner = bound_of(record, name)
            if inner is not None:
                return inner
    return None


def validate(config: Any) -> None:
    """Check every field of the dataclass instance ``config`` that declares a :class:`Bound`.

    Raises:
        InvalidParameterError: The first field whose value its bound refuses.
    """
    owner = type(config)
    for f in dataclasses.fields(config):
        bound = f.metadata.get(BOUND_KEY)
        if isinstance(bound, Bound):
            bound.check(f.name, getattr(config, f.name), owner)


def validate_for_scene(config: Any, geometry: Any) -> None:
    """Let a strategy's config check itself against the scene's nominal geometry, if it has such a check.

    A strategy config may define ``validate_for(geometry)`` (a spiral's pitch must stay below the
    clearance); it is handed what the robot is told of the scene
    (:class:`peg_search.control.knowledge.NominalGeometry`: no true pose). A config without one, or
    None, passes.
    """
    check = getattr(config, "validate_for", None)
    if check is not None:
        check(geometry)


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as a float if it is a finite number, else raise.

    Args:
        name: Field or flag name used in the error message.
        value: The value to check.
    """
    return float(Bound().check(name, value))


def check_positive(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` if it is a finite number > 0, else raise.

    Args:
        name: Field or flag name used in the error message.
        value: The value to check.
        unit: The SI unit, e.g. ``"m"``.
    """
    return float(Bound(unit=unit.strip("[]"), low=0.0, low_open=True).check(name, value))
