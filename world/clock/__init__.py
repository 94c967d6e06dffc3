"""When commands are applied and events released: the scheduler and the two clocks.

* :mod:`.scheduler` -- one event heap with one deterministic key, robot and world events;
* :mod:`.lookahead` -- which events may be released together, from the bounds the motion model
  and the radio declare;
* :mod:`.base` -- what both clocks share; :mod:`.virtual` and :mod:`.realtime` -- how each waits.

:func:`make_clock` is the one place that maps a clock's name to its class.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Callable

    from circumnav.world.clock.base import Clock
    from circumnav.world.clock.lookahead import InfluenceBound
    from circumnav.world.clock.scheduler import Scheduler
    from circumnav.world.core import WorldCore

CLOCKS = ("virtual", "realtime")


def make_clock(
    name: str,
    core: WorldCore,
    scheduler: Scheduler,
    bound: Callable[[], InfluenceBound],
    scale: float = 1.0,
) -> Clock:
    """The clock called ``name`` (``virtual`` or ``realtime``) over ``core``.

    ``bound`` makes the lookahead bound (called only by a clock that looks ahead: the realtime
    clock releases each instant as it comes and needs none).
    """
    # Imported here: the clock modules import the core, which imports this package's lookahead.
    from circumnav.world.clock.realtime import RealtimeClock
    from circumnav.world.clock.virtual import VirtualClock

    if name == "virtual":
        return VirtualClock(core, scheduler, bound())
    if name == "realtime":
        return RealtimeClock(core, scheduler, scale=scale)
    raise ValueError(f"unknown clock {name!r} (known: {', '.join(CLOCKS)})")
