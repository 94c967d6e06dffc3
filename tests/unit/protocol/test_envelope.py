"""Envelopes: round trips, hostile input, one envelope per destination per loop turn."""

from __future__ import annotations

import asyncio

import msgpack
import pytest
from hypothesis import given
from hypothesis import strategies as st

from circumnav.protocol import keys
from circumnav.protocol.envelope import MAX_PAIRS, Batcher, decode_envelope, encode_envelope
from circumnav.protocol.errors import DecodeError

pairs_st = st.lists(st.tuples(st.text(max_size=30), st.binary(max_size=50)), max_size=20)


@given(st.text(max_size=40), pairs_st)
def test_round_trip(reply_to: str, pairs: list[tuple[str, bytes]]) -> None:
    assert decode_envelope(encode_envelope(reply_to, pairs)) == (reply_to, pairs)


def read_by_definition(obj: object) -> tuple[str, list[tuple[str, bytes]]] | None:
    """What an envelope says, from the wire forms' definitions; ``None`` if it is none.

    Plain: ``[1, reply_to, [[key, payload], ...]]``. Shared: ``[2, reply_to, [[key, body],
    ...], blobs]``, a body being bytes or a list of parts, each bytes or an index into blobs.
    Versions are integers (not true, not 1.0). Payloads here are far below the size caps.
    """
    if not isinstance(obj, list) or not obj or type(obj[0]) is not int:
        return None
    version, *rest = obj
    if version == 1 and len(rest) == 2:
        reply_to, pairs = rest
        blobs: list[object] | None = None
    elif version == 2 and len(rest) == 3:
        reply_to, pairs, blobs = rest
        if not isinstance(blobs, list) or not all(isinstance(b, bytes) for b in blobs):
            return None
    else:
        return None
    if not isinstance(reply_to, str) or not isinstance(pairs, list) or len(pairs) > MAX_PAIRS:
        return None
    out = []
    for pair in pairs:
        if not isinstance(pair, list) or len(pair) != 2 or not isinstance(pair[0], str):
            return None
        key, body = pair
        if isinstance(body, bytes):
            out.append((key, body))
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
        out.append((key, b"".join(parts)))  # type: ignore[arg-type]
    return reply_to, out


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
    st.sampled_from([1, True, 1.0, 2, 2.0, 0]),
    st.text(max_size=5) | leaf,
    st.lists(st.lists(st.text(max_size=3) | bodies | leaf, max_size=3), max_size=4) | near,
    st.none() | st.lists(st.binary(max_size=3), max_size=3) | near,
)
def test_near_envelopes_are_read_exactly_when_well_formed(
    version: object, reply_to: object, pairs: object, blobs: object
) -> None:
    """Both wire forms, with the odd wrong version type, header, pair, part or blob."""
    obj = [version, reply_to, pairs] + ([] if blobs is None else [blobs])
    _check(msgpack.packb(obj, use_bin_type=True))


@pytest.mark.parametrize(
    "obj",
    [
        [2, "x", []],
        [1, 5, []],
        [1, "x", [["k"]]],
        [1, "x", [["k", "not bytes"]]],
        [1, "x", [[b"k", b"v"]]],
        [1, "x", [["k", b"v"]] * (MAX_PAIRS + 1)],
        {"a": 1},
    ],
)
def test_malformed_envelopes_are_refused(obj: object) -> None:
    with pytest.raises(DecodeError):
        decode_envelope(msgpack.packb(obj, use_bin_type=True))


async def test_one_envelope_per_destination_per_turn() -> None:
    sent: list[tuple[str, bytes]] = []
    b = Batcher(lambda d, p: sent.append((d, p)), "me")
    for i in range(10):
        b.add("A", f"k{i}", b"x")
    b.add("B", "kb", b"y")
    assert sent == []  # nothing before the loop turns
    await asyncio.sleep(0)
    assert [d for d, _ in sent] == ["A", "B"]
    assert decode_envelope(sent[0][1]) == ("me", [(f"k{i}", b"x") for i in range(10)])
    b.add("A", "again", b"z")
    await asyncio.sleep(0)
    assert len(sent) == 3 and b.envelopes == 3 and b.messages == 12


