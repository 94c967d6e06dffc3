"""Benchmark the paper's experiments through the distributed path.

Times ``circumnav paper`` (by default the ``--quick`` plan with 3 seeds; ``--full`` for the whole
plan, robots 5..500 on grid 144, few 30, chain 20 and world) and the two video-scale runs of the
paper (576 robots on grid 144 and 200 robots on grid 225, distinguishable obstacles, h = 1). For
each it prints the wall time, robot actions and wire messages (commands + replies) per second,
and the peak RSS of the oracle and of the agent processes (sampled by
:func:`bench.bench_runtime.watch_peaks`). A run still going after ``--limit`` seconds is stopped
and reported as such.

    python bench/bench_paper.py [--full] [--seeds 3] [--skip-paper] [--skip-scale] [--limit 900]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import psutil

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.bench_runtime import machine, watch_peaks  # noqa: E402

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
SCALE_RUNS = ((576, 144), (200, 225))


def timed(cmd: list[str], limit: float) -> tuple[int | None, float, dict[str, float]]:
    """Run ``cmd`` in its own session, sampling peak RSS; status ``None`` if stopped at limit."""
    peaks: dict[str, float] = {}
    stop = threading.Event()
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    watcher = threading.Thread(
        target=watch_peaks, args=(psutil.Process(proc.pid), peaks, stop), daemon=True
    )
    watcher.start()
    try:
        rc: int | None = proc.wait(timeout=limit)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the session we started: the command and its runs
        proc.wait()
        rc = None
    wall = time.perf_counter() - t0
    stop.set()
    watcher.join()
    return rc, wall, peaks


def memory(peaks: dict[str, float]) -> str:
    agents = [v for k, v in peaks.items() if k.startswith("agents")]
    return (
        f"peak RSS: oracle {peaks.get('oracle', 0):.0f} MiB (+ coverage worker "
        f"{peaks.get('oracle-coverage', 0):.0f} MiB); agent process max "
        f"{max(agents, default=0):.0f} MiB; all processes at once {peaks.get('total', 0):.0f} MiB"
    )


def rates(actions: float, messages: float, seconds: float) -> str:
    return (
        f"robot actions {actions:,.0f} -> {actions / seconds:,.0f}/s; wire messages "
        f"{messages:,.0f} -> {messages / seconds:,.0f}/s"
    )


def bench_paper(full: bool, seeds: int, limit: float, jobs: int) -> None:
    out = Path(tempfile.mkdtemp(prefix="circumnav-paper-"))
    cmd = [*CLI, "paper", "-o", str(out), "--seeds", str(seeds), "--jobs", str(jobs)]
    if not full:
        cmd.append("--quick")
    rc, wall, peaks = timed(cmd, limit)
    from circumnav.deploy.table import latest_by_key, number, read_rows

    rows = latest_by_key(read_rows(out / "results.csv"))
    status: dict[str, int] = {}
    for r in rows:
        status[str(r.get("status"))] = status.get(str(r.get("status")), 0) + 1
    actions = sum(number(r.get("actions")) or 0 for r in rows)
    messages = sum(
        (number(r.get("wire.received")) or 0) + (number(r.get("wire.replies")) or 0) for r in rows
    )
    what = "full plan" if full else "--quick plan"
    state = "finished" if rc == 0 else ("STOPPED at the limit" if rc is None else f"status {rc}")
    print(f"circumnav paper ({what}, {seeds} seeds, --jobs {jobs}): {state}")
    print(f"  wall: {wall:.1f} s for {len(rows)} runs ({status}) -> {out}")
    print(f"  {rates(actions, messages, wall)} (whole command, all runs)")
    print(f"  {memory(peaks)}")


def bench_scale(robots: int, obstacles: int, limit: float, per_process: int | None) -> None:
    out = Path(tempfile.mkdtemp(prefix=f"circumnav-scale-{robots}-"))
    cmd = [
        *CLI,
        "run",
        "--generate",
        "grid",
        "--obstacles",
        str(obstacles),
        "--robots",
        str(robots),
        "--strategy",
        "distinguishable",
        "--backtrack",
        "1",
        *(("--robots-per-process", str(per_process)) if per_process else ()),
        "--out",
        str(out),
        "--quiet",
    ]
    rc, wall, peaks = timed(cmd, limit)
    print(
        f"scale run: {robots} robots on grid {obstacles}, distinguishable, h = 1, "
        + (f"{per_process} robots per process" if per_process else "the default process split")
    )
    m: dict[str, Any] = {}
    if (out / "metrics.json").exists():
        m = json.loads((out / "metrics.json").read_text())
    if rc != 0 or not m:
        why = f"stopped after {limit:.0f} s" if rc is None else f"failed with status {rc}"
        print(f"  {why}; wall {wall:.1f} s; see {out}/logs")
        print(f"  {memory(peaks)}")
        return
    run_wall = m["wall_seconds"]
    wire = m.get("wire", {})
    messages = wire.get("received", 0) + wire.get("replies", 0)
    print(
        f"  wall: {wall:.1f} s for the whole command, {run_wall:.1f} s oracle run time; "
        f"complete {m.get('complete')}, {m.get('obstacles_circumnavigated')}/{m.get('obstacles')} "
        f"obstacles, execution time {m.get('execution_time'):.4g} (virtual)"
    )
    print(f"  {rates(m['actions'], messages, run_wall)} (oracle run time)")
    print(f"  {memory(peaks)}")


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--full", action="store_true", help="the whole paper plan, not --quick")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--limit", type=float, default=1800.0, help="wall s allowed per command")
    ap.add_argument(
        "--per-process", type=int, default=None, help="robots per agent process (default split)"
    )
    ap.add_argument("--skip-paper", action="store_true")
    ap.add_argument("--skip-scale", action="store_true")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    if not args.skip_paper:
        bench_paper(args.full, args.seeds, args.limit, args.jobs)
    if not args.skip_scale:
        for robots, obstacles in SCALE_RUNS:
            bench_scale(robots, obstacles, args.limit, args.per_process)


if __name__ == "__main__":
    main()
