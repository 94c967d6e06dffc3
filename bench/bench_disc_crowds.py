"""Disc crowds in process: how many small disc runs complete, with how many jams (issue 12).

Eight ``simulate`` runs (no Zenoh, so the figure is about motion, not transport): grid 16 with
8 discs of R = 0.3 (distinguishable seeds 0-2, indistinguishable seeds 0-1), grid 9 with 6 discs
(seeds 0-1) and grid 16 with 8 discs of R = 0.15. Prints one line per run and a summary.

    python -m bench.bench_disc_crowds
"""

from __future__ import annotations

import logging
import time

from circumnav.deploy.sim import simulate
from circumnav.world.maps.generators import generate

CASES = (
    [("grid", 16, 8, 0.3, "distinguishable", s) for s in (0, 1, 2)]
    + [("grid", 16, 8, 0.3, "indistinguishable", s) for s in (0, 1)]
    + [("grid", 9, 6, 0.3, "distinguishable", s) for s in (0, 1)]
    + [("grid", 16, 8, 0.15, "distinguishable", 0)]
)


def main() -> None:
    logging.basicConfig(level=logging.CRITICAL)
    done = jams = collisions = 0
    wall = 0.0
    for k, (family, obstacles, robots, radius, strategy, seed) in enumerate(CASES, 1):
        m = generate(family, obstacles=obstacles, seed=seed)
        t0 = time.perf_counter()
        try:
            r = simulate(m, strategy, robots, backtrack=1, seed=seed, robot_radius=radius)
        except Exception as exc:  # a refused start is a result here, not a crash
            print(f"[{k}/{len(CASES)}] {family}:{obstacles} {robots} R={radius} {strategy} "
                  f"seed {seed}: refused ({exc})", flush=True)  # fmt: skip
            continue
        w = time.perf_counter() - t0
        wall += w
        done += bool(r["complete"])
        jams += int(r["jams"])
        collisions += int(r["collisions"])
        print(
            f"[{k}/{len(CASES)}] {family}:{obstacles} {robots} R={radius} {strategy} seed {seed}: "
            f"complete {r['complete']} {r['obstacles_circumnavigated']}/{r['obstacles_reachable']}"
            f" jams {r['jams']} collisions {r['collisions']} virtual {r['execution_time']:.0f} s"
            f" wall {w:.1f} s",
            flush=True,
        )
    print(f"complete {done}/{len(CASES)}, jams {jams}, collisions {collisions}, wall {wall:.0f} s")


if __name__ == "__main__":
    main()
