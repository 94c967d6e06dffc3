"""LoopBridge: foreign threads hand items to the loop in order, waking it sparingly."""

from __future__ import annotations

import asyncio
import logging
import threading

import pytest

from circumnav.protocol.bridge import Delivery, LoopBridge


async def wait_for(predicate, timeout: float = 5.0) -> None:  # type: ignore[no-untyped-def]
    deadline = asyncio.get_running_loop().time() + timeout
    while not predicate():
        assert asyncio.get_running_loop().time() < deadline, "timed out"
        await asyncio.sleep(0.001)


async def test_in_order_per_producer_from_threads_on_the_loop_thread() -> None:
    loop = asyncio.get_running_loop()
    bridge = LoopBridge(loop, batch=100)
    loop_thread = threading.get_ident()
    got: dict[str, list[int]] = {"a": [], "b": []}
    threads_seen: set[int] = set()

    def handler(key: str, value: int) -> None:
        threads_seen.add(threading.get_ident())
        got[key].append(value)

    delivery = Delivery(handler, "test")
    n = 20_000

    def produce(key: str) -> None:
        for i in range(n):
            bridge.push(delivery, key, i)

    producers = [threading.Thread(target=produce, args=(k,)) for k in ("a", "b")]
    for t in producers:
        t.start()
    await wait_for(lambda: len(got["a"]) == n and len(got["b"]) == n)
    for t in producers:
        t.join()
    assert got["a"] == list(range(n))
    assert got["b"] == list(range(n))
    assert threads_seen == {loop_thread}
    assert bridge.pending == 0


async def test_wakes_loop_once_per_burst() -> None:
    bridge = LoopBridge(asyncio.get_running_loop())
    got: list[int] = []
    delivery = Delivery(lambda k, v: got.append(v), "test")
    for i in range(1000):
        bridge.push(delivery, "k", i)
    await asyncio.sleep(0)
    assert got == list(range(1000))
    assert bridge.wakeups == 1


async def test_handler_exception_is_logged_and_delivery_continues(
    caplog: pytest.LogCaptureFixture,
) -> None:
    bridge = LoopBridge(asyncio.get_running_loop())
    got: list[int] = []

    def handler(key: str, value: int) -> None:
        if value == 1:
            raise ValueError("bad value")
        got.append(value)

    delivery = Delivery(handler, "flaky")
    with caplog.at_level(logging.ERROR, logger="circumnav.protocol.bridge"):
        for i in range(3):
            bridge.push(delivery, "k", i)
        await asyncio.sleep(0)
    assert got == [0, 2]
    assert "flaky" in caplog.text and "bad value" in caplog.text


async def test_inactive_delivery_and_closed_bridge_drop_items() -> None:
    bridge = LoopBridge(asyncio.get_running_loop())
    got: list[int] = []
    delivery = Delivery(lambda k, v: got.append(v), "x")
    bridge.push(delivery, "k", 1)
    delivery.active = False
    await asyncio.sleep(0)
    delivery.active = True
    bridge.close()
    bridge.push(delivery, "k", 2)
    await asyncio.sleep(0)
    assert got == []


async def test_large_backlog_is_drained_in_batches_without_starving_the_loop() -> None:
    bridge = LoopBridge(asyncio.get_running_loop(), batch=10)
    got: list[int] = []
    ticks = 0

    async def ticker() -> None:
        nonlocal ticks
        while True:
            ticks += 1
            await asyncio.sleep(0)

    task = asyncio.create_task(ticker())
    await asyncio.sleep(0)
    delivery = Delivery(lambda k, v: got.append(v), "x")
    for i in range(100):
        bridge.push(delivery, "k", i)
    await wait_for(lambda: len(got) == 100)
    task.cancel()
    assert got == list(range(100))
    assert ticks >= 5  # the loop kept running other work between batches
