"""Fault injection: a transport wrapper that loses or duplicates outgoing messages on purpose.

Faults are drawn from a generator the caller passes in (derived from the run seed), never from a
global one, so the same seed and the same sequence of ``put`` calls give the same faults. Every
matching ``put`` consumes exactly two draws whatever happens, which keeps the fault sequence of
one key independent of how earlier faults came out. Each fault is reported through ``on_fault``
so that the run folder can record it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import msgpack
import numpy as np

from circumnav.protocol.transport import (
    DataHandler,
    LivelinessHandler,
    Subscription,
    Token,
    Transport,
)

FaultKind = Literal["drop", "duplicate"]


class UniformSource(Protocol):
    """What ``random.Random`` and ``numpy.random.Generator`` both offer: ``random()`` in [0, 1)."""

    def random(self) -> float: ...


@dataclass(frozen=True, slots=True)
class Fault:
    """One injected fault: ``kind`` happened to the ``index``-th matching put, on ``key``."""

    kind: FaultKind
    key: str
    payload: bytes
    index: int

    def to_payload(self) -> bytes:
        """A msgpack dict describing the fault, for a ``"fault"`` recording entry."""
        return msgpack.packb(  # type: ignore[no-any-return]
            {"fault": self.kind, "index": self.index, "payload": self.payload},
            use_bin_type=True,
        )


#: Streams of fault randomness, so that each kind of fault draws from its own generator.
STREAM_RADIO = 0xFA01
STREAM_LINK_ORACLE = 0xFA02
STREAM_LINK_ROBOT = 0xFA03


def fault_rng(seed: int, stream: int, *ids: int) -> np.random.Generator:
    """The generator of one fault stream (``ids``: e.g. the robot), derived from the run seed.

    Every process derives its own generators the same way from the same seed, so no random
    state has to be shared between processes and nothing draws from a global generator.
    """
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stream, *ids)))


def _everything(key: str) -> bool:
    return True


class FaultyTransport(Transport):
    """Wrap ``inner``; outgoing puts whose key satisfies ``match`` are dropped with probability
    ``loss`` or else sent twice with probability ``duplicate``.

    Subscriptions and liveliness pass through untouched: faults are injected on the sending side,
    which is where a lossy network would act for this process's peers.
    """

    def __init__(
        self,
        inner: Transport,
        rng: UniformSource,
        *,
        loss: float = 0.0,
        duplicate: float = 0.0,
        match: Callable[[str], bool] = _everything,
        on_fault: Callable[[Fault], None] | None = None,
    ) -> None:
        for name, p in (("loss", loss), ("duplicate", duplicate)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} probability {p} is not in [0, 1]")
        self.inner = inner
        self._rng = rng
        self.loss = loss
        self.duplicate = duplicate
        self._match = match
        self._on_fault = on_fault
        self._count = 0
        #: Number of faults injected so far, by kind.
        self.injected: dict[FaultKind, int] = {"drop": 0, "duplicate": 0}

    def _report(self, kind: FaultKind, key: str, payload: bytes, index: int) -> None:
        self.injected[kind] += 1
        if self._on_fault is not None:
            self._on_fault(Fault(kind, key, payload, index))

    def put(self, key: str, payload: bytes) -> None:
        if not self._match(key):
            self.inner.put(key, payload)
            return
        index = self._count
        self._count += 1
        u_loss = float(self._rng.random())
        u_dup = float(self._rng.random())
        if u_loss < self.loss:
            self._report("drop", key, payload, index)
            return
        self.inner.put(key, payload)
        if u_dup < self.duplicate:
            self._report("duplicate", key, payload, index)
            self.inner.put(key, payload)

    def subscribe(self, key_expr: str, handler: DataHandler) -> Subscription:
        return self.inner.subscribe(key_expr, handler)

    def declare_token(self, key: str) -> Token:
        return self.inner.declare_token(key)

    def watch_liveliness(
        self, key_expr: str, handler: LivelinessHandler, history: bool = True
    ) -> Subscription:
        return self.inner.watch_liveliness(key_expr, handler, history)

    async def close(self) -> None:
        await self.inner.close()
