"""Envelopes: many per-robot messages in one Zenoh sample, flushed once per loop turn.

An agent process hosting hundreds of robots would otherwise make one Zenoh put per command, and
the oracle one per reply; at the paper's scale the per-sample cost (a Python call into Zenoh, a
callback back out, a loop wake-up) is most of the work. Within one turn of the asyncio loop a
:class:`Batcher` collects ``(key, payload)`` pairs per destination and sends each destination one
envelope. The keys inside are still the robots' own keys, and receivers hand every pair to the
same handlers as if it had arrived alone, so everything above this module -- dedup, recording,
the virtual clock -- is unchanged.

Wire form (msgpack): ``[ENVELOPE_VERSION, reply_to, [[key, payload], ...]]``. ``reply_to`` is the
sender's own inbox key, so the oracle learns where each robot's replies should go. Replies that
share message data (one robot speaking to many listeners of one process) travel in the shared
form, which carries each shared part once (:func:`encode_envelope`). An envelope is split by
pairs and by bytes, so none comes near :data:`MAX_ENVELOPE`.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import msgpack

from circumnav.protocol.blobs import SHARE_MIN, SharedBytes
from circumnav.protocol.errors import DecodeError

ENVELOPE_VERSION = 1
#: An envelope whose payloads share parts (:mod:`circumnav.protocol.blobs`).
SHARED_VERSION = 2
#: Pairs per envelope at most; a bigger turn is split (bounded memory for hostile peers too).
MAX_PAIRS = 4096
MAX_ENVELOPE = 16 * 1024 * 1024
#: A turn's envelope to one destination is split once it holds this many bytes, well under
#: :data:`MAX_ENVELOPE` (a single payload is at most the codec's 4 MiB).
SPLIT_AT = 4 * 1024 * 1024
#: What the payloads of one shared envelope may add up to once put together (a hostile peer
#: cannot make a receiver allocate more by referring to one part many times).
MAX_EXPANDED = 16 * MAX_ENVELOPE
#: What one payload may be once put together.
MAX_PAYLOAD = 4 * 1024 * 1024 + 64 * 1024


def encode_envelope(reply_to: str, pairs: list[tuple[str, bytes]]) -> bytes:
    """Pack ``pairs`` with the sender's inbox key.

    Payloads that are :class:`~circumnav.protocol.blobs.SharedBytes` travel as their parts, each
    shared part once (``[2, reply_to, [[key, [part or index, ...]], ...], [shared, ...]]``);
    an envelope without any is the plain form ``[1, reply_to, [[key, payload], ...]]``.
    """
    if not any(isinstance(p, SharedBytes) for _, p in pairs):
        return msgpack.packb([ENVELOPE_VERSION, reply_to, pairs], use_bin_type=True)  # type: ignore[no-any-return]
    blobs: list[bytes] = []
    index: dict[int, int] = {}
    out: list[list[Any]] = []
    for key, payload in pairs:
        if not isinstance(payload, SharedBytes):
            out.append([key, payload])
            continue
        parts: list[Any] = []
        for part in payload.parts:
            if len(part) < SHARE_MIN:
                parts.append(part)
                continue
            i = index.get(id(part))
            if i is None:
                i = index[id(part)] = len(blobs)
                blobs.append(part)
            parts.append(i)
        out.append([key, parts])
    return msgpack.packb([SHARED_VERSION, reply_to, out, blobs], use_bin_type=True)  # type: ignore[no-any-return]


def decode_envelope(payload: bytes) -> tuple[str, list[tuple[str, bytes]]]:
    """Unpack an envelope; raise :class:`DecodeError` on anything malformed."""
    if len(payload) > MAX_ENVELOPE:
        raise DecodeError(f"envelope of {len(payload)} bytes is over {MAX_ENVELOPE}")
    try:
        obj = msgpack.unpackb(payload, raw=False, use_list=True, strict_map_key=True)
    except Exception as exc:
        raise DecodeError(f"envelope is not msgpack: {type(exc).__name__}") from None
    # type(): msgpack's true and 1.0 compare equal to the integer versions but are not them.
    version = obj[0] if isinstance(obj, list) and obj and type(obj[0]) is int else None
    if version == SHARED_VERSION and len(obj) == 4:
        return _decode_shared(obj)
    if version != ENVELOPE_VERSION or len(obj) != 3:
        raise DecodeError("expected [version, reply_to, pairs]")
    _, reply_to, pairs = obj
    if not isinstance(reply_to, str) or not isinstance(pairs, list) or len(pairs) > MAX_PAIRS:
        raise DecodeError("bad envelope header")
    out: list[tuple[str, bytes]] = []
    for pair in pairs:
        if (
            not isinstance(pair, list)
            or len(pair) != 2
            or not isinstance(pair[0], str)
            or not isinstance(pair[1], bytes)
        ):
            raise DecodeError("an envelope entry must be [key, payload]")
        out.append((pair[0], pair[1]))
    return reply_to, out


def _decode_shared(obj: list[Any]) -> tuple[str, list[tuple[str, bytes]]]:
    _, reply_to, pairs, blobs = obj
    if (
        not isinstance(reply_to, str)
        or not isinstance(pairs, list)
        or len(pairs) > MAX_PAIRS
        or not isinstance(blobs, list)
        or not all(isinstance(b, bytes) for b in blobs)
    ):
        raise DecodeError("bad envelope header")
    out: list[tuple[str, bytes]] = []
    total = 0
    for pair in pairs:
        if not isinstance(pair, list) or len(pair) != 2 or not isinstance(pair[0], str):
            raise DecodeError("an envelope entry must be [key, payload]")
        key, body = pair
        if isinstance(body, bytes):
            out.append((key, body))
            total += len(body)
            continue
        if not isinstance(body, list):
            raise DecodeError("an envelope entry must be [key, payload or parts]")
        parts: list[bytes] = []
        size = 0
        for part in body:
            if type(part) is int:
                if not 0 <= part < len(blobs):
                    raise DecodeError(f"envelope part {part} of {len(blobs)}")
                part = blobs[part]
            elif not isinstance(part, bytes):
                raise DecodeError("an envelope part must be bytes or an index")
            size += len(part)
            if size > MAX_PAYLOAD:
                raise DecodeError(f"an envelope entry is over {MAX_PAYLOAD} bytes")
            parts.append(part)
        total += size
        if total > MAX_EXPANDED:
            raise DecodeError(f"an envelope's entries add up to over {MAX_EXPANDED} bytes")
        out.append((key, b"".join(parts)))
    return reply_to, out


def _size(payload: bytes, seen: set[int]) -> int:
    """Bytes ``payload`` adds to an envelope that already holds the shared parts ``seen``."""
    if not isinstance(payload, SharedBytes):
        return len(payload)
    n = 0
    for part in payload.parts:
        if len(part) < SHARE_MIN:
            n += len(part)
        elif id(part) not in seen:
            seen.add(id(part))
            n += len(part)
        else:
            n += 5
    return n


class Batcher:
    """Collects messages per destination during one loop turn and sends one envelope each.

    ``put(dest, envelope_bytes)`` is the underlying transport's put. Call :meth:`add` from the
    loop thread only.
    """

    def __init__(self, put: Callable[[str, bytes], None], reply_to: str):
        self._put = put
        self.reply_to = reply_to
        self._pending: dict[str, list[tuple[str, bytes]]] = {}
        self._scheduled = False
        self.envelopes = 0
        self.messages = 0

    def add(self, dest: str, key: str, payload: bytes) -> None:
        """Queue ``payload`` for ``key``, to go out to ``dest`` at the end of this loop turn."""
        self._pending.setdefault(dest, []).append((key, payload))
        self.messages += 1
        if not self._scheduled:
            self._scheduled = True
            asyncio.get_running_loop().call_soon(self.flush)

    def flush(self) -> None:
        """Send everything queued now: one envelope per destination, split when it would hold
        more than :data:`MAX_PAIRS` pairs or :data:`SPLIT_AT` bytes."""
        self._scheduled = False
        pending, self._pending = self._pending, {}
        for dest, pairs in pending.items():
            start, size, seen = 0, 0, set[int]()
            for i, (key, payload) in enumerate(pairs):
                add = len(key) + _size(payload, seen)
                if i > start and (i - start >= MAX_PAIRS or size + add > SPLIT_AT):
                    self._send(dest, pairs[start:i])
                    start, seen = i, set()
                    add = len(key) + _size(payload, seen)
                    size = 0
                size += add
            if start < len(pairs):
                self._send(dest, pairs[start:])

    def _send(self, dest: str, pairs: list[tuple[str, bytes]]) -> None:
        self._put(dest, encode_envelope(self.reply_to, pairs))
        self.envelopes += 1
