"""Payloads whose large parts are shared: one message to many listeners, carried once.

When a robot speaks to its team, the oracle puts the same message data into every listener's
reply. Each reply is a complete payload of its own (it is cached for re-sending and recorded as
the robot received it), but on the wire an agent process hosting hundreds of those listeners
would get hundreds of copies of the same data in one envelope. A :class:`SharedBytes` is such a
payload together with its *parts*, whose large pieces are the very data objects the listeners
share; an envelope (:mod:`circumnav.protocol.envelope`) carries each shared piece once and the
receiver puts every payload together again.
"""

from __future__ import annotations

from collections.abc import Sequence

#: Data at least this long is shared between the payloads of one envelope (bytes).
SHARE_MIN = 1024


class SharedBytes(bytes):
    """``bytes`` equal to ``b"".join(parts)``, where the large parts are shared objects."""

    parts: tuple[bytes, ...]


def with_shared(payload: bytes, pieces: Sequence[bytes]) -> bytes:
    """``payload`` as a :class:`SharedBytes` whose parts are ``pieces`` (in the order they occur
    in ``payload``, each at least :data:`SHARE_MIN` long) and the bytes between them.

    Pieces that do not occur in order are left inline. Without pieces, ``payload`` itself."""
    parts: list[bytes] = []
    at = 0
    for piece in pieces:
        if len(piece) < SHARE_MIN:
            continue
        i = payload.find(piece, at)
        if i < 0:
            continue
        if i > at:
            parts.append(payload[at:i])
        parts.append(piece)
        at = i + len(piece)
    if not parts:
        return payload
    if at < len(payload):
        parts.append(payload[at:])
    out = SharedBytes(payload)
    out.parts = tuple(parts)
    return out
