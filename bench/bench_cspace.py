"""Benchmark: building the disc-robot environment (configuration space, stations, disc
bitangents). Prints the machine and, per map and radius, wall and CPU time of each stage.

python bench/bench_cspace.py            # grid 81 (the Fig 20 map), grid 144, random 200
python bench/bench_cspace.py --repeat 5 # best of 5 (the machine is shared: CPU time is steadier)
"""

from __future__ import annotations

import argparse
import os
import platform
import time

from circumnav.world.geometry.cspace.environment import DiscEnvironment
from circumnav.world.geometry.cspace.space import build_cspace
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps.generators import generate


def machine() -> str:
    return f"cores {os.cpu_count()}, python {platform.python_version()}, {platform.machine()}"


def timed(fn):  # type: ignore[no-untyped-def]
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t, time.process_time() - c


def bench(kind: str, n: int, radius: float, repeat: int) -> None:
    m = generate(kind, obstacles=n, seed=1)
    best: dict[str, tuple[float, float]] = {}
    env = None
    for _ in range(repeat):
        for name, fn in (
            ("points", lambda: build_environment(m)),
            ("cspace", lambda: build_cspace(m, radius)),
            ("disc env", lambda: DiscEnvironment(m, radius)),
        ):
            out, wall, cpu = timed(fn)
            if name == "disc env":
                env = out
            old = best.get(name, (float("inf"), float("inf")))
            best[name] = (min(old[0], wall), min(old[1], cpu))
    assert isinstance(env, DiscEnvironment)
    stages = "  ".join(f"{k} {w:5.2f}/{c:5.2f} s" for k, (w, c) in best.items())
    print(
        f"{kind} {n:>4} R={radius:<4g} {env.n_vertices:>5} stations "
        f"{len(env.bitangent_pairs()):>6} bitangents {env.cspace.n_components:>4} components "
        f"| wall/cpu {stages}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(machine())
    print("best of", args.repeat, "runs; 'disc env' includes 'cspace'")
    for kind, n in (("grid", 81), ("grid", 144)):
        for radius in (0.25, 0.5):
            bench(kind, n, radius, args.repeat)
    bench("random", 200, 0.5, args.repeat)


if __name__ == "__main__":
    main()
