"""Envelopes: many per-robot messages in one Zenoh sample, flushed once per loop turn.

An agent process hosting hundreds of robots would otherwise make one Zenoh put per command, and
the oracle one per reply; at the paper's scale the per-sample cost (a Python call into Zenoh, a
callback back out, a loop wake-up) is most of the work. Within one turn of the asyncio loop a
:class:`Batcher` collects ``(key, payload)`` pairs per destination and sends each destination one
envelope. The keys inside are still the robots' own keys, and receivers hand every pair to the
same handlers as if it had arrived alone, so everything above this module -- dedup, recording,
the virtual clock -- is unchanged.

Wire form (msgpack): ``[ENVELOPE_VERSION, reply_to, [[key, payload], ...]]``. ``reply_to`` is the
sender's own inbox key, so the oracle learns where each robot's replies should go.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

import msgpack

from circumnav.protocol.errors import DecodeError

ENVELOPE_VERSION = 1
#: Pairs per envelope at most; a bigger turn is split (bounded memory for hostile peers too).
MAX_PAIRS = 4096
MAX_ENVELOPE = 16 * 1024 * 1024


def encode_envelope(reply_to: str, pairs: list[tuple[str, bytes]]) -> bytes:
    """Pack ``pairs`` with the sender's inbox key."""
    return msgpack.packb([ENVELOPE_VERSION, reply_to, pairs], use_bin_type=True)  # type: ignore[no-any-return]


def decode_envelope(payload: bytes) -> tuple[str, list[tuple[str, bytes]]]:
    """Unpack an envelope; raise :class:`DecodeError` on anything malformed."""
    if len(payload) > MAX_ENVELOPE:
        raise DecodeError(f"envelope of {len(payload)} bytes is over {MAX_ENVELOPE}")
    try:
        obj = msgpack.unpackb(payload, raw=False, use_list=True, strict_map_key=True)
    except Exception as exc:
        raise DecodeError(f"envelope is not msgpack: {type(exc).__name__}") from None
    if not isinstance(obj, list) or len(obj) != 3 or obj[0] != ENVELOPE_VERSION:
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
        """Send everything queued now."""
        self._scheduled = False
        pending, self._pending = self._pending, {}
        for dest, pairs in pending.items():
            for i in range(0, len(pairs), MAX_PAIRS):
                self._put(dest, encode_envelope(self.reply_to, pairs[i : i + MAX_PAIRS]))
                self.envelopes += 1
