"""The strategy registry: one entry per search strategy, built in or from a plugin.

An entry carries everything the rest of the package needs to know about a strategy: how to make it
(``factory``, ``config_type``), the CLI options that set its config's fields (with their units), its
FSM phases and their colours in plots. The FSM treats any phase as search; metrics, plots and the
CLI ask the registry. A third-party package registers a strategy through the entry-point group
``peg_search.strategies``, whose object is a :class:`StrategyEntry` (``docs/guide/strategies.md``).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any

from peg_search.errors import InvalidParameterError, PegSearchError, UnknownNameError
from peg_search.strategies.base import SearchStrategy

__all__ = [
    "ENTRY_POINT_GROUP",
    "STRATEGIES",
    "PluginError",
    "Registry",
    "StrategyEntry",
    "StrategyOption",
    "make_strategy",
    "register",
]

#: The entry-point group third-party strategies register under.
ENTRY_POINT_GROUP = "peg_search.strategies"


class PluginError(PegSearchError):
    """A registered strategy is malformed (a name clash, a phase the FSM owns, a bad option)."""


@dataclass(frozen=True)
class StrategyOption:
    """A command-line option that sets one field of a strategy's config.

    Attributes:
        flag: The flag, e.g. ``"--spiral-pitch"`` (unique across every registered strategy).
        field: The config field it sets, e.g. ``"pitch"``.
        help: The help text, with the flag's unit.
        scale: The config's SI value is the flag's value times this (1e-3 for a flag in mm); or a
            function of all the strategy's flag values (by field) that returns it, for a unit that
            depends on another flag.
        unit: The flag's unit as shown in errors, e.g. ``"mm"``.
        kind: The flag's Python type (``float``, ``int`` or ``str``).
    """

    flag: str
    field: str
    help: str
    scale: float | Callable[[Mapping[str, Any]], float] = 1.0
    unit: str = ""
    kind: type = float

    def scale_for(self, values: Mapping[str, Any]) -> float:
        """The factor from the flag's unit to the field's, given the strategy's flag values."""
        return self.scale(values) if callable(self.scale) else self.scale


