"""Envelopes: many per-robot messages in one Zenoh sample, flushed once per loop turn.

An agent process hosting hundreds of robots would otherwise make one Zenoh put per command, and
the oracle one per reply; at the paper's scale the per-sample cost (a Python call into Zenoh, a
callback back out, a loop wake-up) is most of the work. Within one turn of the asyncio loop a
:class:`Batcher` collects payloads per destination key and sends each destination one envelope.
Each payload names its robot itself, and receivers hand every payload to the same handlers as if
it had arrived alone, so everything above this module -- dedup, recording, the virtual clock --
is unchanged.

The envelope names no sender and no reply address: the key it travels on does
(``.../host/<k>/cmd`` and ``.../host/<k>/obs``, see :mod:`circumnav.protocol.keys`), which is
what access control can vouch for. Two wire forms (msgpack):

* plain, :data:`ENVELOPE_VERSION`: ``[3, [payload, ...]]``;
* shared, :data:`SHARED_VERSION`, for replies that share message data (one robot speaking to
  many listeners of one process): ``[4, [payload or [part or index, ...], ...], [shared, ...]]``,
  which carries each shared part once (:mod:`circumnav.protocol.blobs`).

Versions 1 and 2 were earlier forms (1 named a reply address and inner keys; 2 meant the plain
form on one branch and the shared form with a reply address on another); they are refused, so a
process of an older build fails loudly instead of being half understood. An envelope is split
by payloads and by bytes, so none comes near :data:`MAX_ENVELOPE`.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import msgpack

from circumnav.protocol.blobs import SHARE_MIN, SharedBytes
from circumnav.protocol.errors import DecodeError

#: The plain form: no reply address and no inner keys.
ENVELOPE_VERSION = 3
#: The form whose payloads share parts (:mod:`circumnav.protocol.blobs`).
SHARED_VERSION = 4
#: Payloads per envelope at most; a bigger turn is split (bounded memory for hostile peers too).
MAX_ITEMS = 4096
MAX_ENVELOPE = 16 * 1024 * 1024
#: A turn's envelope to one destination is split once it holds this many bytes, well under
#: :data:`MAX_ENVELOPE` (a single payload is at most the codec's 4 MiB).
SPLIT_AT = 4 * 1024 * 1024
#: What the payloads of one shared envelope may add up to once put together (a hostile peer
#: cannot make a receiver allocate more by referring to one part many times).
MAX_EXPANDED = 16 * MAX_ENVELOPE
#: What one payload may be once put together.
MAX_PAYLOAD = 4 * 1024 * 1024 + 64 * 1024


def encode_envelope(payloads: list[bytes]) -> bytes:
    """Pack ``payloads`` into one envelope.

    Payloads that are :class:`~circumnav.protocol.blobs.SharedBytes` travel as their parts, each
    shared part once (the shared form); an envelope without any is the plain form.
    """
    if not any(isinstance(p, SharedBytes) for p in payloads):
        return _encode_plain(payloads)
    blobs: list[bytes] = []
    index: dict[int, int] = {}
    out: list[Any] = []
    for payload in payloads:
        if not isinstance(payload, SharedBytes):
            out.append(payload)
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
        out.append(parts)
    return msgpack.packb([SHARED_VERSION, out, blobs], use_bin_type=True)  # type: ignore[no-any-return]


def _encode_plain(payloads: list[bytes]) -> bytes:
    return msgpack.packb([ENVELOPE_VERSION, payloads], use_bin_type=True)  # type: ignore[no-any-return]


def decode_envelope(payload: bytes) -> list[bytes]:
    """Unpack an envelope; raise :class:`DecodeError` on anything malformed."""
    if len(payload) > MAX_ENVELOPE:
        raise DecodeError(f"envelope of {len(payload)} bytes is over {MAX_ENVELOPE}")
    try:
        obj = msgpack.unpackb(payload, raw=False, use_list=True, strict_map_key=True)
    except Exception as exc:
        raise DecodeError(f"envelope is not msgpack: {type(exc).__name__}") from None
    # type(): msgpack's true and 3.0 compare equal to the integer versions but are not them.
    version = obj[0] if isinstance(obj, list) and obj and type(obj[0]) is int else None
    if version == SHARED_VERSION and len(obj) == 3:
        return _decode_shared(obj[1], obj[2])
    if version != ENVELOPE_VERSION or len(obj) != 2:
        raise DecodeError(f"expected [{ENVELOPE_VERSION}, payloads] or [{SHARED_VERSION}, ...]")
    items = obj[1]
    if not isinstance(items, list) or len(items) > MAX_ITEMS:
        raise DecodeError("bad envelope body")
    for item in items:
        if not isinstance(item, bytes):
            raise DecodeError("an envelope entry must be a payload (bytes)")
    return items


def _decode_shared(items: Any, blobs: Any) -> list[bytes]:
    if (
        not isinstance(items, list)
        or len(items) > MAX_ITEMS
        or not isinstance(blobs, list)
        or not all(isinstance(b, bytes) for b in blobs)
    ):
        raise DecodeError("bad envelope body")
    out: list[bytes] = []
    total = 0
    for body in items:
        if isinstance(body, bytes):
            out.append(body)
            total += len(body)
            continue
        if not isinstance(body, list):
            raise DecodeError("an envelope entry must be a payload or its parts")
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
        out.append(b"".join(parts))
    return out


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
    """Collects payloads per destination key during one loop turn and sends one envelope each.

    ``put(dest, envelope_bytes)`` is the underlying transport's put. Call :meth:`add` from the
    loop thread only. With ``immediate`` every payload leaves at once in an envelope of its own.
    """

    def __init__(self, put: Callable[[str, bytes], None], *, immediate: bool = False):
        self._put = put
        self._immediate = immediate
        self._pending: dict[str, list[bytes]] = {}
        #: Destinations with a shared payload queued this turn (the others need no part sums).
        self._shared: set[str] = set()
        self._scheduled = False
        self.envelopes = 0
        self.messages = 0

    def add(self, dest: str, payload: bytes) -> None:
        """Queue ``payload`` for ``dest``, to go out at the end of this loop turn."""
        self.messages += 1
        if self._immediate:
            self._send(dest, [payload])
            return
        self._pending.setdefault(dest, []).append(payload)
        if type(payload) is not bytes:
            self._shared.add(dest)
        if not self._scheduled:
            self._scheduled = True
            asyncio.get_running_loop().call_soon(self.flush)

    def flush(self) -> None:
        """Send everything queued now: one envelope per destination, split when it would hold
        more than :data:`MAX_ITEMS` payloads or :data:`SPLIT_AT` bytes."""
        self._scheduled = False
        pending, self._pending = self._pending, {}
        shared, self._shared = self._shared, set()
        for dest, payloads in pending.items():
            if (
                dest not in shared
                and len(payloads) <= MAX_ITEMS
                and sum(map(len, payloads)) <= SPLIT_AT
            ):
                # Plain bytes that fit: one envelope, as the loop below would make it.
                self._put(dest, _encode_plain(payloads))
                self.envelopes += 1
                continue
            start, size, seen = 0, 0, set[int]()
            for i, payload in enumerate(payloads):
                add = _size(payload, seen)
                if i > start and (i - start >= MAX_ITEMS or size + add > SPLIT_AT):
                    self._send(dest, payloads[start:i])
                    start, seen = i, set()
                    add = _size(payload, seen)
                    size = 0
                size += add
            if start < len(payloads):
                self._send(dest, payloads[start:])

    def _send(self, dest: str, payloads: list[bytes]) -> None:
        self._put(dest, encode_envelope(payloads))
        self.envelopes += 1
