"""The recording written by a child process: same file as in-process, and what survives deaths.

These start real processes (the child is spawned, as in a run).
"""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from test_recording import same, sample_records

from circumnav.protocol.errors import UserError
from circumnav.protocol.recorder_process import RecorderProcess
from circumnav.protocol.recording import DeferredRecorder, read_metadata, read_recording


def _readable(path: Path) -> int:
    """Records readable in ``path`` so far (0 while the child has not written its header)."""
    try:
        return len(list(read_recording(path, on_damage=lambda _why: None)))
    except UserError:
        return 0


def _write_all(cls: type, path: Path, n: int) -> None:
    records = sample_records(n)

    async def main() -> None:
        rec = cls(path, {"seed": "7"}, loop=asyncio.get_running_loop())
        for i, r in enumerate(records):
            rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)
            if i % 97 == 0:
                await asyncio.sleep(0)  # several loop turns, so several batches
        rec.flush()
        rec.close()

    asyncio.run(main())


def test_child_writes_the_same_records_as_in_process(tmp_path: Path) -> None:
    _write_all(RecorderProcess, tmp_path / "child.mcap", 1000)
    _write_all(DeferredRecorder, tmp_path / "local.mcap", 1000)
    child = list(read_recording(tmp_path / "child.mcap"))
    local = list(read_recording(tmp_path / "local.mcap"))
    assert len(child) == 1000
    assert all(same(a, b) for a, b in zip(child, local, strict=True))
    assert read_metadata(tmp_path / "child.mcap") == {"seed": "7"}


def test_bad_input_is_refused_in_the_caller(tmp_path: Path) -> None:
    async def main() -> None:
        loop = asyncio.get_running_loop()
        with pytest.raises(TypeError):
            RecorderProcess(tmp_path / "a.mcap", {"seed": 1}, loop=loop)  # type: ignore[dict-item]
        with pytest.raises(OSError):
            RecorderProcess(tmp_path / "no" / "such" / "dir.mcap", {}, loop=loop)
        rec = RecorderProcess(tmp_path / "b.mcap", {}, loop=loop)
        with pytest.raises(ValueError, match="kind"):
            rec.record("nonsense", "k", b"", 0.0)
        with pytest.raises(ValueError, match="virtual time"):
            rec.record("rx", "k", b"", float("nan"))
        rec.close()
        with pytest.raises(RuntimeError, match="closed"):
            rec.record("rx", "k", b"", 0.0)

    asyncio.run(main())
    assert list(read_recording(tmp_path / "b.mcap")) == []


def test_a_dead_child_is_replaced_by_a_continuation_file(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    records = sample_records(400)

    async def main() -> RecorderProcess:
        rec = RecorderProcess(path, {"seed": "1"}, loop=asyncio.get_running_loop())
        for r in records[:200]:
            rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)
        rec.flush()
        await asyncio.sleep(0)
        # Wait until the child (spawn takes a while) has written and flushed the first 200.
        deadline = time.monotonic() + 30
        while _readable(path) < 200:
            assert time.monotonic() < deadline, "the child never wrote the first records"
            time.sleep(0.05)
        os.kill(rec._proc.pid, signal.SIGKILL)
        rec._proc.join(5.0)
        for r in records[200:]:
            rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)
        for _ in range(3):
            await asyncio.sleep(0)
        rec.close()
        return rec

    rec = asyncio.run(main())
    assert rec.in_process
    first = list(read_recording(path))
    cont = list(read_recording(tmp_path / "run.cont.mcap"))
    # The child had flushed its 200 before it died; everything after went to the continuation.
    assert len(first) == 200 and all(same(a, b) for a, b in zip(first, records[:200], strict=True))
    assert len(cont) == 200 and all(same(a, b) for a, b in zip(cont, records[200:], strict=True))
    assert read_metadata(tmp_path / "run.cont.mcap") == {"seed": "1"}


def test_a_killed_owner_leaves_a_complete_file(tmp_path: Path) -> None:
    # The owner (standing in for the oracle) hands 300 records over and is SIGKILLed before it
    # closes; the child sees end-of-file and finishes the file: index and summary included.
    path = tmp_path / "run.mcap"
    script = textwrap.dedent(
        f"""
        import asyncio, os, signal, sys, time
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_recording import sample_records
        from circumnav.protocol.recorder_process import RecorderProcess

        async def main():
            rec = RecorderProcess({str(path)!r}, {{"seed": "3"}}, loop=asyncio.get_running_loop())
            for r in sample_records(300):
                rec.record(r.kind, r.key, r.payload, r.vtime, r.wall)
            await asyncio.sleep(0)
            await asyncio.sleep(0)
            print(rec._proc.pid, flush=True)
            time.sleep(0.5)
            os.kill(os.getpid(), signal.SIGKILL)

        asyncio.run(main())
        """
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert out.returncode == -signal.SIGKILL, out.stderr
    child = int(out.stdout.split()[0])
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail("the recorder child did not exit after its owner died")
    damage: list[str] = []
    back = list(read_recording(path, on_damage=damage.append))
    assert not damage  # closed properly, not cut off
    assert len(back) == 300
    assert all(same(a, b) for a, b in zip(back, sample_records(300), strict=True))
