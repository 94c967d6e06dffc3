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
    SHARED_VERSION,
    Batcher,
    decode_envelope,
    encode_envelope,
)
from circumnav.protocol.errors import DecodeError

payloads_st = st.lists(st.binary(max_size=50), max_size=20)


@given(payloads_st)
def test_round_trip(payloads: list[bytes]) -> None:
    assert decode_envelope(encode_envelope(payloads)) == payloads


def read_by_definition(obj: object) -> list[bytes] | None:
    """What an envelope says, from the wire forms' definitions; ``None`` if it is none.

    Plain: ``[3, [payload, ...]]``. Shared: ``[4, [body, ...], blobs]``, a body being bytes or a
    list of parts, each bytes or an index into blobs. Versions are integers (not true, not 3.0).
    Payloads here are far below the size caps.
    """
    if not isinstance(obj, list) or not obj or type(obj[0]) is not int:
        return None
    version, *rest = obj
    if version == 3 and len(rest) == 1:
        (items,) = rest
        blobs: list[object] | None = None
    elif version == 4 and len(rest) == 2:
        items, blobs = rest
        if not isinstance(blobs, list) or not all(isinstance(b, bytes) for b in blobs):
            return None
    else:
        return None
    if not isinstance(items, list) or len(items) > MAX_ITEMS:
        return None
    out = []
    for body in items:
        if isinstance(body, bytes):
            out.append(body)
            continue
        if blobs is None or not isinstance(body, list):
            return None
        parts = []
        for part in body:
            if type(part) is int and 0 <= part < len(blobs):
                parts.append(blobs[part])
            elif isinstance(part, bytes):
                parts.append(part)
            else:
                return None
        out.append(b"".join(parts))  # type: ignore[arg-type]
    return out


def _unpacked(payload: bytes) -> object:
    try:
        return msgpack.unpackb(payload, raw=False)
    except Exception:
        return None


def _check(payload: bytes) -> None:
    expected = read_by_definition(_unpacked(payload))
    if expected is not None:
        assert decode_envelope(payload) == expected
    else:
        with pytest.raises(DecodeError):
            decode_envelope(payload)


@given(st.binary(max_size=300))
def test_garbage_is_a_decode_error(payload: bytes) -> None:
    """Random bytes: refused with DecodeError (nothing else), unless they happen to be an
    envelope, which is then read exactly."""
    _check(payload)


leaf = st.none() | st.booleans() | st.integers(-2, 3) | st.floats(0, 2) | st.text(max_size=3)
near = st.recursive(
    leaf | st.binary(max_size=3),
    lambda inner: st.lists(inner, max_size=4),
    max_leaves=12,
)
bodies = st.binary(max_size=3) | st.lists(st.integers(-1, 3) | st.binary(max_size=2), max_size=3)


@given(
    st.sampled_from([3, True, 3.0, 4, 4.0, 1, 2, 0]),
    st.lists(bodies | leaf, max_size=4) | near,
    st.none() | st.lists(st.binary(max_size=3), max_size=3) | near,
    st.none() | leaf,
)
def test_near_envelopes_are_read_exactly_when_well_formed(
    version: object, items: object, blobs: object, extra: object
) -> None:
    """Both wire forms, with the odd wrong version type, body, part, blob or extra field."""
    obj = [version, items] + ([] if blobs is None else [blobs]) + ([] if extra is None else [extra])
    _check(msgpack.packb(obj, use_bin_type=True))


