"""Benchmark: the line-of-sight radio.

Three parts, each printing the machine and its load:

* ``audience``: the cost of one message's audience (every robot's clear-line test, the range,
  and for discs the relays) with K robots at random free positions, in CPU microseconds per
  message (the median over 200 senders);
* ``strategies``: both strategies on point robots over 7 map families, 4 and 10 robots, two
  seeds, with either radio, in process: completion, equal distances and times, messages and
  virtual-clock batches;
* ``runs``: whole ``circumnav run`` commands (real processes over Zenoh) with the rendezvous,
  line of sight, and line of sight with a range, interleaved, so that the load of a shared
  machine falls on all of them alike: virtual-clock batches, the oracle's wall seconds and the
  whole command's wall seconds.

python -m bench.bench_radio audience                     # grid 144 and random 200, K = 50..1000
python -m bench.bench_radio runs --pairs 3               # grid 144, 50 robots, distinguishable
python -m bench.bench_radio runs --robots 10 --range 4   # another team and range
python -m bench.bench_radio strategies                   # 56 runs, both radios, in process
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from shapely.geometry import Point

from circumnav.world.geometry.layout import build_layout
from circumnav.world.geometry.visibility import free_region
from circumnav.world.maps.generators import generate
from circumnav.world.radio.line_of_sight import LineOfSightRadio
from circumnav.world.robots import RobotState


def machine() -> str:
    load = os.getloadavg()[0]
    return (
        f"cores {os.cpu_count()}, python {platform.python_version()}, {platform.machine()}, "
        f"load {load:.1f}"
    )


class _World:
    def __init__(self, pts: np.ndarray):
        self.pts = pts
        self.robots = {i: RobotState(id=i, vertex=0) for i in range(len(pts))}
        self.at_vertex: dict[int, set[int]] = {}

    def position(self, robot: RobotState, t: float) -> tuple[float, float]:
        x, y = self.pts[robot.id]
        return float(x), float(y)


def _free_points(kind: str, n: int, k: int, radius: float) -> tuple[object, np.ndarray]:
    m = generate(kind, obstacles=n, seed=1)
    lay = build_layout(m.obstacles, m.boundary)
    free = free_region(lay).buffer(-radius) if radius > 0 else free_region(lay)
    rng = np.random.default_rng(7)
    minx, miny, maxx, maxy = free.bounds
    pts: list[tuple[float, float]] = []
    while len(pts) < k:
        p = (float(rng.uniform(minx, maxx)), float(rng.uniform(miny, maxy)))
        if free.covers(Point(p)):
            pts.append(p)
    return lay, np.array(pts)


def audience(args: argparse.Namespace) -> None:
    print(machine())
    print("CPU us per message (median of 200 senders): clear-line tests + range (+ relays)")
    for kind, n in (("grid", 144), ("random", 200)):
        for k in (50, 200, 500, 1000):
            row = []
            for radius, rng in ((0.0, None), (0.0, 8.0), (0.3, None)):
                lay, pts = _free_points(kind, n, k, radius)
                world = _World(pts)
                radio = LineOfSightRadio(
                    lay,  # type: ignore[arg-type]
                    world.position,
                    robot_radius=radius,
                    comm_range=rng,
                )
                times, heard = [], []
                for s in range(min(200, k)):
                    c = time.process_time()
                    got = radio.audience(world.robots[s], world)  # type: ignore[arg-type]
                    times.append(time.process_time() - c)
                    heard.append(len(list(got)))
                label = "points" if radius == 0 else f"discs R={radius:g}"
                label += f", range {rng:g}" if rng else ""
                row.append(
                    f"{label}: {statistics.median(times) * 1e6:8.0f} us "
                    f"(hears {statistics.mean(heard):5.1f})"
                )
            print(f"{kind} {n} K={k:>5} | " + " | ".join(row))


def _run(out: Path, radio: list[str], args: argparse.Namespace) -> dict[str, float]:
    cmd = [
        sys.executable,
        "-m",
        "circumnav.deploy.cli",
        "run",
        "--generate",
        args.map,
        "--obstacles",
        str(args.obstacles),
        "--robots",
        str(args.robots),
        "--strategy",
        args.strategy,
        "--backtrack",
        "1",
        "--seed",
        "3",
        *radio,
        "--out",
        str(out),
        "--quiet",
    ]
    t = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall = time.perf_counter() - t
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    m = json.loads((out / "metrics.json").read_text())
    assert m["complete"], out
    return {
        "batches": m["batches"],
        "oracle": m["wall_seconds"],
        "command": wall,
        "cpu": cpu,
        "delivered": m["messages"]["delivered"],
        "sent": m["messages"]["sent"],
        "dropped": m["messages"]["dropped"],
    }


def runs(args: argparse.Namespace) -> None:
    print(machine())
    radios = {
        "rendezvous": ["--radio", "rendezvous"],
        "line-of-sight": ["--radio", "line-of-sight"],
        f"line-of-sight, range {args.range:g}": [
            "--radio",
            "line-of-sight",
            "--comm-range",
            str(args.range),
        ],
    }
    results: dict[str, list[dict[str, float]]] = {k: [] for k in radios}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.pairs):
            for name, flags in radios.items():
                results[name].append(_run(Path(tmp) / f"{i}-{len(results[name])}", flags, args))
    print(
        f"{args.map} {args.obstacles}, {args.robots} point robots, {args.strategy}, h = 1, "
        f"seed 3; {args.pairs} interleaved rounds (median)"
    )
    for name, rs in results.items():
        med = {k: statistics.median(r[k] for r in rs) for k in rs[0]}
        print(
            f"{name:<28} batches {med['batches']:>7.0f}  oracle {med['oracle']:6.2f} s  "
            f"command {med['command']:6.2f} s  CPU {med['cpu']:6.2f} s  messages {med['sent']:.0f}/"
            f"{med['delivered']:.0f}/{med['dropped']:.0f}"
        )


def strategies(args: argparse.Namespace) -> None:
    """Both strategies on point robots, rendezvous against line of sight, run by run."""
    from circumnav.deploy.sim import simulate

    print(machine())
    maps = [("grid", 16), ("grid", 36), ("random", 20), ("few", 10), ("chain", 8), ("room", 6)]
    maps.append(("world", None))
    totals: dict[str, dict[str, list[int]]] = {}
    same = runs_ = complete = 0
    for kind, n in maps:
        m = generate(kind, obstacles=n, seed=1) if n else generate(kind, seed=0)
        for strategy in ("distinguishable", "indistinguishable"):
            t = totals.setdefault(strategy, {k: [0, 0] for k in ("sent", "delivered", "dropped")})
            t.setdefault("batches", [0, 0])
            for robots in (4, 10):
                for seed in (0, 1):
                    got = [
                        simulate(m, strategy, robots, backtrack=1, seed=seed, radio=radio)
                        for radio in ("rendezvous", "line-of-sight")
                    ]
                    runs_ += 1
                    complete += all(g["complete"] for g in got)
                    a, b = got
                    same += (a["cumulative_distance"], a["execution_time"]) == (
                        b["cumulative_distance"],
                        b["execution_time"],
                    )
                    for i, g in enumerate(got):
                        for k in ("sent", "delivered", "dropped"):
                            t[k][i] += g["messages"][k]
                        t["batches"][i] += g["batches"]
    print(
        f"{runs_} runs, h = 1: both radios complete in {complete}; "
        f"distance and time equal in {same}"
    )
    for strategy, t in totals.items():
        cells = "  ".join(f"{k} {a} -> {b}" for k, (a, b) in t.items())
        print(f"{strategy:<18} rendezvous -> line of sight: {cells}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("part", choices=["audience", "runs", "strategies"])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--map", default="grid")
    parser.add_argument("--obstacles", type=int, default=144)
    parser.add_argument("--robots", type=int, default=50)
    parser.add_argument("--strategy", default="distinguishable")
    parser.add_argument("--range", type=float, default=4.0)
    args = parser.parse_args()
    {"audience": audience, "runs": runs, "strategies": strategies}[args.part](args)


if __name__ == "__main__":
    main()
