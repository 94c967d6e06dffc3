"""Benchmark the baselines' wall time per run on the baselines report's maps (issue 17).

Each case is one map of the report (``grid:144``, ``few:30``, ``chain:20``, ``world``), one
baseline (``centralised``, ``frontier``) and one team size, set up exactly as the report's point
(:class:`~circumnav.deploy.baselines_sweep.BaselinePoint`: 3 targets, coverage over time, the
frontier's grid cell, leg and radio range per map). ``--path run`` (default) times the whole
``circumnav run`` command (start-up, the centralised plan, the run through an oracle process and
agent processes over Zenoh, results); ``--path sim`` times the same point in this process
(:func:`~circumnav.deploy.sim.simulate`). The machine may be shared: cases run as interleaved
rounds (``--rounds``) so that load hits them alike, and every line gives the load before/after.

    python -m bench.bench_baselines [--maps grid:144,few:30,chain:20,world]
        [--strategies centralised,frontier] [--robots 5,20] [--rounds 1] [--path run|sim]
        [--limit 900]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.bench_runtime import machine  # noqa: E402

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
MAPS = ("grid:144", "few:30", "chain:20", "world")
STRATEGIES = ("centralised", "frontier")


def point(map_label: str, strategy: str, robots: int) -> Any:
    """The report's point of this case (seed 0)."""
    from circumnav.deploy.baselines_sweep import BaselinePoint
    from circumnav.deploy.sweep import MapSpec

    return BaselinePoint(MapSpec.parse(map_label), robots, strategy, 0, 0)


def command(p: Any, out: Path) -> list[str]:
    """The ``circumnav run`` command of point ``p``, writing into ``out``."""
    sc = p.scenario(out)
    spec = p.map
    cmd = [*CLI, "run", "--generate", spec.kind, "--robots", str(p.robots)]
    if spec.obstacles is not None:
        cmd += ["--obstacles", str(spec.obstacles)]
    cmd += ["--strategy", p.strategy, "--seed", str(p.seed), "--targets", str(p.targets)]
    cmd += ["--coverage-curve", "--out", str(out), "--quiet"]
    if sc.comm_range is not None:
        cmd += ["--comm-range", str(sc.comm_range)]
    for k, v in (sc.strategy_params or {}).items():
        cmd += ["--param", f"{k}={v}"]
    return cmd


def run_command(p: Any, out: Path, limit: float) -> dict[str, Any]:
    """Time the whole command; what it measured."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        command(p, out),
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        rc: int | None = proc.wait(timeout=limit)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the session we started: the command and its runs
        proc.wait()
        rc = None
    row: dict[str, Any] = {"status": rc, "wall": time.perf_counter() - t0}
    metrics_file = out / "metrics.json"
    if metrics_file.exists():
        row["metrics"] = json.loads(metrics_file.read_text())
    plan = out / "plan.json"
    if plan.exists():
        row["plan_seconds"] = json.loads(plan.read_text())["search"].get("seconds")
    return row


def run_sim(p: Any, out: Path) -> dict[str, Any]:
    """Time the point in this process."""
    from circumnav.deploy.baselines_sweep import simulate_point

    t0 = time.perf_counter()
    metrics = simulate_point(p, out)
    return {"status": 0, "wall": time.perf_counter() - t0, "metrics": metrics}


def report(label: str, row: dict[str, Any], load: tuple[float, float]) -> str:
    """One run as a line of text."""
    m = row.get("metrics") or {}
    plan = f", plan {row['plan_seconds']:.2f} s" if row.get("plan_seconds") is not None else ""
    return (
        f"{label}: status {row['status']}, complete {m.get('complete')}, "
        f"{row['wall']:.1f} s wall, oracle run {m.get('wall_seconds') or 0:.1f} s{plan}, "
        f"{m.get('actions')} actions, coverage {m.get('coverage') or 0:.4f}, "
        f"load {load[0]:.1f} -> {load[1]:.1f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--maps", default=",".join(MAPS))
    ap.add_argument("--strategies", default=",".join(STRATEGIES))
    ap.add_argument("--robots", default="5,20")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--path", choices=("run", "sim"), default="run")
    ap.add_argument("--limit", type=float, default=900.0)
    args = ap.parse_args()
    strategies = [s for s in args.strategies.split(",") if s]
    bad = [s for s in strategies if s not in STRATEGIES]
    if bad:
        ap.error(f"unknown strategy {bad[0]!r} (known: {', '.join(STRATEGIES)})")
    try:
        teams = [int(n) for n in args.robots.split(",") if n]
    except ValueError:
        ap.error("--robots: give integers, e.g. 5,20")
    cases = [(m, s, n) for m in args.maps.split(",") if m for s in strategies for n in teams]
    print(f"machine: {machine()}; path: {args.path}", flush=True)
    base = Path(tempfile.mkdtemp(prefix="circumnav-baselines-"))
    for r in range(args.rounds):
        for m, s, n in cases:
            p = point(m, s, n)
            out = base / f"{p.key}-{r}"
            load0 = os.getloadavg()[0]
            row = run_sim(p, out) if args.path == "sim" else run_command(p, out, args.limit)
            print(report(f"{m} {s} {n} robots", row, (load0, os.getloadavg()[0])), flush=True)


if __name__ == "__main__":
    main()
