"""Collisions and deadlocks of the crowd integrator over many scenes, per safety margin.

python tests/unit/avoidance/crowd_sweep.py [--seeds 100] [--margins 0.2,0.3]

Not a test (it takes minutes): the measurement behind `AvoidanceParams.safety_margin`'s default
(docs/algorithms.md, Sec 6.3). Scenes: antipodal swaps of 10, 16 and 20 robots on a circle of
radius 8, one random crowd hypothesis once found, and `--seeds` random crowds of 4-9 robots
(uniform starts and goals in a 10 x 10 square, 1.4 apart).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from test_avoidance_crowds import simulate

from circumnav.agents.avoidance import AvoidanceParams

FOUND = (
    [
        (-1.05962136, 0.09177554),
        (-2.4131985, -0.99035793),
        (2.79470847, 4.59631784),
        (-2.20385085, -4.58251574),
        (2.5409164, -1.73215022),
        (4.64922045, 3.31901707),
        (-0.03813141, -3.44042087),
    ],
    [
        (-3.88535776, -2.22378413),
        (0.65607716, 1.45564827),
        (0.87623582, -0.5868746),
        (1.48788501, 3.5037314),
        (-1.39926587, 0.55481408),
        (4.58371288, -1.90593407),
        (-2.25125875, -2.38947527),
    ],
)


def scenes(seeds: int) -> Iterator[tuple[str, np.ndarray, np.ndarray]]:
    for n in (10, 16, 20):
        a = np.arange(n) * 2 * math.pi / n
        st = 8.0 * np.stack([np.cos(a), np.sin(a)], 1)
        yield f"antipodal-{n}", st, -st
    yield "found", np.array(FOUND[0]), np.array(FOUND[1])
    for seed in range(seeds):
        rng = np.random.default_rng(seed + 1000)
        n = int(rng.integers(4, 10))

        def spread(rng: np.random.Generator = rng, n: int = n) -> np.ndarray:
            pts: list[np.ndarray] = []
            while len(pts) < n:
                p = rng.uniform(-5.0, 5.0, 2)
                if all(math.hypot(*(p - q)) > 1.4 for q in pts):
                    pts.append(p)
            return np.array(pts)

        yield f"random-{seed}", spread(), spread()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--margins", default="0.2,0.3")
    args = ap.parse_args()
    for margin in (float(m) for m in args.margins.split(",")):
        params = AvoidanceParams(safety_margin=margin)
        overlaps, stuck, closest, count = 0, 0, math.inf, 0
        for name, starts, goals in scenes(args.seeds):
            out = simulate(starts, goals, params=params)
            count += 1
            closest = min(closest, out.min_gap)
            if out.min_gap < -1e-9:
                overlaps += 1
                print(f"  margin {margin}: {name} overlapped by {-out.min_gap / 0.5:.1%} of R")
            if out.arrival is None:
                stuck += 1
                print(f"  margin {margin}: {name} did not arrive")
        print(
            f"margin {margin}: {count} scenes, {overlaps} with an overlap, {stuck} deadlocked, "
            f"closest approach {closest / 0.5:+.1%} of R",
            flush=True,
        )


if __name__ == "__main__":
    main()
