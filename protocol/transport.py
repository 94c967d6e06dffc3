"""The transport interface: how one process publishes, subscribes and signals that it is alive.

The oracle and every robot agent hold one :class:`Transport`. Two implementations exist:

* :class:`~circumnav.protocol.zenoh_transport.ZenohTransport` (what :func:`open_transport`
  returns) -- real Eclipse Zenoh sessions between processes;
* :class:`~circumnav.protocol.memory_transport.MemoryTransport` -- an in-process fake for unit
  tests, with the same delivery guarantees seen from the loop.

Whatever the implementation, handlers run **on the asyncio loop thread**, one at a time, in the
order messages arrived, so callers never need locks. A handler that raises is logged and the
transport carries on.

Payloads are opaque bytes here; :mod:`circumnav.protocol.codec` gives them meaning, and key
expressions come from :mod:`circumnav.protocol.keys`.
"""

from __future__ import annotations

import abc
import asyncio
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

#: ``handler(key, payload)`` for data samples.
DataHandler = Callable[[str, bytes], None]
#: ``handler(key, alive)`` for liveliness changes: ``True`` when a token appears, ``False`` when
#: it goes away (undeclared, or its process died and the link closed or its lease expired).
LivelinessHandler = Callable[[str, bool], None]

Mode = Literal["peer", "client", "router"]

#: Zenoh's own default lease is 10 s. Three seconds notices a hung (not killed) peer much sooner;
#: a *killed* peer is noticed at once anyway because the OS closes its TCP connection.
DEFAULT_LEASE_MS = 3000
#: Keep-alive messages per lease period (Zenoh's default, 4, so one every 750 ms here).
DEFAULT_KEEP_ALIVE = 4


class Subscription(abc.ABC):
    """A live subscription; :meth:`undeclare` stops deliveries, including queued ones."""

    @abc.abstractmethod
    def undeclare(self) -> None:
        """Stop delivering to the handler. Idempotent."""


class Token(abc.ABC):
    """A liveliness token: watchers see it while this process holds it and its link is up."""

    @abc.abstractmethod
    def undeclare(self) -> None:
        """Withdraw the token (watchers see ``alive=False``). Idempotent."""


class Transport(abc.ABC):
    """One process's connection to the system. Handlers always run on the asyncio loop thread."""

    @abc.abstractmethod
    def put(self, key: str, payload: bytes) -> None:
        """Publish ``payload`` on the concrete ``key``.

        Does not wait for delivery. A publisher is declared once per key and cached. Under
        sustained overload the Zenoh implementation applies back-pressure (it blocks briefly
        rather than silently dropping), because losing a command would stall a robot.
        """

    def put_droppable(self, key: str, payload: bytes) -> None:
        """Publish ``payload`` on ``key`` where losing it is better than waiting: under
        congestion the Zenoh implementation drops it instead of blocking the caller (live-view
        frames: a slow watcher must never slow the run). Here: the same as :meth:`put`."""
        self.put(key, payload)

    @abc.abstractmethod
    def subscribe(self, key_expr: str, handler: DataHandler) -> Subscription:
        """Call ``handler(key, payload)`` on the loop for every sample matching ``key_expr``.

        ``key_expr`` may use Zenoh's ``*`` (one chunk) and ``**`` (any number of chunks).
        """

    @abc.abstractmethod
    def declare_token(self, key: str) -> Token:
        """Declare a liveliness token on ``key`` (e.g. :func:`.keys.robot_alive`)."""

    @abc.abstractmethod
    def watch_liveliness(
        self, key_expr: str, handler: LivelinessHandler, history: bool = True
    ) -> Subscription:
        """Call ``handler(key, alive)`` on the loop as tokens matching ``key_expr`` come and go.

        With ``history`` the tokens already present are reported first (as ``alive=True``).
        """

    @abc.abstractmethod
    async def close(self) -> None:
        """Undeclare everything and leave the network. Nothing is delivered afterwards."""


@dataclass(frozen=True)
class TransportConfig:
    """How to join the Zenoh network.

    The default is a peer on loopback with multicast scouting off: the oracle *listens* on an
    endpoint such as ``tcp/127.0.0.1:7556`` and agents *connect* to it, so no router is needed.
    ``config_file`` is a standard Zenoh json5 configuration; the explicit fields here override it
    (empty ``listen``/``connect`` leave the file's values alone).

    ``lease_ms`` bounds how long a silent (hung, partitioned) peer counts as alive; ``None`` keeps
    the value from the file or Zenoh's default.
    """

    mode: Mode = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    multicast_scouting: bool = False
    lease_ms: int | None = DEFAULT_LEASE_MS
    keep_alive: int | None = DEFAULT_KEEP_ALIVE


def open_transport(
    cfg: TransportConfig, loop: asyncio.AbstractEventLoop | None = None
) -> Transport:
    """Open a Zenoh session per ``cfg``; handlers will run on ``loop`` (default: the running one).

    Raises :class:`~circumnav.protocol.errors.UserError` for a bad endpoint, mode or config file.
    """
    # Imported here so that code using only the in-memory transport never loads Zenoh.
    from circumnav.protocol.zenoh_transport import ZenohTransport

    return ZenohTransport.open(cfg, loop)
