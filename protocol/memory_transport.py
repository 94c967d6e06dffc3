"""An in-process fake of the Zenoh network, for unit tests.

A :class:`MemoryNetwork` plays the part of the Zenoh network; each :meth:`MemoryNetwork.connect`
gives one "process" its :class:`MemoryTransport`. Delivery goes through ``loop.call_soon``, so
like the real transport it is asynchronous, in order, and on the loop thread. Key expressions
support ``*`` (exactly one chunk) and ``**`` (zero or more chunks); Zenoh's intra-chunk ``$*``
is not supported. Closing a transport withdraws its tokens, which is what watchers see when a
real process dies.
"""

from __future__ import annotations

import asyncio
import logging
from collections import Counter
from collections.abc import Callable
from functools import cache, lru_cache
from typing import Any

from circumnav.protocol.transport import (
    DataHandler,
    LivelinessHandler,
    Subscription,
    Token,
    Transport,
)

log = logging.getLogger(__name__)


def _check_key(key: str) -> None:
    if not key or "*" in key or "$" in key or key.startswith("/") or key.endswith("/"):
        raise ValueError(f"{key!r} is not a concrete key")
    if "//" in key:
        raise ValueError(f"{key!r} has an empty chunk")


def _check_expr(key_expr: str) -> None:
    if not key_expr or key_expr.startswith("/") or key_expr.endswith("/") or "//" in key_expr:
        raise ValueError(f"{key_expr!r} is not a key expression")
    for chunk in key_expr.split("/"):
        if "*" in chunk and chunk not in ("*", "**"):
            raise ValueError(f"{key_expr!r}: only whole-chunk '*' and '**' are supported")


@lru_cache(maxsize=4096)
def key_matches(key_expr: str, key: str) -> bool:
    """Whether the concrete ``key`` is in the set ``key_expr`` denotes (Zenoh's wildcards)."""
    pattern = key_expr.split("/")
    chunks = key.split("/")

    @cache
    def match(i: int, j: int) -> bool:
        if i == len(pattern):
            return j == len(chunks)
        head = pattern[i]
        if head == "**":
            # Zero chunks, or swallow one and stay on "**".
            return match(i + 1, j) or (j < len(chunks) and match(i, j + 1))
        if j == len(chunks):
            return False
        return (head == "*" or head == chunks[j]) and match(i + 1, j + 1)

    return match(0, 0)


class _MemorySubscription(Subscription):
    def __init__(
        self, net: MemoryNetwork, owner: MemoryTransport, key_expr: str, handler: Any
    ) -> None:
        self.net = net
        self.owner = owner
        self.key_expr = key_expr
        self.handler = handler
        self.active = True

    def deliver(self, key: str, value: Any) -> None:
        if not self.active:  # undeclared after the put but before delivery
            return
        try:
            self.handler(key, value)
        except Exception:
            log.exception("handler for %s failed on %s", self.key_expr, key)

    def undeclare(self) -> None:
        if self.active:
            self.active = False
            self.net._remove(self)


class _MemoryToken(Token):
    def __init__(self, net: MemoryNetwork, owner: MemoryTransport, key: str) -> None:
        self.net = net
        self.owner = owner
        self.key = key
        self.active = True

    def undeclare(self) -> None:
        if self.active:
            self.active = False
            self.net._withdraw(self)


class MemoryNetwork:
    """The shared medium of several :class:`MemoryTransport` objects on one loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop | None = None) -> None:
        self._loop = loop
        self._data: list[_MemorySubscription] = []
        self._watchers: list[_MemorySubscription] = []
        self._tokens: Counter[str] = Counter()
        #: Every ``(key, payload)`` put on the network, in order: handy for assertions.
        self.sent: list[tuple[str, bytes]] = []

    @property
    def loop(self) -> asyncio.AbstractEventLoop:
        """The loop handlers run on (the running loop when first needed, unless given)."""
        if self._loop is None:
            self._loop = asyncio.get_running_loop()
        return self._loop

    def connect(self) -> MemoryTransport:
        """A new participant's transport."""
        return MemoryTransport(self)

    def alive(self) -> list[str]:
        """Keys of the tokens currently declared, sorted."""
        return sorted(k for k, n in self._tokens.items() if n > 0)

    def _schedule(self, subs: list[_MemorySubscription], key: str, value: Any) -> None:
        call_soon = self.loop.call_soon
        for sub in subs:
            if key_matches(sub.key_expr, key):
                call_soon(sub.deliver, key, value)

    def _put(self, key: str, payload: bytes) -> None:
        _check_key(key)
        self.sent.append((key, payload))
        self._schedule(self._data, key, payload)

    def _add(self, sub: _MemorySubscription, liveliness: bool, history: bool) -> None:
        _check_expr(sub.key_expr)
        (self._watchers if liveliness else self._data).append(sub)
        if liveliness and history:
            for key in self.alive():
                if key_matches(sub.key_expr, key):
                    self.loop.call_soon(sub.deliver, key, True)

    def _remove(self, sub: _MemorySubscription) -> None:
        for subs in (self._data, self._watchers):
            if sub in subs:
                subs.remove(sub)

    def _declare(self, token: _MemoryToken) -> None:
        _check_key(token.key)
        self._tokens[token.key] += 1
        if self._tokens[token.key] == 1:
            self._schedule(self._watchers, token.key, True)

    def _withdraw(self, token: _MemoryToken) -> None:
        self._tokens[token.key] -= 1
        if self._tokens[token.key] == 0:
            del self._tokens[token.key]
            self._schedule(self._watchers, token.key, False)


class MemoryTransport(Transport):
    """One participant of a :class:`MemoryNetwork`; same interface as the Zenoh transport."""

    def __init__(self, net: MemoryNetwork) -> None:
        self._net = net
        self._subs: list[_MemorySubscription] = []
        self._tokens: list[_MemoryToken] = []
        self._closed = False

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("transport is closed")

    def put(self, key: str, payload: bytes) -> None:
        self._check_open()
        self._net._put(key, bytes(payload))

    def _subscribe(
        self, key_expr: str, handler: Callable[[str, Any], None], liveliness: bool, history: bool
    ) -> Subscription:
        self._check_open()
        sub = _MemorySubscription(self._net, self, key_expr, handler)
        self._net._add(sub, liveliness, history)
        self._subs.append(sub)
        return sub

    def subscribe(self, key_expr: str, handler: DataHandler) -> Subscription:
        return self._subscribe(key_expr, handler, liveliness=False, history=False)

    def declare_token(self, key: str) -> Token:
        self._check_open()
        token = _MemoryToken(self._net, self, key)
        self._net._declare(token)
        self._tokens.append(token)
        return token

    def watch_liveliness(
        self, key_expr: str, handler: LivelinessHandler, history: bool = True
    ) -> Subscription:
        return self._subscribe(key_expr, handler, liveliness=True, history=history)

    def crash(self) -> None:
        """Vanish at once, as a SIGKILLed process does: tokens go, nothing more is delivered."""
        if self._closed:
            return
        self._closed = True
        for sub in self._subs:
            sub.undeclare()
        for token in self._tokens:
            token.undeclare()
        self._subs.clear()
        self._tokens.clear()

    async def close(self) -> None:
        self.crash()
