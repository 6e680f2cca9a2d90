"""Search strategies behind one interface (:class:`SearchStrategy`) and a registry."""

from __future__ import annotations

from collections.abc import Callable

from peg_search.errors import UnknownNameError
from peg_search.strategies.base import SearchAction, SearchContext, SearchStrategy
from peg_search.strategies.lissajous import LissajousConfig, LissajousSearch
from peg_search.strategies.spiral import SpiralConfig, SpiralSearch
from peg_search.strategies.tilt import TiltConfig, TiltSearch

__all__ = [
    "STRATEGIES",
    "LissajousConfig",
    "LissajousSearch",
    "SearchAction",
    "SearchContext",
    "SearchStrategy",
    "SpiralConfig",
    "SpiralSearch",
    "TiltConfig",
    "TiltSearch",
    "make_strategy",
]

#: Registry of strategy factories by name.
STRATEGIES: dict[str, Callable[..., SearchStrategy]] = {
    TiltSearch.name: TiltSearch,
    SpiralSearch.name: SpiralSearch,
    LissajousSearch.name: LissajousSearch,
}


def make_strategy(name: str, config: object | None = None) -> SearchStrategy:
    """A new strategy by registry name, with its config (None for its defaults).

    Raises:
        UnknownNameError: ``name`` is not registered; the message lists the known names.
    """
    if name not in STRATEGIES:
        raise UnknownNameError("method", name, STRATEGIES)
    return STRATEGIES[name](config)