@pytest.mark.parametrize(
    "obj",
    [
        [1, "circumnav/r/host/0/obs", [["k", b"v"]]],  # the first form, with a reply address
        [2, [b"v"]],  # version 2 of either earlier build
        [2, "x", [["k", [0]]], [b"b" * 2000]],
        [True, [b"v"]],
        [3.0, [b"v"]],
        [4.0, [b"v"], []],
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


# ---- shared parts: one message to many listeners, once per envelope ----------------------------


def _shared_replies(data: bytes, listeners: int) -> list[bytes]:
    from circumnav.protocol import codec
    from circumnav.protocol import messages as msg

    delivered = msg.Delivered(7, data)  # one object, as the oracle delivers it to everyone
    return [
        codec.encode_reply(msg.Reply(r, 3, 1.5, msg.Messages((delivered,))))
        for r in range(listeners)
    ]


def test_a_message_to_many_listeners_is_carried_once() -> None:
    data = bytes(range(256)) * 200  # 51 kB
    payloads = _shared_replies(data, 333)
    envelope = encode_envelope(payloads)
    assert msgpack.unpackb(envelope)[0] == SHARED_VERSION
    assert len(envelope) < 2 * len(data)  # not 333 copies
    assert decode_envelope(envelope) == [bytes(p) for p in payloads]


@given(
    st.lists(st.binary(min_size=1000, max_size=3000), min_size=1, max_size=4),
    st.lists(st.tuples(st.integers(0, 3), st.binary(max_size=40)), max_size=12),
)
def test_shared_round_trip(pieces: list[bytes], layout: list[tuple[int, bytes]]) -> None:
    from circumnav.protocol.blobs import with_shared

    payloads = []
    for which, head in layout:
        piece = pieces[which % len(pieces)]
        payloads.append(with_shared(head + piece + head, [piece]))
    assert decode_envelope(encode_envelope(payloads)) == [bytes(p) for p in payloads]


@pytest.mark.parametrize(
    "obj",
    [
        [SHARED_VERSION, [[0]], []],  # a part that is not there
        [SHARED_VERSION, [[b"a", 1.5]], [b"b"]],  # a part that is neither bytes nor an index
        [SHARED_VERSION, [[0] * 300], [b"x" * 20_000]],  # one entry put together too big
        [SHARED_VERSION, [[0] * 200] * 100, [b"x" * 20_000]],  # all of them too big
        [SHARED_VERSION, [b"v"], [5]],
        [SHARED_VERSION, [[True]], [b"b"]],  # true is not the index 1
        [SHARED_VERSION, [b"v"]],  # no blobs
        [SHARED_VERSION, [b"v"] * (MAX_ITEMS + 1), []],
    ],
)
def test_malformed_shared_envelopes_are_refused(obj: object) -> None:
    with pytest.raises(DecodeError):
        decode_envelope(msgpack.packb(obj, use_bin_type=True))


async def test_a_turn_is_split_by_bytes_too() -> None:
    from circumnav.protocol.envelope import MAX_ENVELOPE, SPLIT_AT

    sent: list[bytes] = []
    b = Batcher(lambda d, p: sent.append(p))
    bigs = [bytes([i]) * (1024 * 1024) for i in range(20)]
    for big in bigs:  # 20 MiB to one destination in one turn: over the cap as one envelope
        b.add("A", big)
    await asyncio.sleep(0)
    assert len(sent) >= 5
    assert all(len(p) <= SPLIT_AT + 1024 * 1024 < MAX_ENVELOPE for p in sent)
    assert [x for p in sent for x in decode_envelope(p)] == bigs


async def test_shared_parts_count_once_when_splitting() -> None:
    """333 replies sharing one 51-kB message: one envelope (counted by payload, 17 MB, it would
    be split into five)."""
    sent: list[bytes] = []
    b = Batcher(lambda d, p: sent.append(p))
    payloads = _shared_replies(bytes(range(256)) * 200, 333)
    for p in payloads:
        b.add("A", p)
    await asyncio.sleep(0)
    assert len(sent) == 1
    assert decode_envelope(sent[0]) == [bytes(p) for p in payloads]


def _greedy_splits(sizes: list[int], max_items: int, split_at: int) -> list[int]:
    """How many payloads each envelope of one turn holds, by the definition: a new envelope
    starts when the next payload would make the open one hold over ``max_items`` payloads or
    ``split_at`` bytes (an empty one takes any payload)."""
    out: list[int] = []
    count = size = 0
    for n in sizes:
        if count and (count + 1 > max_items or size + n > split_at):
            out.append(count)
            count = size = 0
        count += 1
        size += n
    if count:
        out.append(count)
    return out


@given(st.lists(st.integers(0, 60), max_size=30), st.integers(1, 6), st.integers(1, 150))
def test_a_turn_of_plain_payloads_is_split_exactly_at_the_caps(
    sizes: list[int], max_items: int, split_at: int
) -> None:
    import circumnav.protocol.envelope as envelope

    async def turn() -> list[bytes]:
        sent: list[bytes] = []
        b = Batcher(lambda d, p: sent.append(p))
        for i, n in enumerate(sizes):
            b.add("A", bytes([i % 256]) * n)
        await asyncio.sleep(0)
        return sent

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(envelope, "MAX_ITEMS", max_items)
        mp.setattr(envelope, "SPLIT_AT", split_at)
        sent = asyncio.run(turn())
    assert [len(decode_envelope(p)) for p in sent] == _greedy_splits(sizes, max_items, split_at)
    assert [len(x) for p in sent for x in decode_envelope(p)] == sizes
