"""Envelopes: round trips, hostile input, one envelope per destination per loop turn."""

from __future__ import annotations

import asyncio

import msgpack
import pytest
from hypothesis import given
from hypothesis import strategies as st

from circumnav.protocol.envelope import (
    ENVELOPE_VERSION,
    MAX_ITEMS,
    Batcher,
    decode_envelope,
    encode_envelope,
)
from circumnav.protocol.errors import DecodeError

payloads_st = st.lists(st.binary(max_size=50), max_size=20)


@given(payloads_st)
def test_round_trip(payloads: list[bytes]) -> None:
    assert decode_envelope(encode_envelope(payloads)) == payloads


@given(st.binary(max_size=300))
def test_garbage_is_a_decode_error(payload: bytes) -> None:
    try:
        decode_envelope(payload)
    except DecodeError:
        pass


@pytest.mark.parametrize(
    "obj",
    [
        [1, "circumnav/r/host/0/obs", [["k", b"v"]]],  # the old form, with a reply address
        [ENVELOPE_VERSION],
        [ENVELOPE_VERSION, b"x"],
        [ENVELOPE_VERSION, ["not bytes"]],
        [ENVELOPE_VERSION, [[b"k", b"v"]]],
        [ENVELOPE_VERSION, [b"v"] * (MAX_ITEMS + 1)],
        [ENVELOPE_VERSION, [b"v"], "extra"],
        {"a": 1},
    ],
)
def test_malformed_envelopes_are_refused(obj: object) -> None:
    with pytest.raises(DecodeError):
        decode_envelope(msgpack.packb(obj, use_bin_type=True))


async def test_one_envelope_per_destination_per_turn() -> None:
    sent: list[tuple[str, bytes]] = []
    b = Batcher(lambda d, p: sent.append((d, p)))
    for i in range(10):
        b.add("A", f"x{i}".encode())
    b.add("B", b"y")
    assert sent == []  # nothing before the loop turns
    await asyncio.sleep(0)
    assert [d for d, _ in sent] == ["A", "B"]
    assert decode_envelope(sent[0][1]) == [f"x{i}".encode() for i in range(10)]
    b.add("A", b"z")
    await asyncio.sleep(0)
    assert len(sent) == 3 and b.envelopes == 3 and b.messages == 12


async def test_big_turns_are_split() -> None:
    sent: list[bytes] = []
    b = Batcher(lambda d, p: sent.append(p))
    for i in range(MAX_ITEMS + 5):
        b.add("A", bytes([i % 256]))
    await asyncio.sleep(0)
    sizes = [len(decode_envelope(p)) for p in sent]
    assert sizes == [MAX_ITEMS, 5]


def test_immediate_batcher_sends_each_payload_alone() -> None:
    sent: list[tuple[str, bytes]] = []
    b = Batcher(lambda d, p: sent.append((d, p)), immediate=True)
    b.add("A", b"1")
    b.add("A", b"2")
    assert [decode_envelope(p) for _, p in sent] == [[b"1"], [b"2"]]
