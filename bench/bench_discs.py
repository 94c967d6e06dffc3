"""Benchmark: disc robots through ``circumnav run`` (issue 12).

The issue's figure: 50 discs on 81 squares (``grid:81``), distinguishable, h = 1, the wall time
of the whole command (target: at most 60 s on this machine), with actions/s and control
steps/s (per wall second of the command). Prints the machine's load before and after, and
whether the run completed (a jammed run is reported as such, not hidden).

python -m bench.bench_discs                                   # the issue's run, once
python -m bench.bench_discs --robots 8 --map grid:16 --radius 0.3 --strategy indistinguishable
python -m bench.bench_discs --repeat 3                        # best and median of 3
python -m bench.bench_discs --robots-per-process 25           # the team in 2 agent processes
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one(args: argparse.Namespace, out: Path) -> dict[str, float | bool | str]:
    cmd = [
        sys.executable, "-m", "circumnav.deploy.cli", "run",
        "--map", args.map, "--robots", str(args.robots), "--robot-radius", str(args.radius),
        "--strategy", args.strategy, "--backtrack", str(args.backtrack),
        "--seed", str(args.seed), "--out", str(out), "--quiet",
    ]  # fmt: skip
    if args.robots_per_process is not None:
        cmd += ["--robots-per-process", str(args.robots_per_process)]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
    wall = time.perf_counter() - t0
    metrics = out / "metrics.json"
    if not metrics.exists():
        return {"wall": wall, "status": r.returncode, "error": r.stderr.strip()[-300:]}
    m = json.loads(metrics.read_text())
    return {
        "wall": wall,
        "status": r.returncode,
        "complete": bool(m["complete"]),
        "obstacles": f"{m['obstacles_circumnavigated']}/{m['obstacles_reachable']}",
        "collisions": m["collisions"],
        "jams": m.get("jams", 0),
        "virtual_time": m["execution_time"],
        "actions_per_s": m["actions"] / wall,
        "control_steps_per_s": m["control_steps"] / wall,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--map", default="grid:81")
    p.add_argument("--robots", type=int, default=50)
    p.add_argument("--radius", type=float, default=0.3)
    p.add_argument("--strategy", default="distinguishable")
    p.add_argument("--backtrack", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--timeout", type=float, default=900.0)
    p.add_argument("--robots-per-process", type=int, default=None, help="default: the launcher's")
    args = p.parse_args()
    print(f"load before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            row = one(args, Path(tmp) / f"run{k}")
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(f"load after: {os.getloadavg()[0]:.1f}")
    walls = [float(r["wall"]) for r in rows]
    print(f"wall s: best {min(walls):.1f}, median {statistics.median(walls):.1f}")


if __name__ == "__main__":
    main()