async def test_big_turns_are_split() -> None:
    sent: list[bytes] = []
    b = Batcher(lambda d, p: sent.append(p), "me")
    for i in range(MAX_PAIRS + 5):
        b.add("A", "k", bytes([i % 256]))
    await asyncio.sleep(0)
    sizes = [len(decode_envelope(p)[1]) for p in sent]
    assert sizes == [MAX_PAIRS, 5]


def test_only_host_inboxes_are_reply_addresses() -> None:
    assert keys.is_host_inbox("r1", keys.host_inbox("r1", "123-0"))
    for bad in [
        keys.host_inbox("r2", "123-0"),
        keys.robot_obs("r1", 3),
        "circumnav/r1/host/a/b/inbox",
        "circumnav/r1/host//inbox",
        "circumnav/r1/host/*/inbox",
    ]:
        assert not keys.is_host_inbox("r1", bad), bad


# ---- shared parts: one message to many listeners, once per envelope ----------------------------


def _shared_replies(data: bytes, listeners: int) -> list[tuple[str, bytes]]:
    from circumnav.protocol import codec
    from circumnav.protocol import messages as msg

    delivered = msg.Delivered(7, data)  # one object, as the oracle delivers it to everyone
    return [
        (f"k{r}", codec.encode_reply(msg.Reply(r, 3, 1.5, msg.Messages((delivered,)))))
        for r in range(listeners)
    ]


def test_a_message_to_many_listeners_is_carried_once() -> None:
    data = bytes(range(256)) * 200  # 51 kB
    pairs = _shared_replies(data, 333)
    envelope = encode_envelope("me", pairs)
    assert len(envelope) < 2 * len(data)  # not 333 copies
    assert decode_envelope(envelope) == ("me", [(k, bytes(p)) for k, p in pairs])


@given(
    st.lists(st.binary(min_size=1000, max_size=3000), min_size=1, max_size=4),
    st.lists(st.tuples(st.integers(0, 3), st.binary(max_size=40)), max_size=12),
)
def test_shared_round_trip(pieces: list[bytes], layout: list[tuple[int, bytes]]) -> None:
    from circumnav.protocol.blobs import with_shared

    pairs = []
    for i, (which, head) in enumerate(layout):
        piece = pieces[which % len(pieces)]
        payload = head + piece + head
        pairs.append((f"k{i}", with_shared(payload, [piece])))
    assert decode_envelope(encode_envelope("me", pairs)) == (
        "me",
        [(k, bytes(p)) for k, p in pairs],
    )


@pytest.mark.parametrize(
    "obj",
    [
        [2, "x", [["k", [0]]], []],  # a part that is not there
        [2, "x", [["k", [b"a", 1.5]]], [b"b"]],  # a part that is neither bytes nor an index
        [2, "x", [["k", [0] * 300]], [b"x" * 20_000]],  # one entry put together too big
        [2, "x", [["k", [0] * 200]] * 100, [b"x" * 20_000]],  # all of them too big
        [2, "x", [["k", b"v"]], [5]],
    ],
)
def test_malformed_shared_envelopes_are_refused(obj: object) -> None:
    with pytest.raises(DecodeError):
        decode_envelope(msgpack.packb(obj, use_bin_type=True))


async def test_a_turn_is_split_by_bytes_too() -> None:
    from circumnav.protocol.envelope import MAX_ENVELOPE, SPLIT_AT

    sent: list[bytes] = []
    b = Batcher(lambda d, p: sent.append(p), "me")
    big = b"z" * (1024 * 1024)
    for i in range(20):  # 20 MiB to one destination in one turn: over the cap as one envelope
        b.add("A", f"k{i}", big)
    await asyncio.sleep(0)
    assert len(sent) >= 5
    assert all(len(p) <= SPLIT_AT + len(big) < MAX_ENVELOPE for p in sent)
    got = [pair for p in sent for pair in decode_envelope(p)[1]]
    assert got == [(f"k{i}", big) for i in range(20)]
