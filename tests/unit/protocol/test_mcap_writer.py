"""FastWriter against the mcap library's own Writer: the same bytes for the same calls."""

from __future__ import annotations

import io

from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from circumnav.protocol.mcap_writer import FastWriter

# One call: ("channel", topic, kind) | ("message", channel pick, log time, data, publish, seq)
#           | ("flush",) | ("metadata", name, value)
CALLS = st.lists(
    st.one_of(
        st.tuples(st.just("channel"), st.text(max_size=12), st.sampled_from(["rx", "tx"])),
        st.tuples(
            st.just("message"),
            st.integers(0, 50),
            st.integers(0, 2**63 - 1),
            st.binary(max_size=300),
            st.integers(0, 2**63 - 1),
            st.integers(0, 2**32 - 1),
        ),
        st.tuples(
            st.just("messages"),  # several at once: FastWriter.add_messages
            st.lists(
                st.tuples(
                    st.integers(0, 50),
                    st.integers(0, 2**63 - 1),
                    st.binary(max_size=300),
                    st.integers(0, 2**63 - 1),
                    st.integers(0, 2**32 - 1),
                ),
                max_size=12,
            ),
        ),
        st.tuples(st.just("flush")),
        st.tuples(st.just("metadata"), st.text(max_size=8), st.text(max_size=20)),
    ),
    max_size=120,
)


def _run(writer: object, calls: list[tuple[object, ...]]) -> None:
    w: object = writer
    w.start(profile="circumnav", library="circumnav")  # type: ignore[attr-defined]
    channels = 0
    for call in calls:
        if call[0] == "channel":
            w.register_channel(  # type: ignore[attr-defined]
                topic=call[1], message_encoding="msgpack", schema_id=0, metadata={"kind": call[2]}
            )
            channels += 1
        elif call[0] == "message" and channels:
            _, pick, log_time, data, publish, seq = call
            w.add_message(  # type: ignore[attr-defined]
                channel_id=1 + int(pick) % channels,  # type: ignore[call-overload]
                log_time=log_time,
                data=data,
                publish_time=publish,
                sequence=seq,
            )
        elif call[0] == "messages" and channels:
            batch = [(1 + int(p) % channels, lt, d, pt, sq) for p, lt, d, pt, sq in call[1]]
            if isinstance(w, FastWriter):
                w.add_messages(batch)
            else:
                for channel_id, log_time, data, publish, seq in batch:
                    w.add_message(  # type: ignore[attr-defined]
                        channel_id=channel_id,
                        log_time=log_time,
                        data=data,
                        publish_time=publish,
                        sequence=seq,
                    )
        elif call[0] == "flush":
            w.flush()  # type: ignore[attr-defined]
        elif call[0] == "metadata":
            w.add_metadata(call[1], {"value": call[2]})  # type: ignore[attr-defined]
    w.finish()  # type: ignore[attr-defined]


@settings(max_examples=150, deadline=None)
@given(CALLS, st.sampled_from([64, 512, 4096, 64 * 1024]))
def test_same_bytes_as_the_library_writer(calls: list[tuple[object, ...]], chunk: int) -> None:
    ours, theirs = io.BytesIO(), io.BytesIO()
    _run(FastWriter(ours, chunk_size=chunk), calls)
    _run(Writer(theirs, chunk_size=chunk, compression=CompressionType.ZSTD), calls)
    assert ours.getvalue() == theirs.getvalue()


def test_indexed_reader_finds_every_message() -> None:
    # Independent of the byte comparison: the library's indexed reader (summary, chunk indexes,
    # message indexes) reads back what was written, in order.
    buf = io.BytesIO()
    w = FastWriter(buf, chunk_size=1024)
    w.start(profile="circumnav", library="circumnav")
    a = w.register_channel("robot/0/cmd", "msgpack", 0, {"kind": "rx"})
    b = w.register_channel("robot/0/obs", "msgpack", 0, {"kind": "tx"})
    sent = []
    for i in range(2000):
        ch = a if i % 3 else b
        data = bytes([i % 251]) * (i % 40)
        w.add_message(ch, log_time=1_000 + i, data=data, publish_time=i, sequence=i)
        sent.append((ch, 1_000 + i, data))
    w.finish()
    buf.seek(0)
    reader = make_reader(buf)
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 2000
    assert len(summary.chunk_indexes) > 10
    back = [(c.id, msg.log_time, msg.data) for _, c, msg in reader.iter_messages()]
    assert back == sent
