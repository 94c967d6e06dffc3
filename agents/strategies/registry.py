"""The strategy registry: names to coroutine functions, in the style of ir-sim's behaviours."""

from __future__ import annotations

import importlib
import math
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Final, Literal, TypeVar

from circumnav.protocol.errors import UserError

if TYPE_CHECKING:  # the launcher checks names without the robot's machinery (numpy, VOs)
    from circumnav.agents.robot import Robot

#: ``wait_timeout`` value (the default): waits time out adaptively, see :class:`StrategyConfig`.
ADAPTIVE: Final = "adaptive"

#: What ``wait_timeout`` may be: a floor in virtual seconds, :data:`ADAPTIVE`, or ``None``.
WaitTimeout = float | Literal["adaptive"] | None

#: The adaptive floor: the longest wait for a team mate, in virtual seconds, before this robot
#: has seen any circumnavigation to scale its patience by. It is one long circumnavigation of the
#: largest map this project generates (the ``world`` map's largest continent has a perimeter of
#: 726 at speed 1), so a scout on its first obstacle is never given up on for being slow.
ADAPTIVE_FLOOR = 800.0


@dataclass(frozen=True)
class StrategyConfig:
    """What every robot of a run is told before it starts (the same for all robots).

    ``backtrack`` is the paper's backtracking height h (Sec 3.5; 0 means none).
    ``params`` holds strategy-specific settings from the scenario file.

    **Waiting for team mates** (``wait_timeout``; ``docs/algorithms.md``, "Waiting" and
    "Faults"). Every wait for a team mate -- for a scout's report, for the group at a gathering,
    for the gathering's leader -- lasts at most the robot's *patience*: the floor, or twice the
    longest circumnavigation the robot has seen so far (as scout or team mate), whichever is
    longer; at a gathering (Sec 3.5), with ``ADAPTIVE``, also at least ``GATHER_FACTOR`` times as
    long as the round had lasted (team mates come back from trips of their own). A robot whose
    patience runs out carries on without the missing mate.

    * ``ADAPTIVE`` (the default): the floor is :data:`ADAPTIVE_FLOOR`. The robot runs the
      paper's protocol exactly until a wait of its own times out -- evidence that a message was
      lost or a mate crashed -- and from then on the fault-tolerant protocol (acknowledged
      shares, a gathering also at h = 0, a new leader when the leader never comes). A fault-free
      run is therefore the paper's run, message for message, unless a scout takes longer than
      its team's patience (the golden runs of ``tests/golden`` pin this).
    * a number: the floor, in virtual seconds, no round-trip term, and the fault-tolerant
      protocol from the start (the rule as it was before the default became adaptive).
    * ``None``: wait forever and never switch (the paper's protocol, nothing else). A run with
      a crash or a lost message may then stall; the oracle ends it and says so.

    ``tolerant`` switches the fault-tolerant protocol on from the start also with ``ADAPTIVE``:
    the launcher sets it when the run injects faults (a team deployed on a lossy radio is
    configured for it; and a crash that nobody waits for, at h = 0, leaves no evidence).
    """

    backtrack: int = 0
    wait_timeout: WaitTimeout = ADAPTIVE
    tolerant: bool = False
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def patience_floor(self) -> float | None:
        """The floor of every wait for a team mate (virtual s); ``None``: waits are unbounded."""
        if self.wait_timeout is None:
            return None
        if self.wait_timeout == ADAPTIVE:
            return ADAPTIVE_FLOOR
        return float(self.wait_timeout)

    @property
    def adaptive(self) -> bool:
        """Whether patience also grows with the round trips seen (the default, see above)."""
        return self.wait_timeout == ADAPTIVE

    @property
    def tolerant_from_start(self) -> bool:
        """Whether the fault-tolerant protocol is on before any evidence of a fault."""
        if self.wait_timeout is None:
            return False
        return self.tolerant or self.wait_timeout != ADAPTIVE


def parse_wait_timeout(text: str | float | None) -> WaitTimeout:
    """``--wait-timeout`` / the scenario's ``wait_timeout``: a positive number of virtual
    seconds, ``adaptive`` (also ``null``/unset: the default) or ``none`` (wait forever).

    Raises :class:`UserError` naming the value otherwise.
    """
    if text is None:
        return ADAPTIVE
    if isinstance(text, bool):
        raise UserError(f"wait_timeout must be a positive number, adaptive or none, got {text!r}")
    if isinstance(text, int | float):
        value = float(text)
    else:
        word = text.strip().lower()
        if word == ADAPTIVE:
            return ADAPTIVE
        if word in ("none", "forever", "inf"):
            return None
        try:
            value = float(word)
        except ValueError:
            raise UserError(
                f"wait_timeout must be a positive number, adaptive or none, got {text!r}"
            ) from None
    if not (value > 0 and math.isfinite(value)):
        raise UserError(f"wait_timeout must be a positive number, adaptive or none, got {text!r}")
    return value


def format_wait_timeout(value: WaitTimeout) -> str:
    """The command-line spelling of ``value`` (inverse of :func:`parse_wait_timeout`)."""
    if value is None:
        return "none"
    if value == ADAPTIVE:
        return ADAPTIVE
    return repr(float(value))


Strategy = Callable[["Robot", StrategyConfig], Awaitable[None]]

STRATEGIES: dict[str, Strategy] = {}

# The built-in strategies and the module that registers each when imported. get_strategy()
# imports only the module it needs: the frontier baseline pulls in scipy.ndimage, which would
# cost every agent process (and the launcher) half a second of start-up it never uses.
_BUILTIN_MODULES = {
    "circumnavigate": "circumnav.agents.strategies.circumnavigate",
    "distinguishable": "circumnav.agents.strategies.distinguishable",
    "indistinguishable": "circumnav.agents.strategies.indistinguishable",
    "centralised": "circumnav.agents.strategies.centralised",
    "frontier": "circumnav.agents.strategies.frontier",
}

F = TypeVar("F", bound=Callable[..., Awaitable[None]])


def register_strategy(name: str) -> Callable[[F], F]:
    """Decorator: make ``fn`` available as ``--strategy name`` (its signature is kept)."""

    def deco(fn: F) -> F:
        STRATEGIES[name] = fn
        return fn

    return deco


def _load_builtins(names: tuple[str, ...] | None = None) -> None:
    """Import the modules of the built-in strategies ``names`` (all of them by default)."""
    for name, mod in _BUILTIN_MODULES.items():
        if (names is not None and name not in names) or name in STRATEGIES:
            continue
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
    _load_builtins((name,))
    try:
        return STRATEGIES[name]
    except KeyError:
        _load_builtins()
        known = ", ".join(sorted(STRATEGIES)) or "none"
        raise UserError(f"unknown strategy {name!r} (known: {known})") from None


def check_strategy(name: str) -> None:
    """Raise :func:`get_strategy`'s :class:`UserError` if ``name`` names no strategy, without
    importing a built-in one: the launcher checks the name before it starts the processes, and
    the strategy's module (the robot's machinery, numpy) is theirs to import."""
    if ":" in name or name not in _BUILTIN_MODULES:
        get_strategy(name)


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
