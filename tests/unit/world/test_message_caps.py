"""Caps on what one message and one reply may be, at the cap: a robot gets a refusal it can act
on, a listener hears everything however many speak at once, and no oversize reply is re-sent."""

from __future__ import annotations

import msgpack
import pytest

from circumnav.protocol import codec
from circumnav.protocol import messages as m
from circumnav.world import oracle as oracle_module
from circumnav.world.maps.generators import generate
from tests.unit.world.test_oracle_wire import Driver

CAP = m.MAX_MESSAGE


def _everyone_observes(d: Driver, robots: int) -> None:
    for rid in range(robots):
        d.cmd(rid, m.Observe())


def test_a_send_at_the_cap_is_heard_and_one_byte_more_is_refused() -> None:
    d = Driver(robots=2)
    _everyone_observes(d, 2)
    d.cmd(1, m.Wait(None))
    d.cmd(0, m.Send(b"x" * (CAP + 1), (1,)))
    refused = d.last(0).result
    assert isinstance(refused, m.Refused) and refused.code == "too_large"
    assert d.session.core.counters.sent == 0  # nothing was said
    d.cmd(0, m.Send(b"y" * CAP, (1,)))
    assert isinstance(d.last(0).result, m.Done)
    heard = d.last(1).result
    assert isinstance(heard, m.Messages) and [x.data for x in heard.messages] == [b"y" * CAP]


def test_many_speakers_to_one_listener_come_in_replies_under_the_budget() -> None:
    speakers, size = 9, 300 * 1024  # 2.7 MiB in all, said at the same instant
    d = Driver(robots=speakers + 1)
    _everyone_observes(d, speakers + 1)
    d.cmd(0, m.Wait(None))
    for rid in range(1, speakers + 1):
        d.cmd(rid, m.Send(bytes([rid]) * size, (0,)))
    for rid in range(1, speakers + 1):
        d.cmd(rid, m.Finish())
    heard: list[bytes] = []
    times = set()
    while len(heard) < speakers:
        reply = d.last(0)
        assert len(d.sent[0][-1]) < codec.MAX_PAYLOAD
        assert isinstance(reply.result, m.Messages) and reply.result.messages
        data = sum(len(x.data) for x in reply.result.messages)
        assert data <= m.MAX_MESSAGES_DATA + size
        heard += [x.data for x in reply.result.messages]
        times.add(reply.time)
        if len(heard) < speakers:
            d.cmd(0, m.Wait(None))  # the rest is waiting: the next wait returns it at once
    assert heard == [bytes([r]) * size for r in range(1, speakers + 1)]  # in order, each once
    assert len(times) == 1  # all at the instant they were said
    assert len({len(p) for p in d.sent[0][-4:]}) > 1  # it took several replies


def test_a_reply_over_the_payload_cap_is_a_refusal_and_never_resent_oversize(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # A map whose start vertex sees many bitangents: its observation is hundreds of bytes,
    # far more than a refusal, so the cap can be put right at the observation's size.
    d = Driver(robots=1, map_=generate("random", obstacles=40, seed=1))
    d.cmd(0, m.Observe())
    size = len(d.sent[0][-1])
    assert size > 200
    monkeypatch.setattr(oracle_module, "MAX_REPLY", size)  # exactly at the cap: still fine
    d.cmd(0, m.Observe())
    assert isinstance(d.last(0).result, m.Observation)
    monkeypatch.setattr(oracle_module, "MAX_REPLY", size - 1)  # one byte over
    cmd = d.cmd(0, m.Observe())
    refused = d.last(0).result
    assert isinstance(refused, m.Refused) and refused.code == "too_large"
    assert d.oracle.stats.oversize == 1
    for _ in range(3):  # the robot retransmits: the same refusal, never the oversize reply
        d.raw(0, cmd)
    assert d.sent[0][-1] == d.sent[0][-4] and len(d.sent[0][-1]) < size
    assert d.oracle.stats.oversize == 1
    assert d.session.metrics()["wire"]["oversize"] == 1


def test_messages_said_to_many_listeners_share_their_data_in_the_reply_payloads() -> None:
    d = Driver(robots=4)
    _everyone_observes(d, 4)
    for rid in (1, 2, 3):
        d.cmd(rid, m.Wait(None))
    data = msgpack.packb(list(range(2000)))
    d.cmd(0, m.Send(data, None))
    payloads = [d.sent[r][-1] for r in (1, 2, 3)]
    assert all(data in p for p in payloads)
    shared = [getattr(p, "parts", ()) for p in payloads]
    assert all(any(part is shared[0][1] for part in s) for s in shared)  # the same object
