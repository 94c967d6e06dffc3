"""An MCAP writer with a fast path for messages: the same file as ``mcap.writer.Writer``, faster.

The ``mcap`` library's writer builds every message through a dataclass, a chunk builder and a
record builder that packs each field with its own ``struct.pack`` call, and at the end of every
chunk one message-index record per channel the same way. At the paper's scale (576 robots, two
channels each, two records per robot action) that was about 20 microseconds per message, a third
of the oracle's busy time. Here a message is one ``struct.pack`` of its fixed header plus its
payload appended to the open chunk, and a message index is one ``struct.pack`` of all its
entries. Every other record (header, channels, metadata, chunks, indexes, statistics, summary,
footer) is still written by the library's own record classes.

The output is **byte for byte** what ``Writer(stream, chunk_size=..., compression=ZSTD)`` with
its default options writes for the same calls; ``tests/unit/protocol/test_mcap_writer.py``
checks that on random sequences of calls, so a change in the library shows up there.
Only what the recorder uses is offered: no schemas, no attachments.
"""

from __future__ import annotations

import itertools
import struct
import zlib
from typing import IO, Any

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Statistics,
    SummaryOffset,
)
from mcap.writer import LIBRARY_IDENTIFIER

_MAGIC = b"\x89MCAP0\r\n"
# opcode, record length, channel id, sequence, log time, publish time (see mcap.records.Message)
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel id, entries' byte length
# A chunk index record up to its channel offsets: opcode, record length, message start and end
# time, chunk start offset, chunk length, the offsets' byte length (see mcap.records.ChunkIndex)
_CHUNK_INDEX_HEAD = struct.Struct("<BQQQQQI")
_CHUNK_INDEX_TAIL = struct.Struct("<QI4sQQ")  # index length, "zstd" (prefixed), sizes
_MESSAGE = int(Opcode.MESSAGE)


