"""Envelopes: many per-robot messages in one Zenoh sample, flushed once per loop turn.

An agent process hosting hundreds of robots would otherwise make one Zenoh put per command, and
the oracle one per reply; at the paper's scale the per-sample cost (a Python call into Zenoh, a
callback back out, a loop wake-up) is most of the work. Within one turn of the asyncio loop a
:class:`Batcher` collects payloads per destination key and sends each destination one envelope.
Each payload names its robot itself, and receivers hand every payload to the same handlers as if
it had arrived alone, so everything above this module -- dedup, recording, the virtual clock --
is unchanged.

Wire form (msgpack): ``[ENVELOPE_VERSION, [payload, ...]]``. The envelope names no sender and no
reply address: the key it travels on does (``.../host/<k>/cmd`` and ``.../host/<k>/obs``, see
:mod:`circumnav.protocol.keys`), which is what access control can vouch for.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

import msgpack

from circumnav.protocol.errors import DecodeError

#: 2: no reply address and no inner keys (the per-host key says who sent it and where to answer).
ENVELOPE_VERSION = 2
#: Payloads per envelope at most; a bigger turn is split (bounded memory for hostile peers too).
MAX_ITEMS = 4096
MAX_ENVELOPE = 16 * 1024 * 1024


def encode_envelope(payloads: list[bytes]) -> bytes:
    """Pack ``payloads`` into one envelope."""
    return msgpack.packb([ENVELOPE_VERSION, payloads], use_bin_type=True)  # type: ignore[no-any-return]


def decode_envelope(payload: bytes) -> list[bytes]:
    """Unpack an envelope; raise :class:`DecodeError` on anything malformed."""
    if len(payload) > MAX_ENVELOPE:
        raise DecodeError(f"envelope of {len(payload)} bytes is over {MAX_ENVELOPE}")
    try:
        obj = msgpack.unpackb(payload, raw=False, use_list=True, strict_map_key=True)
    except Exception as exc:
        raise DecodeError(f"envelope is not msgpack: {type(exc).__name__}") from None
    if not isinstance(obj, list) or len(obj) != 2 or obj[0] != ENVELOPE_VERSION:
        raise DecodeError(f"expected [{ENVELOPE_VERSION}, payloads]")
    items = obj[1]
    if not isinstance(items, list) or len(items) > MAX_ITEMS:
        raise DecodeError("bad envelope body")
    for item in items:
        if not isinstance(item, bytes):
            raise DecodeError("an envelope entry must be a payload (bytes)")
    return items


class Batcher:
    """Collects payloads per destination key during one loop turn and sends one envelope each.

    ``put(dest, envelope_bytes)`` is the underlying transport's put. Call :meth:`add` from the
    loop thread only. With ``immediate`` every payload leaves at once in an envelope of its own.
    """

    def __init__(self, put: Callable[[str, bytes], None], *, immediate: bool = False):
        self._put = put
        self._immediate = immediate
        self._pending: dict[str, list[bytes]] = {}
        self._scheduled = False
        self.envelopes = 0
        self.messages = 0

    def add(self, dest: str, payload: bytes) -> None:
        """Queue ``payload`` for ``dest``, to go out at the end of this loop turn."""
        self.messages += 1
        if self._immediate:
            self._put(dest, encode_envelope([payload]))
            self.envelopes += 1
            return
        self._pending.setdefault(dest, []).append(payload)
        if not self._scheduled:
            self._scheduled = True
            asyncio.get_running_loop().call_soon(self.flush)

    def flush(self) -> None:
        """Send everything queued now."""
        self._scheduled = False
        pending, self._pending = self._pending, {}
        for dest, payloads in pending.items():
            for i in range(0, len(payloads), MAX_ITEMS):
                self._put(dest, encode_envelope(payloads[i : i + MAX_ITEMS]))
                self.envelopes += 1
