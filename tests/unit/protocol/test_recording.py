"""MCAP recording: round trip, metadata, layout other tools rely on, and truncated tails."""

from __future__ import annotations

from pathlib import Path

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.errors import UserError
from circumnav.protocol.recording import Record, Recorder, read_metadata, read_recording

RUN = "t1"


def sample_records(n: int) -> list[Record]:
    out = []
    for i in range(n):
        robot = i % 5
        if i % 2 == 0:
            kind, key = "rx", keys.robot_cmd(RUN, robot)
            cmd = m.Command(robot=robot, seq=i, action=m.FollowBoundary(), run=RUN, nonce=1)
            payload = codec.encode(cmd)
        else:
            kind, key = "tx", keys.robot_obs(RUN, robot)
            payload = codec.encode(m.Reply(robot=robot, seq=i - 1, time=i * 0.25, result=m.Done()))
        out.append(Record(kind, key, payload, vtime=i * 0.25, wall=1_700_000_000.0 + i * 0.001))
    return out


def write(path: Path, records: list[Record], **kwargs: float) -> None:
    with Recorder(path, {"seed": "42", "config": "{}"}, **kwargs) as rec:  # type: ignore[arg-type]
        for r in records:
            rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)  # type: ignore[arg-type]


def same(a: Record, b: Record) -> bool:
    return (a.kind, a.key, a.payload) == (b.kind, b.key, b.payload) and (
        abs(a.vtime - b.vtime) < 1e-9 and abs(a.wall - b.wall) < 1e-6
    )


