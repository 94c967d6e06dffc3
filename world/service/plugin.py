"""What the oracle's process runtime hands its plug-ins, and what it asks of them.

The runtime (:mod:`.runtime`) owns the transport, the session and the loop; everything else a
run's oracle process does -- publish status, watch robots join and leave, nudge a silent wire,
inject link faults, write the results -- is a plug-in. A plug-in is any object with
:meth:`Plugin.tick` (called once per turn of the loop, with the monotonic wall time) and
:meth:`Plugin.close` (called once at the end, whatever happened).
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from circumnav.protocol.transport import Subscription, Transport

if TYPE_CHECKING:
    from circumnav.world.service.options import ServiceOptions
    from circumnav.world.session import WorldSession


class Plugin(Protocol):
    """A part of the oracle process beside the runtime loop."""

    def tick(self, now: float) -> None:
        """One turn of the loop (``now``: ``time.monotonic()``)."""
        ...

    def close(self) -> None:
        """The run is over: release subscriptions and the like. Never raises."""
        ...


@dataclass
class RunContext:
    """The shared state of one oracle process."""

    session: WorldSession
    #: The transport as opened (status, subscriptions); replies may leave through a faulty one.
    transport: Transport
    run_id: str
    out_dir: Path
    options: ServiceOptions
    #: Set to make the loop turn at once (new input, a robot lost, the run over).
    wake: asyncio.Event
    #: Monotonic wall time the run started.
    started: float
    subscriptions: list[Subscription] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def subscribe(self, key_expr: str, handler: Any) -> None:
        """Subscribe for the whole run (undeclared by the runtime at the end)."""
        self.subscriptions.append(self.transport.subscribe(key_expr, handler))
