"""How many messages per second the MCAP Recorder takes (typical Reply payloads, 50 robots).

python bench/bench_recording.py [--messages 200000]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.recording import Recorder, read_recording


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=200_000)
    n = ap.parse_args().messages
    views = tuple(m.BitangentView(rank=i, angle=0.4 * i) for i in range(6))
    obs = m.Observation(bitangents=views, markers=(), robots=(1, 2))
    payloads = [codec.encode(m.Reply(robot=r, seq=7, time=12.5, result=obs)) for r in range(50)]
    topics = [keys.robot_obs("bench", r) for r in range(50)]
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.mcap")
        start = time.perf_counter()
        with Recorder(path, {"seed": "0"}) as rec:
            for i in range(n):
                r = i % 50
                rec.record("tx", topics[r], payloads[r], vtime=i * 1e-3)
        wrote = time.perf_counter() - start
        size = os.path.getsize(path)
        start = time.perf_counter()
        count = sum(1 for _ in read_recording(path))
        read = time.perf_counter() - start
    print(f"cpu: {os.cpu_count()} cores; payload {len(payloads[0])} B")
    print(f"write: {n / wrote:,.0f} msg/s ({size / n:.1f} B/msg on disk, zstd chunks)")
    print(f"read:  {count / read:,.0f} msg/s")


if __name__ == "__main__":
    main()
