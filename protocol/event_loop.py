"""The event loop the oracle and the agent processes run on: uvloop where it is installed.

Every robot action costs the oracle and its agent process a few loop callbacks (a Zenoh sample
handed over from Zenoh's thread, a future resolved, a task resumed, an envelope flushed). uvloop
runs them on libuv, and the 576-robot benchmark ran 6-7% faster with it (docs/runtime.md).
It changes nothing else: the same asyncio API, the same order of callbacks within a turn.

``CIRCUMNAV_LOOP=asyncio`` in the environment selects the standard loop (for debugging, or to
compare); uvloop is not available on Windows, where the standard loop is used.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")

#: Environment variable that picks the loop: ``uvloop`` (default when installed) or ``asyncio``.
ENV = "CIRCUMNAV_LOOP"


def loop_name() -> str:
    """The loop :func:`run` will use."""
    if os.environ.get(ENV, "uvloop") == "asyncio":
        return "asyncio"
    try:
        import uvloop  # noqa: F401
    except ImportError:
        return "asyncio"
    return "uvloop"


def run(coro: Coroutine[Any, Any, T]) -> T:
    """Like :func:`asyncio.run`, on the loop :func:`loop_name` names."""
    if loop_name() == "asyncio":
        return asyncio.run(coro)
    import uvloop

    with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
        return runner.run(coro)
