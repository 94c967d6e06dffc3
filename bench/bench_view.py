"""Benchmark: does the live view slow the run? Interleaved pairs with and without ``--view``.

The load is bench_runtime's: 576 robots on a 144-obstacle grid, each making
CIRCUMNAV_BENCH_STEPS moves (``bench.walkers:walk``), 192 robots per agent process. Each pair
runs the same command once without and once with ``--view`` (the oracle publishing frames at
``--rate`` per wall second, the launcher receiving them and serving the page; no browser
attached, so that the browser's own CPU does not count against the run), in alternating order
(AB, BA, AB, ...) so that a drift in the machine's load hits both sides alike. The figure is
the oracle's robot actions per wall second (``metrics.json``: actions / wall_seconds).

    python bench/bench_view.py [--pairs 6] [--robots 576] [--steps 100] [--rate 10]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import psutil

from circumnav.deploy.launch import free_port

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # run as a script: `bench` is then not importable by itself
from bench.bench_runtime import machine, watch_peaks  # noqa: E402


def one_run(args: argparse.Namespace, view: bool) -> dict[str, float]:
    """Run once; return actions, oracle wall seconds and frames published (if the view ran)."""
    out = Path(tempfile.mkdtemp(prefix="circumnav-bench-view-"))
    env = dict(os.environ, PYTHONPATH=str(ROOT), CIRCUMNAV_BENCH_STEPS=str(args.steps))
    cmd = [
        sys.executable,
        "-m",
        "circumnav.deploy.cli",
        "run",
        "--generate",
        "grid",
        "--obstacles",
        str(args.obstacles),
        "--robots",
        str(args.robots),
        "--strategy",
        "bench.walkers:walk",
        "--robots-per-process",
        str(args.per_process),
        "--out",
        str(out),
        "--quiet",
    ]
    if view:
        cmd += ["--view", "--port", str(free_port()), "--view-rate", str(args.rate)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu: dict[str, float] = {}
    stop = threading.Event()
    proc = subprocess.Popen(
        cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    watcher = threading.Thread(
        target=watch_peaks, args=(psutil.Process(proc.pid), {}, stop, cpu), daemon=True
    )
    watcher.start()
    _, err = proc.communicate()
    stop.set()
    watcher.join()
    if proc.returncode not in (0, 3):  # walkers: incomplete (3) by design
        sys.exit(f"run failed ({proc.returncode}): {err.strip()[-400:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    total = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    m = json.loads((out / "metrics.json").read_text())
    return {
        "actions": m["actions"],
        "wall": m["wall_seconds"],
        "oracle_cpu": cpu.get("oracle", float("nan")),
        "total_cpu": total,
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--robots", type=int, default=576)
    ap.add_argument("--obstacles", type=int, default=144)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--per-process", type=int, default=192)
    ap.add_argument("--rate", type=float, default=10.0)
    args = ap.parse_args()
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.2f}")
    print(
        f"run: {args.robots} robots, grid {args.obstacles}, bench.walkers:walk x {args.steps} "
        f"steps, {args.per_process} per process; view at {args.rate:g} frames/s"
    )
    ratios, cpu_ratios = [], []
    for i in range(args.pairs):
        order = (False, True) if i % 2 == 0 else (True, False)
        got = {}
        for view in order:
            got[view] = one_run(args, view)
        base = got[False]["actions"] / got[False]["wall"]
        watched = got[True]["actions"] / got[True]["wall"]
        ratios.append(watched / base)
        a, b = got[False], got[True]
        cpu_ratios.append(b["oracle_cpu"] / a["oracle_cpu"])
        print(
            f"pair {i + 1} ({'AB' if i % 2 == 0 else 'BA'}): without {base:,.0f} actions/s "
            f"({a['wall']:.1f} s; CPU oracle {a['oracle_cpu']:.1f} s, all {a['total_cpu']:.1f} s), "
            f"with --view {watched:,.0f} actions/s ({b['wall']:.1f} s; CPU oracle "
            f"{b['oracle_cpu']:.1f} s, all {b['total_cpu']:.1f} s): "
            f"{100 * (watched / base - 1):+.1f}%  [load {os.getloadavg()[0]:.2f}]",
            flush=True,
        )
    med = statistics.median(ratios)
    print(
        f"median with/without: {med:.3f} ({100 * (med - 1):+.1f}%), "
        f"mean {statistics.fmean(ratios):.3f}, range {min(ratios):.3f}-{max(ratios):.3f} "
        f"over {len(ratios)} pairs"
    )
    cm = statistics.median(cpu_ratios)
    print(f"oracle CPU seconds with/without: median {cm:.3f} ({100 * (cm - 1):+.1f}%)")


if __name__ == "__main__":
    main()
