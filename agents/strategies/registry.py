"""The strategy registry: names to coroutine functions, in the style of ir-sim's behaviours."""

from __future__ import annotations

import importlib
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from circumnav.agents.robot import Robot
from circumnav.protocol.errors import UserError


@dataclass(frozen=True)
class StrategyConfig:
    """What every robot of a run is told before it starts (the same for all robots).

    ``backtrack`` is the paper's backtracking height h (Sec 3.5; 0 means none).
    ``wait_timeout`` bounds, in virtual seconds, how long a robot waits for team mates at a
    rendezvous before it carries on alone (fault tolerance; ``None`` waits forever).
    ``params`` holds strategy-specific settings from the scenario file.
    """

    backtrack: int = 0
    wait_timeout: float | None = None
    params: dict[str, Any] = field(default_factory=dict)


Strategy = Callable[[Robot, StrategyConfig], Awaitable[None]]

STRATEGIES: dict[str, Strategy] = {}

# Modules that register strategies when imported; loaded lazily by get_strategy().
_BUILTIN_MODULES = (
    "circumnav.agents.strategies.circumnavigate",
    "circumnav.agents.strategies.distinguishable",
    "circumnav.agents.strategies.indistinguishable",
)


F = TypeVar("F", bound=Callable[..., Awaitable[None]])


def register_strategy(name: str) -> Callable[[F], F]:
    """Decorator: make ``fn`` available as ``--strategy name`` (its signature is kept)."""

    def deco(fn: F) -> F:
        STRATEGIES[name] = fn
        return fn

    return deco


def _load_builtins() -> None:
    for mod in _BUILTIN_MODULES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:  # a real import error inside the module must surface
                raise


def get_strategy(name: str) -> Strategy:
    """The strategy called ``name``; a :class:`UserError` naming the choices otherwise.

    ``package.module:function`` names a user's own strategy coroutine, imported on demand, so
    researchers can plug in a strategy without touching this package.
    """
    if ":" in name:
        return _import_strategy(name)
    _load_builtins()
    try:
        return STRATEGIES[name]
    except KeyError:
        known = ", ".join(sorted(STRATEGIES)) or "none"
        raise UserError(f"unknown strategy {name!r} (known: {known})") from None


def _import_strategy(spec: str) -> Strategy:
    mod_name, _, attr = spec.partition(":")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise UserError(f"strategy {spec!r}: cannot import {mod_name!r} ({exc})") from None
    fn = getattr(mod, attr, None)
    if fn is None or not callable(fn):
        raise UserError(f"strategy {spec!r}: {mod_name} has no callable {attr!r}")
    return fn  # type: ignore[no-any-return]