@dataclass(frozen=True)
class StrategyEntry:
    """Everything the package knows of one strategy.

    Attributes:
        name: Registry name, e.g. ``"tilt"`` (``--method tilt``).
        factory: Makes the strategy from its config (None: the config's defaults).
        config_type: The strategy's frozen config dataclass.
        phases: The strategy's FSM phases in the order they usually occur, each with its plot colour
            (a Matplotlib colour, e.g. ``"#ff9800"``).
        options: The CLI options that set fields of ``config_type``.
        summary: One line for ``--help`` and listings.
    """

    name: str
    factory: Callable[[Any], SearchStrategy]
    config_type: type
    phases: Mapping[str, str]
    options: tuple[StrategyOption, ...] = ()
    summary: str = ""
    _fields: frozenset[str] = field(default=frozenset(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not dataclasses.is_dataclass(self.config_type):
            raise PluginError(f"strategy {self.name!r}: config_type must be a dataclass")
        if not self.phases:
            raise PluginError(f"strategy {self.name!r}: it needs at least one phase")
        names = frozenset(f.name for f in dataclasses.fields(self.config_type))
        object.__setattr__(self, "_fields", names)
        for option in self.options:
            if option.field not in names:
                raise PluginError(
                    f"strategy {self.name!r}: option {option.flag} sets {option.field!r}, which "
                    f"{self.config_type.__name__} does not have"
                )

    def config(self, values: Mapping[str, Any]) -> Any:
        """The strategy's config from flag values by field (a field absent or None keeps its default).

        Raises:
            InvalidParameterError: The config refuses a value (the error names the field).
        """
        given = {k: v for k, v in values.items() if v is not None}
        kwargs = {o.field: given[o.field] * o.scale_for(given) if o.kind is float else given[o.field]
                  for o in self.options if o.field in given}  # fmt: skip
        return self.config_type(**kwargs)


#: FSM states the strategies may not use as phases (the FSM's own).
RESERVED_PHASES = frozenset({"Approach", "Insert", "Finish", "Fail", "Reset"})


class Registry(Mapping[str, StrategyEntry]):
    """The registered strategies by name: the built-ins, then the plugins, loaded on first use."""

    def __init__(self) -> None:
        self._entries: dict[str, StrategyEntry] = {}
        self._plugins_loaded = False

    def add(self, entry: StrategyEntry) -> StrategyEntry:
        """Register ``entry``; refuse a name, flag or phase another entry or the FSM owns."""
        if not isinstance(entry, StrategyEntry):
            raise PluginError(f"a strategy registers a StrategyEntry, not {type(entry).__name__}")
        if entry.name in self._entries:
            raise PluginError(f"strategy {entry.name!r} is registered twice")
        clash = RESERVED_PHASES & set(entry.phases)
        if clash:
            raise PluginError(f"strategy {entry.name!r}: phases {sorted(clash)} belong to the FSM")
        flags = {o.flag for e in self._entries.values() for o in e.options}
        for option in entry.options:
            if option.flag in flags:
                raise PluginError(f"strategy {entry.name!r}: flag {option.flag} is another strategy's")
        self._entries[entry.name] = entry
        return entry

    def refresh(self) -> None:
        """Look for plugins again (after a plugin was installed into the running interpreter)."""
        self._plugins_loaded = False
        self._load_plugins()

    def _load_plugins(self) -> None:
        if self._plugins_loaded:
            return
        self._plugins_loaded = True
        for point in entry_points(group=ENTRY_POINT_GROUP):
            if point.name in self._entries:
                continue
            try:
                loaded = point.load()
                self.add(loaded() if callable(loaded) and not isinstance(loaded, StrategyEntry) else loaded)
            except Exception as exc:  # a broken plugin must not break the tool: say so and go on
                warnings.warn(
                    f"strategy plugin {point.name!r} ({point.value}) not loaded: {exc}", stacklevel=2
                )

    def __getitem__(self, name: str) -> StrategyEntry:
        self._load_plugins()
        return self._entries[name]

    def __iter__(self) -> Iterator[str]:
        self._load_plugins()
        return iter(self._entries)

    def __len__(self) -> int:
        self._load_plugins()
        return len(self._entries)

    def entry(self, name: str, kind: str = "method") -> StrategyEntry:
        """The entry of ``name``.

        Raises:
            UnknownNameError: ``name`` is not registered; the message lists every registered name.
        """
        if name not in self:
            raise UnknownNameError(kind, name, self)
        return self[name]

    def phase_colours(self) -> dict[str, str]:
        """Every registered phase's plot colour."""
        return {phase: colour for e in self.values() for phase, colour in e.phases.items()}

    def options(self) -> list[tuple[StrategyEntry, StrategyOption]]:
        """Every registered strategy's CLI options, with their entries, in registration order."""
        return [(e, o) for e in self.values() for o in e.options]


#: The registry of every strategy.
STRATEGIES = Registry()


def register(entry: StrategyEntry) -> StrategyEntry:
    """Register a strategy in :data:`STRATEGIES` (a plugin may call this, or use the entry point)."""
    return STRATEGIES.add(entry)


def make_strategy(name: str, config: object | None = None) -> SearchStrategy:
    """A new strategy by registry name, with its config (None for its defaults).

    Raises:
        UnknownNameError: ``name`` is not registered; the message lists the known names.
        InvalidParameterError: ``config`` is not the strategy's config type.
    """
    entry = STRATEGIES.entry(name)
    if config is not None and not isinstance(config, entry.config_type):
        raise InvalidParameterError(
            "strategy", type(config).__name__, f"a {entry.config_type.__name__} for strategy {name!r}"
        )
    return entry.factory(config)
