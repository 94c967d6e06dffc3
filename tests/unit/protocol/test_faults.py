"""FaultyTransport: seeded, reported, deterministic loss and duplication."""

from __future__ import annotations

import asyncio
import random

import numpy as np
import pytest

from circumnav.protocol.faults import Fault, FaultyTransport
from circumnav.protocol.memory_transport import MemoryNetwork


def run_puts(rng: random.Random | np.random.Generator, n: int = 400) -> tuple[list, list]:
    net = MemoryNetwork(asyncio.new_event_loop())
    faults: list[Fault] = []
    t = FaultyTransport(
        net.connect(),
        rng,
        loss=0.2,
        duplicate=0.1,
        match=lambda key: key.endswith("/cmd"),
        on_fault=faults.append,
    )
    for i in range(n):
        t.put(f"r/robot/{i % 4}/cmd", i.to_bytes(2, "big"))
        t.put("r/oracle/status", b"s")  # never faulted: the predicate excludes it
    net.loop.close()
    return net.sent, faults


@pytest.mark.parametrize("make", [random.Random, np.random.default_rng])
def test_same_seed_same_faults(make) -> None:  # type: ignore[no-untyped-def]
    sent1, faults1 = run_puts(make(7))
    sent2, faults2 = run_puts(make(7))
    sent3, _ = run_puts(make(8))
    assert sent1 == sent2 and faults1 == faults2
    assert sent1 != sent3


def test_faults_are_reported_and_match_what_was_sent() -> None:
    sent, faults = run_puts(random.Random(1))
    drops = {f.index for f in faults if f.kind == "drop"}
    dups = {f.index for f in faults if f.kind == "duplicate"}
    assert 40 < len(drops) < 130 and 10 < len(dups) < 80  # around 20% and 8% of 400
    cmd_payloads = [int.from_bytes(p, "big") for k, p in sent if k.endswith("/cmd")]
    expected = []
    for i in range(400):
        if i in drops:
            continue
        expected += [i, i] if i in dups else [i]
    assert cmd_payloads == expected
    assert sum(1 for k, _ in sent if k == "r/oracle/status") == 400
    assert all(f.key.endswith("/cmd") for f in faults)


def test_fault_payload_is_a_msgpack_dict() -> None:
    import msgpack

    f = Fault("drop", "k", b"\x01", 3)
    assert msgpack.unpackb(f.to_payload()) == {"fault": "drop", "index": 3, "payload": b"\x01"}


def test_probabilities_are_checked() -> None:
    net = MemoryNetwork(asyncio.new_event_loop())
    with pytest.raises(ValueError, match="loss"):
        FaultyTransport(net.connect(), random.Random(0), loss=1.5)
    net.loop.close()


async def test_passes_subscriptions_and_tokens_through() -> None:
    net = MemoryNetwork()
    t = FaultyTransport(net.connect(), random.Random(0), loss=1.0)
    got: list[bytes] = []
    alive: list[tuple[str, bool]] = []
    t.subscribe("k", lambda k, p: got.append(p))
    t.watch_liveliness("a/*", lambda k, v: alive.append((k, v)))
    t.declare_token("a/1")
    net.connect().put("k", b"in")  # incoming traffic is never faulted
    t.put("k", b"out")  # outgoing is, and loss=1.0 drops it
    await asyncio.sleep(0)
    assert got == [b"in"] and alive == [("a/1", True)]
    assert t.injected == {"drop": 1, "duplicate": 0}
    await t.close()
