"""Benchmark: bitangent computation and coverage tracking. Prints the machine and timings.

python bench/bench_bitangents.py
"""

from __future__ import annotations

import os
import platform
import time

from circumnav.world.geometry.coverage import CoverageTracker
from circumnav.world.geometry.environment import build_environment
from circumnav.world.geometry.visibility import VisibilityIndex
from circumnav.world.maps.generators import generate


def machine() -> str:
    try:
        import psutil

        ram = f"{psutil.virtual_memory().total / 2**30:.1f} GiB"
    except ImportError:
        ram = "unknown"
    return (
        f"cores {os.cpu_count()}, RAM {ram}, python {platform.python_version()}, "
        f"{platform.system()} {platform.machine()}"
    )


def bench_bitangents(kind: str, n: int, seed: int = 1) -> None:
    """Wall and CPU time of building the environment (almost all of it: the bitangents). The
    machine is often shared, so CPU time (``time.process_time``) is the steadier figure."""
    m = generate(kind, obstacles=n, seed=seed)
    t, c = time.perf_counter(), time.process_time()
    env = build_environment(m)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    print(
        f"{kind:>6} {n:>5} seed {seed} {env.n_vertices:>6} vertices "
        f"{len(env.bitangent_pairs()):>7} bitangents  wall {dt:6.2f} s  cpu {dc:6.2f} s"
    )


def bench_coverage() -> None:
    env = build_environment(generate("grid", obstacles=144, seed=1))
    tracker = CoverageTracker(env)
    t = time.perf_counter()
    for v in range(env.n_vertices):
        tracker.visibility(v)
    vis = time.perf_counter() - t
    worst = 0.0
    t = time.perf_counter()
    for v in range(env.n_vertices):
        tracker.visit(v)
        if v % 12 == 11:  # ~48 reports over the run
            t0 = time.perf_counter()
            tracker.coverage()
            worst = max(worst, time.perf_counter() - t0)
    total = time.perf_counter() - t
    print(
        f"coverage grid 144 ({env.n_vertices} vertices): visibility polygons {vis:.2f} s "
        f"({1000 * vis / env.n_vertices:.1f} ms each, once per vertex); "
        f"visit+48 reports {total:.2f} s, worst coverage() {1000 * worst:.1f} ms, "
        f"final {tracker.coverage():.6f}"
    )


def bench_visibility(kind: str, n: int, sample: int) -> None:
    env = build_environment(generate(kind, obstacles=n, seed=0))
    index = VisibilityIndex(env.layout)
    step = max(1, env.n_vertices // sample)
    times = []
    for v in range(0, env.n_vertices, step):
        t = time.perf_counter()
        index.polygon(env.position(v), vertex=v)
        times.append(time.perf_counter() - t)
    print(
        f"visibility {kind} {n} ({env.n_vertices} vertices, {len(times)} sampled): "
        f"mean {1000 * sum(times) / len(times):.2f} ms/vertex, max {1000 * max(times):.2f} ms"
    )


def main() -> None:
    print(machine())
    for kind, n in (("grid", 144), ("grid", 225), ("random", 1000)):
        bench_bitangents(kind, n)
    bench_bitangents("random", 1000, seed=0)
    bench_coverage()
    bench_visibility("grid", 144, 576)
    bench_visibility("random", 1000, 40)


if __name__ == "__main__":
    main()
