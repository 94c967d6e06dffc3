"""MemoryTransport: the in-process fake behaves like the Zenoh transport seen from the loop."""

from __future__ import annotations

import asyncio
import logging

import pytest

from circumnav.protocol.memory_transport import MemoryNetwork, key_matches


async def settle() -> None:
    """Let every delivery already scheduled with call_soon run."""
    for _ in range(3):
        await asyncio.sleep(0)


@pytest.mark.parametrize(
    ("expr", "key", "expected"),
    [
        ("a/b/c", "a/b/c", True),
        ("a/b/c", "a/b", False),
        ("a/*/c", "a/b/c", True),
        ("a/*/c", "a/b/x/c", False),
        ("a/*", "a", False),
        ("a/**", "a", True),
        ("a/**", "a/b/c", True),
        ("**", "x/y", True),
        ("a/**/c", "a/c", True),
        ("a/**/c", "a/b/d/c", True),
        ("a/**/c", "a/b/d", False),
        ("circumnav/r/robot/*/cmd", "circumnav/r/robot/12/cmd", True),
        ("circumnav/r/robot/*/cmd", "circumnav/r/robot/12/obs", False),
    ],
)
def test_key_matches(expr: str, key: str, expected: bool) -> None:
    assert key_matches(expr, key) is expected


async def test_delivers_in_order_to_matching_subscribers_only() -> None:
    net = MemoryNetwork()
    a, b = net.connect(), net.connect()
    got: list[tuple[str, bytes]] = []
    other: list[tuple[str, bytes]] = []
    a.subscribe("r/robot/*/cmd", lambda k, p: got.append((k, p)))
    a.subscribe("r/robot/*/obs", lambda k, p: other.append((k, p)))
    for i in range(100):
        b.put(f"r/robot/{i % 3}/cmd", bytes([i]))
    assert got == []  # asynchronous, like the real thing
    await settle()
    assert [p[0] for _, p in got] == list(range(100))
    assert other == []
    assert len(net.sent) == 100


async def test_handler_runs_on_loop_thread_and_exceptions_are_survived(
    caplog: pytest.LogCaptureFixture,
) -> None:
    net = MemoryNetwork()
    t = net.connect()
    got: list[bytes] = []

    def flaky(key: str, payload: bytes) -> None:
        if payload == b"bad":
            raise RuntimeError("boom")
        got.append(payload)

    t.subscribe("k", flaky)
    with caplog.at_level(logging.ERROR):
        for p in (b"1", b"bad", b"2"):
            t.put("k", p)
        await settle()
    assert got == [b"1", b"2"]
    assert "boom" in caplog.text


async def test_undeclare_discards_in_flight_messages() -> None:
    net = MemoryNetwork()
    t = net.connect()
    got: list[bytes] = []
    sub = t.subscribe("k", lambda k, p: got.append(p))
    t.put("k", b"x")
    sub.undeclare()
    sub.undeclare()  # idempotent
    await settle()
    assert got == []


async def test_liveliness_history_appear_disappear_and_crash() -> None:
    net = MemoryNetwork()
    oracle, robot1, robot2 = net.connect(), net.connect(), net.connect()
    robot1.declare_token("run/alive/robot/1")
    events: list[tuple[str, bool]] = []
    oracle.watch_liveliness("run/alive/robot/*", lambda k, v: events.append((k, v)))
    await settle()
    assert events == [("run/alive/robot/1", True)]  # history
    token2 = robot2.declare_token("run/alive/robot/2")
    await settle()
    token2.undeclare()
    await settle()
    robot1.crash()
    await settle()
    assert events[1:] == [
        ("run/alive/robot/2", True),
        ("run/alive/robot/2", False),
        ("run/alive/robot/1", False),
    ]
    assert net.alive() == []


async def test_watch_without_history_sees_only_changes() -> None:
    net = MemoryNetwork()
    a = net.connect()
    a.declare_token("x/1")
    events: list[tuple[str, bool]] = []
    a.watch_liveliness("x/*", lambda k, v: events.append((k, v)), history=False)
    a.declare_token("x/2")
    await settle()
    assert events == [("x/2", True)]


async def test_closed_transport_refuses_work_and_receives_nothing() -> None:
    net = MemoryNetwork()
    a, b = net.connect(), net.connect()
    got: list[bytes] = []
    a.subscribe("k", lambda k, p: got.append(p))
    b.put("k", b"1")
    await a.close()
    await settle()
    assert got == []
    with pytest.raises(RuntimeError, match="closed"):
        a.put("k", b"2")


def test_bad_keys_are_refused() -> None:
    net = MemoryNetwork(asyncio.new_event_loop())
    t = net.connect()
    with pytest.raises(ValueError):
        t.put("a/*/b", b"")
    with pytest.raises(ValueError):
        t.subscribe("a/b*", lambda k, p: None)
    with pytest.raises(ValueError):
        t.declare_token("a//b")
    net.loop.close()
