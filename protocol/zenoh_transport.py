"""The real transport: one Eclipse Zenoh session per process, bridged into asyncio.

Zenoh runs subscriber callbacks on its own threads. Each callback here does the least it can --
copy the key and payload out of the sample and push them onto a :class:`LoopBridge` -- and the
handlers proper run later on the loop thread (see :mod:`circumnav.protocol.bridge`).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import time
from typing import Any

import zenoh

from circumnav.protocol.bridge import Delivery, LoopBridge
from circumnav.protocol.errors import UserError
from circumnav.protocol.transport import (
    DataHandler,
    LivelinessHandler,
    Subscription,
    Token,
    Transport,
    TransportConfig,
)
from circumnav.protocol.zenoh_config import (
    build_zenoh_config,
    endpoint_listening,
    zenoh_error_line,
)

log = logging.getLogger(__name__)


class _ZenohSubscription(Subscription):
    def __init__(self, delivery: Delivery, subscriber: Any, owner: ZenohTransport) -> None:
        self._delivery = delivery
        self._subscriber = subscriber
        self._owner = owner

    def undeclare(self) -> None:
        if not self._delivery.active:
            return
        self._delivery.active = False  # also discards samples already queued on the bridge
        self._owner._forget(self)
        with contextlib.suppress(zenoh.ZError):  # the session is already closed
            self._subscriber.undeclare()


class _ZenohToken(Token):
    def __init__(self, token: zenoh.LivelinessToken, owner: ZenohTransport) -> None:
        self._token: zenoh.LivelinessToken | None = token
        self._owner = owner

    def undeclare(self) -> None:
        if self._token is None:
            return
        token, self._token = self._token, None
        self._owner._forget(self)
        with contextlib.suppress(zenoh.ZError):
            token.undeclare()


def _zenoh_call(what: str, key: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
    try:
        return fn(*args, **kwargs)
    except zenoh.ZError as exc:
        # Keys come from circumnav.protocol.keys, so a bad one is a programming error.
        raise ValueError(f"zenoh {what} {key!r}: {zenoh_error_line(exc)}") from None


class ZenohTransport(Transport):
    """A :class:`Transport` over one Zenoh session. Create it with :meth:`open`."""

    def __init__(self, session: zenoh.Session, loop: asyncio.AbstractEventLoop) -> None:
        self._session = session
        self._loop = loop
        self._bridge = LoopBridge(loop)
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._droppable: dict[str, zenoh.Publisher] = {}
        self._live: set[Subscription | Token] = set()
        self._closed = False

    @classmethod
    def open(
        cls, cfg: TransportConfig, loop: asyncio.AbstractEventLoop | None = None
    ) -> ZenohTransport:
        """Open a session per ``cfg``; bad configuration raises ``UserError``."""
        if loop is None:
            try:
                loop = asyncio.get_running_loop()
            except RuntimeError:
                raise RuntimeError(
                    "open_transport needs a loop: pass one or call it from a coroutine"
                ) from None
        config = build_zenoh_config(cfg)
        try:
            session = zenoh.open(config)
        except zenoh.ZError as exc:  # e.g. the listen port is taken
            raise UserError(f"cannot open zenoh session: {zenoh_error_line(exc)}") from None
        return cls(session, loop)

    @classmethod
    async def open_waiting(
        cls, cfg: TransportConfig, loop: asyncio.AbstractEventLoop, timeout: float
    ) -> ZenohTransport:
        """:meth:`open`, for a client that may start before its router: while nothing listens
        at the router's endpoint, retry for up to ``timeout`` seconds. A router that listens but
        refuses the session (credentials, certificate) is a ``UserError`` at once."""
        deadline = time.monotonic() + timeout
        refusals = 0
        while True:
            listening_before = _router_listening(cfg)
            try:
                return cls.open(cfg, loop)
            except UserError as exc:
                config = build_zenoh_config(cfg)
                if json.loads(config.get_json("mode")) != "client":
                    raise
                endpoints = _connect_endpoints(config)
                listening = [e for e in endpoints if endpoint_listening(e)]
                # A refusal counts only when the router listened before the attempt too, and
                # twice in a row: a router that was still starting (it listens a moment after
                # the attempt began) is retried, not taken for a wrong password.
                refusals = refusals + 1 if (listening and listening_before) else 0
                if refusals >= REFUSALS or not endpoints:
                    where = listening[0] if listening else "the router"
                    raise UserError(
                        f"{where} refused this session: wrong password, unknown user, or a "
                        f"missing or untrusted certificate ({exc})"
                    ) from None
                if time.monotonic() > deadline:
                    raise UserError(
                        f"no router listened at {', '.join(endpoints)} for {timeout:.0f} s"
                    ) from None
            await asyncio.sleep(0.1 if listening else 0.5)

    @property
    def session(self) -> zenoh.Session:
        """The underlying session, for what this interface does not cover."""
        return self._session

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("transport is closed")

    def _forget(self, thing: Subscription | Token) -> None:
        self._live.discard(thing)

    def put(self, key: str, payload: bytes) -> None:
        self._check_open()
        pub = self._publishers.get(key)
        if pub is None:
            # BLOCK, not Zenoh's default DROP: under load DROP loses messages silently.
            pub = _zenoh_call(
                "publisher",
                key,
                self._session.declare_publisher,
                key,
                congestion_control=zenoh.CongestionControl.BLOCK,
            )
            self._publishers[key] = pub
        pub.put(payload)

    def put_droppable(self, key: str, payload: bytes) -> None:
        self._check_open()
        pub = self._droppable.get(key)
        if pub is None:
            pub = _zenoh_call(
                "publisher",
                key,
                self._session.declare_publisher,
                key,
                congestion_control=zenoh.CongestionControl.DROP,
                priority=zenoh.Priority.DATA_LOW,
            )
            self._droppable[key] = pub
        pub.put(payload)

    def subscribe(self, key_expr: str, handler: DataHandler) -> Subscription:
        self._check_open()
        delivery = Delivery(handler, f"subscriber {key_expr}")
        push = self._bridge.push

        def on_sample(sample: zenoh.Sample) -> None:  # on a Zenoh thread: keep it minimal
            push(delivery, str(sample.key_expr), sample.payload.to_bytes())

        sub = _zenoh_call(
            "subscriber", key_expr, self._session.declare_subscriber, key_expr, on_sample
        )
        handle = _ZenohSubscription(delivery, sub, self)
        self._live.add(handle)
        return handle

    def declare_token(self, key: str) -> Token:
        self._check_open()
        token = _zenoh_call("token", key, self._session.liveliness().declare_token, key)
        handle = _ZenohToken(token, self)
        self._live.add(handle)
        return handle

    def watch_liveliness(
        self, key_expr: str, handler: LivelinessHandler, history: bool = True
    ) -> Subscription:
        self._check_open()
        delivery = Delivery(handler, f"liveliness {key_expr}")
        push = self._bridge.push
        put_kind = zenoh.SampleKind.PUT

        def on_change(sample: zenoh.Sample) -> None:
            push(delivery, str(sample.key_expr), sample.kind == put_kind)

        sub = _zenoh_call(
            "liveliness subscriber",
            key_expr,
            self._session.liveliness().declare_subscriber,
            key_expr,
            on_change,
            history=history,
        )
        handle = _ZenohSubscription(delivery, sub, self)
        self._live.add(handle)
        return handle

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._bridge.close()
        for thing in list(self._live):
            thing.undeclare()
        for pub in [*self._publishers.values(), *self._droppable.values()]:
            with contextlib.suppress(zenoh.ZError):
                pub.undeclare()
        self._publishers.clear()
        self._droppable.clear()
        # Closing flushes and tears down links; it can take a few milliseconds, so keep it off
        # the loop thread.
        await asyncio.to_thread(self._session.close)


#: Refusals in a row, by a router that listened before each attempt, that make a bad credential.
REFUSALS = 2


def _router_listening(cfg: TransportConfig) -> bool:
    """True if a client configuration's router accepts TCP connections right now."""
    try:
        config = build_zenoh_config(cfg)
    except UserError:
        return False  # open() reports the configuration's own error
    if json.loads(config.get_json("mode")) != "client":
        return False
    return any(endpoint_listening(e) for e in _connect_endpoints(config))


def _connect_endpoints(config: zenoh.Config) -> list[str]:
    """The endpoints a client configuration connects to (a list, or one list per mode)."""
    raw = json.loads(config.get_json("connect/endpoints"))
    if isinstance(raw, dict):
        raw = raw.get("client", [])
    return [e for e in raw if isinstance(e, str)] if isinstance(raw, list) else []