class FastWriter:
    """Writes an MCAP file as ``mcap.writer.Writer`` does with ZSTD chunks (see module doc)."""

    def __init__(self, stream: IO[bytes], chunk_size: int = 1024 * 1024):
        self._stream = stream
        self._chunk_size = chunk_size
        self._channels: dict[int, Channel] = {}
        #: Each chunk's index record, packed when the chunk is closed (see _chunk_index_bytes).
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._channel_counts: dict[int, int] = {}
        self._message_count = 0
        self._start_time = 0
        self._end_time = 0
        self._chunk_count = 0
        self._metadata_count = 0
        self._chunk_parts: list[bytes] = []
        self._chunk_len = 0
        self._chunk_messages = 0
        self._chunk_start = 0
        self._chunk_end = 0
        self._chunk_index: dict[int, list[int]] = {}

    # ------------------------------------------------------------------ the hot path

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        """Append one message to the open chunk (closing it when it is full)."""
        if self._message_count == 0 or log_time < self._start_time:
            self._start_time = log_time
        if log_time > self._end_time:
            self._end_time = log_time
        self._channel_counts[channel_id] = self._channel_counts.get(channel_id, 0) + 1
        self._message_count += 1
        if self._chunk_messages == 0 or log_time < self._chunk_start:
            self._chunk_start = log_time
        if log_time > self._chunk_end:
            self._chunk_end = log_time
        index = self._chunk_index.get(channel_id)
        if index is None:
            index = self._chunk_index[channel_id] = []
        index.append(log_time)
        index.append(self._chunk_len)
        self._chunk_messages += 1
        n = len(data)
        self._chunk_parts.append(
            _MESSAGE_HEAD.pack(
                _MESSAGE, _MESSAGE_FIELDS + n, channel_id, sequence, log_time, publish_time
            )
        )
        self._chunk_parts.append(data)
        self._chunk_len += 9 + _MESSAGE_FIELDS + n
        if self._chunk_len > self._chunk_size:
            self._finalize_chunk()

    def add_messages(self, messages: list[tuple[int, int, bytes, int, int]]) -> None:
        """:meth:`add_message` of each ``(channel_id, log_time, data, publish_time, sequence)``
        in turn: the same file, with the bookkeeping kept in locals between messages."""
        head = _MESSAGE_HEAD.pack
        counts = self._channel_counts
        limit = self._chunk_size
        i, n = 0, len(messages)
        while i < n:
            # One open chunk's worth: its state in locals, written back when it is full.
            parts = self._chunk_parts
            index = self._chunk_index
            length = self._chunk_len
            chunk_messages = self._chunk_messages
            chunk_start, chunk_end = self._chunk_start, self._chunk_end
            start, end = self._start_time, self._end_time
            total = self._message_count
            while i < n:
                channel_id, log_time, data, publish_time, sequence = messages[i]
                i += 1
                if total == 0 or log_time < start:
                    start = log_time
                if log_time > end:
                    end = log_time
                counts[channel_id] = counts.get(channel_id, 0) + 1
                total += 1
                if chunk_messages == 0 or log_time < chunk_start:
                    chunk_start = log_time
                if log_time > chunk_end:
                    chunk_end = log_time
                entries = index.get(channel_id)
                if entries is None:
                    entries = index[channel_id] = []
                entries.append(log_time)
                entries.append(length)
                chunk_messages += 1
                size = len(data)
                parts.append(
                    head(
                        _MESSAGE,
                        _MESSAGE_FIELDS + size,
                        channel_id,
                        sequence,
                        log_time,
                        publish_time,
                    )
                )
                parts.append(data)
                length += 9 + _MESSAGE_FIELDS + size
                if length > limit:
                    break
            self._chunk_len = length
            self._chunk_messages = chunk_messages
            self._chunk_start, self._chunk_end = chunk_start, chunk_end
            self._start_time, self._end_time = start, end
            self._message_count = total
            if length > limit:
                self._finalize_chunk()

    # ------------------------------------------------------------------ the rest

    def start(self, profile: str = "", library: str = LIBRARY_IDENTIFIER) -> None:
        """Write the magic and the header."""
        self._stream.write(_MAGIC)
        self._write_record(Header(profile, library))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record (outside chunks, indexed in the summary)."""
        offset = self._stream.tell()
        self._metadata_count += 1
        length = self._write_record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        """Declare a channel (written into the open chunk); return its id."""
        channel_id = len(self._channels) + 1
        channel = Channel(
            id=channel_id,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=metadata,
        )
        self._channels[channel_id] = channel
        data = _record_bytes(channel)
        self._chunk_parts.append(data)
        self._chunk_len += len(data)
        if self._chunk_len > self._chunk_size:
            self._finalize_chunk()
        return channel_id

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) and flush the stream."""
        self._finalize_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """Close the open chunk; write the data end, the summary and the footer."""
        self._finalize_chunk()
        self._write_record(DataEnd(0))
        stream = self._stream
        summary_start = stream.tell()
        builder = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: list[Any]) -> None:
            start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(SummaryOffset(opcode, summary_start + start, builder.count - start))

        statistics = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=self._channel_counts,
            chunk_count=self._chunk_count,
            message_count=self._message_count,
            message_end_time=self._end_time,
            message_start_time=self._start_time,
            metadata_count=self._metadata_count,
            schema_count=0,
        )
        group(Opcode.SCHEMA, [])
        group(Opcode.CHANNEL, list(self._channels.values()))
        group(Opcode.STATISTICS, [statistics])
        start = builder.count
        for packed in self._chunk_indexes:
            builder.write(packed)
        offsets.append(
            SummaryOffset(Opcode.CHUNK_INDEX, summary_start + start, builder.count - start)
        )
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(
            struct.pack(
                "<BQQQ",
                Opcode.FOOTER,
                8 + 8 + 4,
                0 if not summary else summary_start,
                summary_offset_start,
            ),
            crc,
        )
        stream.write(summary)
        self._write_record(
            Footer(
                summary_start=0 if not summary else summary_start,
                summary_offset_start=summary_offset_start,
                summary_crc=crc,
            )
        )
        stream.write(_MAGIC)

    # ------------------------------------------------------------------ internals

    def _new_chunk(self) -> None:
        self._chunk_parts = []
        self._chunk_len = 0
        self._chunk_messages = 0
        self._chunk_start = 0
        self._chunk_end = 0
        self._chunk_index = {}

    def _write_record(self, record: Any) -> int:
        data = _record_bytes(record)
        self._stream.write(data)
        return len(data)

    def _finalize_chunk(self) -> None:
        if self._chunk_messages == 0:
            return  # like the library: channels wait in the open chunk for a message
        self._chunk_count += 1
        raw = b"".join(self._chunk_parts)
        compressed = zstandard.compress(raw)
        chunk = Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=self._chunk_start,
            message_end_time=self._chunk_end,
            uncompressed_crc=zlib.crc32(raw),
            uncompressed_size=len(raw),
        )
        stream = self._stream
        chunk_start = stream.tell()
        chunk_length = self._write_record(chunk)
        index_start = stream.tell()
        offsets: dict[int, int] = {}
        parts: list[bytes] = []
        length = 0
        for channel_id, entries in self._chunk_index.items():
            offsets[channel_id] = index_start + length
            n = len(entries)
            parts.append(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + 8 * n, channel_id, 8 * n))
            parts.append(struct.pack(f"<{n}Q", *entries))
            length += 9 + 6 + 8 * n
        stream.write(b"".join(parts))
        self._chunk_indexes.append(
            _chunk_index_bytes(
                ChunkIndex(
                    message_start_time=chunk.message_start_time,
                    message_end_time=chunk.message_end_time,
                    chunk_start_offset=chunk_start,
                    chunk_length=chunk_length,
                    message_index_offsets=offsets,
                    message_index_length=length,
                    compression=chunk.compression,
                    compressed_size=len(compressed),
                    uncompressed_size=chunk.uncompressed_size,
                )
            )
        )
        self._new_chunk()


def _chunk_index_bytes(index: ChunkIndex) -> bytes:
    """``index`` as ``ChunkIndex.write`` writes it, in three packs instead of two per channel
    (a run has a chunk index per chunk with an offset for each robot channel in it)."""
    offsets = index.message_index_offsets
    pairs = struct.pack("<" + "HQ" * len(offsets), *itertools.chain.from_iterable(offsets.items()))
    compression = index.compression.encode()
    if compression != b"zstd":  # the tail's format has four bytes for it
        return _record_bytes(index)
    body_length = 8 * 4 + 4 + len(pairs) + 8 + 4 + 4 + 8 + 8
    return (
        _CHUNK_INDEX_HEAD.pack(
            Opcode.CHUNK_INDEX,
            body_length,
            index.message_start_time,
            index.message_end_time,
            index.chunk_start_offset,
            index.chunk_length,
            len(pairs),
        )
        + pairs
        + _CHUNK_INDEX_TAIL.pack(
            index.message_index_length,
            4,
            compression,
            index.compressed_size,
            index.uncompressed_size,
        )
    )


def _record_bytes(record: Any) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()  # type: ignore[no-any-return]
