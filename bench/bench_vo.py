"""Benchmark: one velocity decision (agents/avoidance) for 0, 1, 5 and 20 neighbours.

python bench/bench_vo.py [--decisions N]

Each row times `choose_velocity` on random scenes near a robot of radius 0.5 moving at speed 1
(neighbours 1-6 map units away, so all within the horizon), without and with four reflex
vertices of one obstacle in reach (Fig 18) and the destination to keep in sight. Also the
construction of the `Situation` (what a motion model pays to build the input). The Fig 20
benchmark asks for about 150,000 decisions in all, most with nobody near. CPU time
(`time.process_time`) is printed beside wall time, since the machine is often shared.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from bench.bench_bitangents import machine
from circumnav.agents.avoidance import Neighbour, ReflexVertex, Situation, choose_velocity


def scenes(neighbours: int, reflex: bool, count: int, seed: int) -> list[Situation]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        nb = []
        for ident in range(1, neighbours + 1):
            d, a = rng.uniform(1.2, 6.0), rng.uniform(-math.pi, math.pi)
            nb.append(
                Neighbour(
                    (d * math.cos(a), d * math.sin(a)),
                    tuple(rng.uniform(-1.0, 1.0, 2)),
                    0.5,
                    bool(rng.random() < 0.2),
                    ident,
                )
            )
        rv: tuple[ReflexVertex, ...] = ()
        dest = None
        if reflex:
            c = rng.uniform(1.5, 3.0, 2)
            rv = tuple(
                ReflexVertex((c[0] + dx, c[1] + dy), 7)
                for dx, dy in ((0, 0), (1, 0), (1, 1), (0, 1))
            )
            dest = (c[0] + 1.0, c[1] + 1.0)
        h = rng.uniform(-math.pi, math.pi)
        out.append(
            Situation(
                0,
                0.5,
                1.0,
                tuple(rng.uniform(-0.7, 0.7, 2)),
                (math.cos(h), math.sin(h)),
                tuple(nb),
                rv,
                dest,
                0.1,
            )
        )
    return out


def time_decisions(situations: list[Situation]) -> tuple[float, float]:
    t, c = time.perf_counter(), time.process_time()
    for s in situations:
        choose_velocity(s)
    n = len(situations)
    return (time.perf_counter() - t) / n * 1e6, (time.process_time() - c) / n * 1e6


def time_building(neighbours: int, count: int) -> float:
    args = [((float(i), 2.0), (0.1, 0.0), 0.5, False, i) for i in range(neighbours)]
    t = time.perf_counter()
    for _ in range(count):
        Situation(0, 0.5, 1.0, (1.0, 0.0), (1.0, 0.0), tuple(Neighbour(*a) for a in args))
    return (time.perf_counter() - t) / count * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decisions", type=int, default=2000, help="decisions per row")
    args = ap.parse_args()
    print(machine())
    print(f"{'neighbours':>10} {'reflex':>6} {'wall us':>9} {'cpu us':>9} {'build us':>9}")
    for n in (0, 1, 5, 20):
        count = args.decisions if n < 20 else max(1, args.decisions // 4)
        for reflex in (False, True):
            wall, cpu = time_decisions(scenes(n, reflex, count, seed=n))
            build = time_building(n, count)
            print(f"{n:>10} {'yes' if reflex else 'no':>6} {wall:9.1f} {cpu:9.1f} {build:9.1f}")


if __name__ == "__main__":
    main()
