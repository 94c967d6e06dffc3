"""Record every message the oracle receives and sends into an MCAP file, and read it back.

Layout (see ``docs/recording.md`` for why MCAP):

* one MCAP channel per ``(key, kind)``: topic = the Zenoh key, channel metadata
  ``{"kind": kind}``, message encoding ``"msgpack"``, no schema (the codec is the schema);
* each message's data is the payload exactly as it went over the wire;
* ``log_time`` is the **wall** clock (ns since the Unix epoch), so Foxglove and the ``mcap``
  tool show the real timeline; ``publish_time`` is the run's **virtual** time in ns;
* the run's metadata (seed, config...) is an MCAP Metadata record named ``"circumnav"``.

Crash tolerance: messages are written in small zstd chunks, and a chunk is closed and flushed to
the OS at least every ``flush_interval`` seconds, so a killed oracle loses at most that much of
its tail. :func:`read_recording` reads a truncated file up to its last intact chunk.
"""

from __future__ import annotations

import asyncio
import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import IO, Any, Literal

import msgpack
from mcap.exceptions import InvalidMagic
from mcap.records import Channel, Chunk, Footer, Message, Metadata
from mcap.stream_reader import StreamReader

from circumnav.protocol.errors import UserError
from circumnav.protocol.mcap_writer import FastWriter

log = logging.getLogger(__name__)

Kind = Literal[
    "rx", "tx", "tx-chain", "rx-dup", "tx-dup", "rx-bad", "rx-refused", "fault", "event", "status"
]
#: What each kind of record means.
KINDS: dict[str, str] = {
    "rx": "a command received and applied",
    "tx": "a reply sent",
    "tx-chain": "a boundary chain's step released, its reply not sent (realtime clock only)",
    "rx-dup": "a duplicate command received (not applied again)",
    "tx-dup": "a cached reply sent again (answering a duplicate, or a lost reply re-sent)",
    "status": "a progress status published for operators",
    "rx-bad": "an undecodable payload received",
    "rx-refused": "a join or command refused: another host's robot, another run or session",
    "fault": "a fault injected by the transport (payload: msgpack dict)",
    "event": "oracle bookkeeping such as a robot joining or crashing (payload: msgpack dict)",
}
METADATA_NAME = "circumnav"
PROFILE = "circumnav"
ENCODING = "msgpack"

#: Uncompressed bytes per chunk. Small chunks bound what a crash loses; 64 KiB still compresses
#: well and costs little (about 230k messages/s measured on this machine).
CHUNK_SIZE = 64 * 1024
#: Close the open chunk at least this often (wall seconds), however slowly messages come.
FLUSH_INTERVAL = 0.2
#: A damaged length field must not make the reader allocate gigabytes.
_RECORD_SIZE_LIMIT = 256 * 1024 * 1024


def _ns(seconds: float, what: str) -> int:
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f"{what} {seconds!r} must be a finite, non-negative number of seconds")
    return round(seconds * 1e9)


def check_metadata(metadata: Mapping[str, str]) -> None:
    """Refuse recording metadata that is not a mapping of strings to strings (TypeError)."""
    for k, v in metadata.items():
        if not isinstance(k, str) or not isinstance(v, str):
            raise TypeError(f"recording metadata must map str to str, got {k!r}: {v!r}")


