"""Throughput and latency of ZenohTransport between two processes, asyncio bridge included.

    python bench/bench_transport.py [--messages 200000] [--size 64] [--rounds 5000]

One-way: the parent puts N messages as fast as it can; the child counts them on its loop and
acknowledges the last one; rate = N / (time of the ack - time of the first put).
Round trip: the parent sends one message, waits for the child's echo, repeats.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import platform
import socket
import subprocess
import sys
import time

from circumnav.protocol import event_loop
from circumnav.protocol.transport import TransportConfig, open_transport

PREFIX = "bench/transport"


async def child(endpoint: str, n: int) -> None:
    t = open_transport(TransportConfig(connect=(endpoint,)))
    count = 0

    def on_data(key: str, payload: bytes) -> None:
        nonlocal count
        count += 1
        if count == n:
            t.put(f"{PREFIX}/ack", b"done")

    t.subscribe(f"{PREFIX}/data", on_data)
    t.subscribe(f"{PREFIX}/ping", lambda k, p: t.put(f"{PREFIX}/pong", p))
    t.declare_token(f"{PREFIX}/alive")
    await asyncio.Event().wait()


def machine() -> str:
    cores = os.cpu_count()
    try:
        with open("/proc/meminfo") as f:
            kb = int(f.readline().split()[1])
        ram = f"{kb / 2**20:.1f} GiB"
    except (OSError, ValueError, IndexError):
        ram = "unknown RAM"
    cpu = platform.processor() or platform.machine()
    return f"{platform.system()} {platform.release()}, {cpu}, {cores} cores, {ram}, " + (
        f"Python {platform.python_version()}"
    )


async def parent(n: int, size: int, rounds: int) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    t = open_transport(TransportConfig(listen=(endpoint,)))
    loop = asyncio.get_running_loop()
    alive = asyncio.Event()
    acked = asyncio.Event()
    pong: asyncio.Queue[bytes] = asyncio.Queue()
    t.watch_liveliness(f"{PREFIX}/alive", lambda k, v: alive.set() if v else None)
    t.subscribe(f"{PREFIX}/ack", lambda k, p: acked.set())
    t.subscribe(f"{PREFIX}/pong", lambda k, p: pong.put_nowait(p))
    proc = subprocess.Popen([sys.executable, __file__, "--child", endpoint, "--messages", str(n)])
    try:
        await asyncio.wait_for(alive.wait(), 20)
        print(f"machine: {machine()}; event loop: {event_loop.loop_name()}")
        payload = bytes(size)
        key = f"{PREFIX}/data"
        start = loop.time()
        for i in range(n):
            t.put(key, payload)
            if i % 1000 == 0:
                await asyncio.sleep(0)  # let our own loop breathe, as a real oracle would
        sent = loop.time()
        await asyncio.wait_for(acked.wait(), 120)
        done = loop.time()
        print(
            f"one-way: {n} x {size} B in {done - start:.3f} s = {n / (done - start):,.0f} msg/s "
            f"(put loop alone {n / (sent - start):,.0f} msg/s)"
        )
        times = []
        for _ in range(rounds):
            t0 = time.perf_counter()
            t.put(f"{PREFIX}/ping", payload)
            await asyncio.wait_for(pong.get(), 10)
            times.append(time.perf_counter() - t0)
        times.sort()
        med = times[len(times) // 2] * 1e6
        p99 = times[int(len(times) * 0.99)] * 1e6
        print(
            f"round trip: {rounds} pings, median {med:.0f} us, p99 {p99:.0f} us, "
            f"{rounds / sum(times):,.0f} sequential round trips/s"
        )
    finally:
        proc.kill()
        proc.wait()
        await t.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=200_000)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=5000)
    ap.add_argument("--child", metavar="ENDPOINT", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        event_loop.run(child(args.child, args.messages))
    else:
        event_loop.run(parent(args.messages, args.size, args.rounds))


if __name__ == "__main__":
    main()
