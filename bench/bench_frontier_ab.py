"""A/B of the frontier baseline's planner: this tree's against another revision's, on the
baselines report's points, in interleaved pairs (the machine may be shared: a pair's two runs see
about the same load, and each line gives it, with the process's CPU seconds, which load skews
less than wall time).

Each run is its own process: ``--side old`` loads ``agents/strategies/frontier/{planner,
strategy}.py`` as they are at ``--against`` (``git show``) in place of this tree's, everything
else is this tree's. Both sides must give the same metrics when a change is meant to keep
behaviour (the line says whether they do).

    python -m bench.bench_frontier_ab [--against main] [--cases few:30:5,grid:144:20]
        [--rounds 1]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

MODULES = ("planner", "strategy")
KEYS = ("cumulative_distance", "execution_time", "coverage", "messages", "actions", "complete")


def load_old(rev: str) -> None:
    """Put ``rev``'s planner and strategy modules in place of this tree's (before any run)."""
    import circumnav.agents.strategies.frontier.grid  # noqa: F401  (the package, this tree's)

    tmp = Path(tempfile.mkdtemp(prefix="frontier-ab-"))
    for name in MODULES:
        src = subprocess.run(
            ["git", "show", f"{rev}:agents/strategies/frontier/{name}.py"],
            cwd=ROOT,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        path = tmp / f"{name}.py"
        path.write_text(src)
        full = f"circumnav.agents.strategies.frontier.{name}"
        spec = importlib.util.spec_from_file_location(full, path)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[full] = mod
        spec.loader.exec_module(mod)  # registers --strategy frontier again, from rev


def one(side: str, rev: str, case: str) -> dict[str, Any]:
    """Run one case in this process; what it measured."""
    if side == "old":
        load_old(rev)
    from bench.bench_baselines import point
    from circumnav.deploy.baselines_sweep import simulate_point

    map_label, robots = case.rsplit(":", 1)
    p = point(map_label, "frontier", int(robots))
    load0 = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    m = simulate_point(p, Path(tempfile.mkdtemp(prefix="frontier-ab-run-")))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    load = (load0, os.getloadavg()[0])
    return {"wall": wall, "cpu": cpu, "load": load, **{k: m.get(k) for k in KEYS}}


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--against", default="main")
    ap.add_argument("--cases", default="few:30:5,grid:144:20")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--side", choices=("old", "new"), help=argparse.SUPPRESS)
    ap.add_argument("--case", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.side:  # a child: one run, its result as JSON on stdout
        print(json.dumps(one(args.side, args.against, args.case)))
        return
    from bench.bench_runtime import machine

    print(f"machine: {machine()}; old = {args.against}, new = this tree", flush=True)
    for r in range(args.rounds):
        for case in (c for c in args.cases.split(",") if c):
            got = {}
            for side in ("new", "old") if r % 2 == 0 else ("old", "new"):
                cmd = [sys.executable, "-m", "bench.bench_frontier_ab", "--side", side]
                cmd += ["--against", args.against, "--case", case]
                out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True)
                got[side] = json.loads(out.stdout.strip().splitlines()[-1])
            same = all(got["new"][k] == got["old"][k] for k in KEYS)
            new, old = got["new"], got["old"]
            print(
                f"{case}: new {new['wall']:.1f} s wall, {new['cpu']:.1f} s CPU (load "
                f"{new['load'][0]:.1f}-{new['load'][1]:.1f}); old {old['wall']:.1f} s wall, "
                f"{old['cpu']:.1f} s CPU (load {old['load'][0]:.1f}-{old['load'][1]:.1f}); "
                f"old/new CPU {old['cpu'] / new['cpu']:.2f}; "
                f"metrics {'identical' if same else 'DIFFER'}",
                flush=True,
            )


if __name__ == "__main__":
    main()