def test_round_trip_and_metadata(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    records = sample_records(500)
    write(path, records)
    back = list(read_recording(path))
    assert len(back) == len(records)
    assert all(same(a, b) for a, b in zip(records, back, strict=True))
    assert read_metadata(path) == {"seed": "42", "config": "{}"}


def test_events_and_other_kinds(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with Recorder(path, {}) as rec:
        rec.record_event(keys.robot_alive(RUN, 3), {"event": "crashed", "robot": 3}, vtime=2.0)
        rec.record("rx-bad", keys.robot_cmd(RUN, 3), b"\xc1garbage", vtime=2.5)
        with pytest.raises(ValueError, match="kind"):
            rec.record("nope", "k", b"", 0.0)  # type: ignore[arg-type]
        # Bad times are refused whether or not the channel exists already.
        for key in ("k", keys.robot_cmd(RUN, 3)):
            for bad in (float("nan"), float("inf"), -1.0):
                with pytest.raises(ValueError, match="virtual time"):
                    rec.record("rx-bad", key, b"", bad)
                with pytest.raises(ValueError, match="wall time"):
                    rec.record("rx-bad", key, b"", 1.0, wall=bad)
    kinds = [(r.kind, r.key) for r in read_recording(path)]
    assert kinds == [("event", keys.robot_alive(RUN, 3)), ("rx-bad", keys.robot_cmd(RUN, 3))]
    first = next(read_recording(path))
    assert msgpack.unpackb(first.payload) == {"event": "crashed", "robot": 3}
    assert read_metadata(path) == {}


def test_standard_mcap_reader_sees_channels_times_and_metadata(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    write(path, sample_records(20))
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        assert summary.statistics is not None and summary.statistics.message_count == 20
        chans = {
            (c.topic, c.metadata["kind"], c.message_encoding) for c in summary.channels.values()
        }
        assert (keys.robot_cmd(RUN, 0), "rx", "msgpack") in chans
        assert len(chans) == 10  # 5 robots x (rx, tx)
        meta = {md.name: md.metadata for md in reader.iter_metadata()}
        assert meta["circumnav"]["seed"] == "42"
        _, _, msg = next(iter(reader.iter_messages()))
        assert msg.publish_time == 0 and msg.log_time == 1_700_000_000 * 10**9


def test_truncated_tail_reads_up_to_the_damage(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    records = sample_records(2000)
    # A tiny chunk size gives many chunks, so cuts land everywhere: inside chunks, between
    # records, inside the summary at the end.
    write(path, records, chunk_size=2048)
    data = path.read_bytes()
    cut_path = tmp_path / "cut.mcap"
    previous = -1
    for cut in sorted({8, 30, 200, 1000, 5000, len(data) // 3, len(data) // 2, len(data) - 10}):
        cut_path.write_bytes(data[:cut])
        damage: list[str] = []
        back = list(read_recording(cut_path, on_damage=damage.append))
        assert all(same(a, b) for a, b in zip(records, back, strict=False))
        assert len(back) >= previous  # longer prefixes never read less
        previous = len(back)
        assert damage and "ends early" in damage[0]
    assert 0 < previous < len(records) + 1
    # Metadata sits at the front, so it survives nearly any cut.
    cut_path.write_bytes(data[:1000])
    assert read_metadata(cut_path)["seed"] == "42"


def test_unclosed_recorder_is_readable_after_flush(tmp_path: Path) -> None:
    """What an oracle killed mid-run leaves behind: no summary, no footer."""
    path = tmp_path / "run.mcap"
    rec = Recorder(path, {"seed": "1"}, flush_interval=3600)
    records = sample_records(300)
    for r in records[:200]:
        rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)  # type: ignore[arg-type]
    rec.flush()
    for r in records[200:]:  # still buffered in the open chunk: lost in a crash
        rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)  # type: ignore[arg-type]
    damage: list[str] = []
    back = list(read_recording(path, on_damage=damage.append))
    assert len(back) == 200 and damage
    rec.close()
    assert len(list(read_recording(path))) == 300


def test_time_based_flush_bounds_the_loss(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    rec = Recorder(path, {}, flush_interval=0.0)  # every record is flushed at once
    rec.record("tx", "k", b"x", 1.0)
    assert len(list(read_recording(path, on_damage=lambda _: None))) == 1
    rec.close()


@pytest.mark.parametrize("content", [None, b"", b"hello world, not mcap", b"\x89MCAP0"])
def test_missing_or_foreign_files_are_user_errors(tmp_path: Path, content: bytes | None) -> None:
    path = tmp_path / "x.mcap"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(UserError) as info:
        read_recording(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(UserError):
        read_metadata(path)


def test_metadata_must_be_strings(tmp_path: Path) -> None:
    with pytest.raises(TypeError):
        Recorder(tmp_path / "x.mcap", {"seed": 1})  # type: ignore[dict-item]


def test_deferred_recorder_writes_in_order_after_the_loop_turn(tmp_path: Path) -> None:
    import asyncio

    from circumnav.protocol.recording import DeferredRecorder

    path = tmp_path / "run.mcap"
    records = sample_records(300)

    async def main() -> tuple[int, int]:
        rec = DeferredRecorder(path, {"seed": "1"}, loop=asyncio.get_running_loop())
        for r in records[:200]:
            rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)
        queued_then = rec._inner.count  # nothing written during the turn that recorded
        with pytest.raises(ValueError, match="kind"):
            rec.record("nonsense", "k", b"", 0.0)
        with pytest.raises(ValueError, match="virtual time"):
            rec.record("rx", "k", b"", float("nan"))
        for _ in range(3):
            await asyncio.sleep(0)
        written = rec._inner.count
        for r in records[200:]:
            rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)
        rec.close()  # writes what is still queued
        return queued_then, written

    queued_then, written = asyncio.run(main())
    assert queued_then == 0 and written == 200
    back = list(read_recording(path))
    assert len(back) == len(records)
    assert all(same(a, b) for a, b in zip(records, back, strict=True))


@given(
    st.lists(
        st.tuples(
            st.sampled_from(["rx", "tx", "event"]),
            st.integers(0, 3),
            st.binary(max_size=300),
            st.integers(0, 10**6),
        ),
        max_size=60,
    ),
    st.integers(1, 4),
)
@settings(max_examples=100, deadline=None)
def test_record_all_writes_what_record_writes(
    tmp_path_factory: pytest.TempPathFactory,
    items: list[tuple[str, int, bytes, int]],
    parts: int,
) -> None:
    """The bulk path (what the deferred recorder hands each loop turn to) gives the same file
    byte for byte, new channels appearing mid-batch included."""
    folder = tmp_path_factory.mktemp("bulk")
    rows = [(kind, f"k/{i}", p, t / 1000, 1.7e9 + t / 100) for kind, i, p, t in items]
    one, bulk = folder / "one.mcap", folder / "bulk.mcap"
    # Small chunks, so that chunks close inside a batch; no flush by the wall clock.
    with Recorder(one, {"a": "b"}, chunk_size=512, flush_interval=1e9) as rec:
        for row in rows:
            rec.record(*row)
    with Recorder(bulk, {"a": "b"}, chunk_size=512, flush_interval=1e9) as rec:
        step = max(1, len(rows) // parts)
        for i in range(0, len(rows), step):
            rec.record_all(rows[i : i + step])
        assert rec.count == len(rows)
    assert one.read_bytes() == bulk.read_bytes()