class Recorder:
    """Append-only MCAP recorder for one run. Not thread-safe: use it from the loop thread.

    ``metadata`` (string to string, e.g. seed and config) is stored once at the start. Call
    :meth:`close` at the end to write the index; an unclosed file is still readable.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        metadata: Mapping[str, str],
        *,
        chunk_size: int = CHUNK_SIZE,
        flush_interval: float = FLUSH_INTERVAL,
    ) -> None:
        check_metadata(metadata)
        self.path = os.fspath(path)
        self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 -- closed by close()
        # Same file as mcap.writer.Writer(chunk_size, ZSTD) would write, several times faster
        # per message (see circumnav.protocol.mcap_writer).
        self._writer = FastWriter(self._file, chunk_size=chunk_size)
        self._writer.start(profile=PROFILE, library="circumnav")
        self._writer.add_metadata(METADATA_NAME, dict(metadata))
        self._channels: dict[tuple[str, str], int] = {}
        self._flush_interval = flush_interval
        self._last_flush = time.monotonic()
        self._closed = False
        #: Messages recorded so far.
        self.count = 0
        self._file.flush()

    def record(
        self, kind: str, key: str, payload: bytes, vtime: float, wall: float | None = None
    ) -> None:
        """Append one message; ``kind`` is one of :data:`KINDS` (checked), ``wall`` defaults
        to now (``time.time()``)."""
        if self._closed:
            raise RuntimeError(f"recorder {self.path} is closed")
        channel = self._channels.get((key, kind))
        if channel is None:
            # A known (key, kind) pair was checked when its channel was made.
            if kind not in KINDS:
                raise ValueError(f"unknown record kind {kind!r}; one of {', '.join(KINDS)}")
            channel = self._writer.register_channel(
                topic=key, message_encoding=ENCODING, schema_id=0, metadata={"kind": kind}
            )
            self._channels[(key, kind)] = channel
        w = time.time() if wall is None else wall
        if not (0.0 <= w < math.inf and 0.0 <= vtime < math.inf):  # NaN fails too
            _ns(w, "wall time")
            _ns(vtime, "virtual time")
        self._writer.add_message(
            channel, round(w * 1e9), bytes(payload), round(vtime * 1e9), self.count & 0xFFFFFFFF
        )
        self.count += 1
        now = time.monotonic()
        if now - self._last_flush >= self._flush_interval:
            self.flush(now)

    def record_event(
        self, key: str, data: Mapping[str, Any], vtime: float, wall: float | None = None
    ) -> None:
        """Record oracle bookkeeping: ``data`` is stored as a msgpack dict."""
        self.record("event", key, msgpack.packb(dict(data), use_bin_type=True), vtime, wall)

    def record_all(self, items: list[tuple[str, str, bytes, float, float]]) -> None:
        """:meth:`record` of each ``(kind, key, payload, vtime, wall)`` in turn (the same
        checks and the same messages), without a call per message: a run records two per
        action. The chunk is closed by time once per call (a turn's records), not per message."""
        if self._closed:
            raise RuntimeError(f"recorder {self.path} is closed")
        channels = self._channels
        inf = math.inf
        run: list[tuple[int, int, bytes, int, int]] = []
        count = self.count
        for kind, key, payload, vtime, w in items:
            channel = channels.get((key, kind))
            if channel is None:
                # A new channel: its record goes into the chunk here, so what came first does.
                self._writer.add_messages(run)
                run = []
                self.count = count
                self.record(kind, key, payload, vtime, w)
                count = self.count
                continue
            if not (0.0 <= w < inf and 0.0 <= vtime < inf):  # NaN fails too
                self._writer.add_messages(run)  # what came before is written, as record() does
                self.count = count
                _ns(w, "wall time")
                _ns(vtime, "virtual time")
            run.append(
                (channel, round(w * 1e9), bytes(payload), round(vtime * 1e9), count & 0xFFFFFFFF)
            )
            count += 1
        self._writer.add_messages(run)
        self.count = count
        now = time.monotonic()
        if now - self._last_flush >= self._flush_interval:
            self.flush(now)

    def flush(self, now: float | None = None) -> None:
        """Close the open chunk and hand everything to the OS now (e.g. when the run is idle)."""
        if self._closed:
            return
        self._writer.flush()
        self._last_flush = time.monotonic() if now is None else now

    def close(self) -> None:
        """Write the summary and index and close the file. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class TurnQueue:
    """Records queued during a loop turn and handed on one loop iteration later.

    The oracle's loop thread is the critical path of every virtual-clock batch: the robots wait
    for its replies. :meth:`record` only checks and queues the message; :meth:`write_queued` runs
    one loop iteration later, so the replies queued in the same turn
    (:class:`~.envelope.Batcher`) go out first and the writing overlaps the robots' computing.
    Records keep their order. Subclasses say where the queue goes (:meth:`_hand_on`).

    Use it from the loop thread only.
    """

    def __init__(self, path: str | os.PathLike[str], loop: asyncio.AbstractEventLoop):
        self.path = os.fspath(path)
        self._loop = loop
        self._queue: list[tuple[str, str, bytes, float, float]] = []
        self._scheduled = False
        self._closed = False

    def record(
        self, kind: str, key: str, payload: bytes, vtime: float, wall: float | None = None
    ) -> None:
        """Queue one message (checked at once, as :meth:`Recorder.record` checks it)."""
        if self._closed:
            raise RuntimeError(f"recorder {self.path} is closed")
        if kind not in KINDS:
            raise ValueError(f"unknown record kind {kind!r}; one of {', '.join(KINDS)}")
        if not 0.0 <= vtime < math.inf:  # NaN fails too
            _ns(vtime, "virtual time")
        self._queue.append((kind, key, payload, vtime, time.time() if wall is None else wall))
        if not self._scheduled:
            self._scheduled = True
            # Two hops: what this turn scheduled (the replies' envelopes) runs first.
            self._loop.call_soon(self._loop.call_soon, self.write_queued)

    def record_event(
        self, key: str, data: Mapping[str, Any], vtime: float, wall: float | None = None
    ) -> None:
        """Queue oracle bookkeeping (see :meth:`Recorder.record_event`)."""
        self.record("event", key, msgpack.packb(dict(data), use_bin_type=True), vtime, wall)

    def write_queued(self) -> None:
        """Hand everything queued on now."""
        self._scheduled = False
        if self._queue:
            queue, self._queue = self._queue, []
            self._hand_on(queue)

    def _hand_on(self, queue: list[tuple[str, str, bytes, float, float]]) -> None:
        raise NotImplementedError

    def __enter__(self) -> TurnQueue:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        raise NotImplementedError


class DeferredRecorder(TurnQueue):
    """A :class:`Recorder` that writes in the asyncio loop's idle moments (see
    :class:`TurnQueue`; a writer thread was measured too: GIL contention ate the gain).
    :meth:`close` writes everything still queued."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        metadata: Mapping[str, str],
        loop: asyncio.AbstractEventLoop,
        **kw: Any,
    ):
        self._inner = Recorder(path, metadata, **kw)
        super().__init__(self._inner.path, loop)

    @property
    def count(self) -> int:
        """Messages recorded so far (queued ones included)."""
        return self._inner.count + len(self._queue)

    def _hand_on(self, queue: list[tuple[str, str, bytes, float, float]]) -> None:
        self._inner.record_all(queue)

    def flush(self, now: float | None = None) -> None:
        """Write the queue and close the open chunk (see :meth:`Recorder.flush`)."""
        self.write_queued()
        self._inner.flush(now)

    def close(self) -> None:
        """Write everything queued, then the index; close the file. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self.write_queued()
        self._inner.close()


@dataclass(frozen=True, slots=True)
class Record:
    """One recorded message: times in seconds (virtual with ns resolution, wall since epoch)."""

    kind: str
    key: str
    payload: bytes
    vtime: float
    wall: float


def _open_mcap(path: str | os.PathLike[str]) -> IO[bytes]:
    name = os.fspath(path)
    try:
        stream = open(name, "rb")  # noqa: SIM115 -- handed to the caller
    except OSError as exc:
        raise UserError(f"{name}: cannot read recording ({exc.strerror or exc})") from None
    head = stream.read(8)
    stream.seek(0)
    if head != b"\x89MCAP0\r\n":
        stream.close()
        raise UserError(f"{name}: not an MCAP recording")
    return stream


def _records(
    stream: IO[bytes], name: str, on_damage: Callable[[str], None] | None, emit_chunks: bool
) -> Iterator[Any]:
    reader = StreamReader(
        stream,
        validate_crcs=True,
        emit_chunks=emit_chunks,
        record_size_limit=_RECORD_SIZE_LIMIT,
    )
    records = reader.records
    complete = False
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except InvalidMagic:
            if complete:  # footer read, trailing magic damaged: all data was read anyway
                return
            raise UserError(f"{name}: not an MCAP recording") from None
        except Exception as exc:
            # The reader parses bytes that may have been cut off anywhere: short reads,
            # CRC mismatches, zstd errors, struct errors... all mean "the damaged tail starts
            # here". What came before is intact (chunks are CRC-checked), so stop cleanly.
            what = f"{name}: recording ends early at byte {stream.tell()} ({type(exc).__name__})"
            log.info("%s", what)
            if on_damage is not None:
                on_damage(what)
            return
        complete = isinstance(record, Footer)
        yield record


def read_recording(
    path: str | os.PathLike[str], on_damage: Callable[[str], None] | None = None
) -> Iterator[Record]:
    """The records of a recording in file order, stopping cleanly at a damaged tail.

    A missing or non-MCAP file raises :class:`UserError` at once. If the file is truncated (the
    oracle died) iteration ends at the last intact chunk and ``on_damage`` is told why.
    """
    name = os.fspath(path)
    stream = _open_mcap(name)

    def generate() -> Iterator[Record]:
        channels: dict[int, tuple[str, str]] = {}
        with stream:
            for record in _records(stream, name, on_damage, emit_chunks=False):
                if isinstance(record, Message):
                    topic, kind = channels.get(record.channel_id, ("?", "?"))
                    yield Record(
                        kind=kind,
                        key=topic,
                        payload=record.data,
                        vtime=record.publish_time / 1e9,
                        wall=record.log_time / 1e9,
                    )
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, record.metadata.get("kind", "?"))

    return generate()


def read_metadata(path: str | os.PathLike[str]) -> dict[str, str]:
    """The run metadata stored by :class:`Recorder` (empty if the file has none)."""
    name = os.fspath(path)
    with _open_mcap(name) as stream:
        for record in _records(stream, name, None, emit_chunks=True):
            if isinstance(record, Metadata) and record.name == METADATA_NAME:
                return dict(record.metadata)
            if isinstance(record, Chunk):
                # The recorder writes its metadata before the first chunk.
                break
    return {}
