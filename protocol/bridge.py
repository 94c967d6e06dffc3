"""Hand samples from foreign threads (Zenoh's callback threads) to the asyncio loop, cheaply.

The naive bridge -- one ``loop.call_soon_threadsafe`` per sample -- costs a lock, a handle and a
self-pipe write per message, and tops out well below the tens of thousands of messages per second
a run needs. Here the foreign thread only appends to a :class:`collections.deque` (atomic under
the GIL) and wakes the loop *only if no drain is already pending*; one drain on the loop then
delivers everything queued, in arrival order.

Fairness: a drain handles at most the items present when it started (capped at ``batch``) and
re-schedules itself for the rest, so a flood of samples cannot starve the loop's other work.
"""

from __future__ import annotations

import asyncio
import logging
from collections import deque
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


class Delivery:
    """A destination of bridged items: a handler that can be switched off.

    ``active`` is checked when the item is delivered, not when it is queued, so undeclaring a
    subscription also discards what was already in flight for it.
    """

    __slots__ = ("active", "handler", "name")

    def __init__(self, handler: Callable[[str, Any], None], name: str) -> None:
        self.handler = handler
        self.name = name
        self.active = True


class LoopBridge:
    """A many-producer, loop-consumer queue of ``(delivery, key, value)`` items."""

    def __init__(self, loop: asyncio.AbstractEventLoop, batch: int = 4096) -> None:
        self._loop = loop
        self._batch = batch
        self._queue: deque[tuple[Delivery, str, Any]] = deque()
        self._scheduled = False
        self._closed = False
        #: Times a producer woke the loop; far fewer than items pushed when the bridge works.
        self.wakeups = 0

    def push(self, delivery: Delivery, key: str, value: Any) -> None:
        """Queue one item; safe to call from any thread."""
        if self._closed:
            return
        self._queue.append((delivery, key, value))
        # Unlocked check-then-set: two producers may both schedule a drain (harmless, the second
        # finds little or nothing to do), but none can be missed, because the drain clears the
        # flag *before* it starts popping.
        if not self._scheduled:
            self._scheduled = True
            self.wakeups += 1
            try:
                self._loop.call_soon_threadsafe(self._drain)
            except RuntimeError:  # the loop is closed: the process is shutting down
                self._closed = True

    def _drain(self) -> None:
        self._scheduled = False
        queue = self._queue
        n = min(len(queue), self._batch)
        for _ in range(n):
            delivery, key, value = queue.popleft()
            if not delivery.active:
                continue
            try:
                delivery.handler(key, value)
            except Exception:
                # A faulty handler must not take the transport down with it.
                log.exception("handler for %s failed on %s", delivery.name, key)
        if queue and not self._scheduled and not self._closed:
            self._scheduled = True
            self._loop.call_soon(self._drain)

    @property
    def pending(self) -> int:
        """Items queued but not yet delivered."""
        return len(self._queue)

    def close(self) -> None:
        """Drop everything queued and accept nothing more."""
        self._closed = True
        self._queue.clear()
