"""Benchmark the distributed path: oracle + agent processes over Zenoh on loopback.

Default: 576 robots on a 144-obstacle grid (the paper's video experiment size), each making
CIRCUMNAV_BENCH_STEPS moves. Reports robot actions per wall second, messages per second and the
peak memory (RSS) of the oracle and of each agent process.

    python bench/bench_runtime.py [--robots 576] [--obstacles 144] [--steps 100] [--per-process 192]
    python bench/bench_runtime.py --secure             # one run with credentials and ACLs
    python bench/bench_runtime.py --pairs 4 [--tls]    # 4 interleaved pairs: plain vs --secure

Pairs alternate their order (plain first, then --secure first, ...) so that a machine whose load
drifts favours neither; the figure is the median ratio of throughputs within a pair.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import psutil

ROOT = Path(__file__).resolve().parent.parent


def machine() -> str:
    mem = psutil.virtual_memory().total / 2**30
    py = platform.python_version()
    return f"{os.cpu_count()} cores, {mem:.0f} GiB RAM, Python {py}, {platform.machine()}"


def _parent_cmd(proc: psutil.Process) -> str:
    try:
        parent = proc.parent()
        return " " + " ".join(parent.cmdline()) + " " if parent is not None else ""
    except psutil.Error:
        return ""


def watch_peaks(
    root: psutil.Process,
    peaks: dict[str, float],
    stop: threading.Event,
    cpu_seconds: dict[str, float] | None = None,
) -> None:
    """Sample every 0.1 s the RSS (MiB) of the oracle and agent processes under ``root``.

    ``peaks`` gets the peak of each process by name (``oracle``, ``agents:<ids>``) and, under
    ``"total"``, the peak of their sum at one instant (what the whole run held at once).
    ``cpu_seconds`` (if given) gets each process's CPU time (user + system) at its last sample.
    """
    if cpu_seconds is None:
        cpu_seconds = {}
    while not stop.is_set():
        total = 0.0
        try:
            for child in root.children(recursive=True):
                try:
                    cmd = " ".join(child.cmdline())
                    rss = child.memory_info().rss / 2**20
                    cpu = child.cpu_times()
                except psutil.Error:
                    continue
                if " oracle " in f" {cmd} ":
                    name = "oracle"
                elif "multiprocessing" in cmd and " oracle " in _parent_cmd(child):
                    # The oracle's helpers (named by set_process_name), or multiprocessing's
                    # resource tracker.
                    comm = child.name()
                    if comm.startswith("cn-"):
                        name = "oracle-" + comm[3:]
                    elif "spawn_main" in cmd:
                        continue  # a helper that has not named itself yet (milliseconds)
                    else:
                        name = "oracle-tracker"
                elif " agents " in f" {cmd} ":
                    flag = "--ids" if "--ids" in cmd else "--process"
                    name = "agents:" + cmd.split(flag, 1)[1].split()[0]
                else:
                    continue
                peaks[name] = max(peaks.get(name, 0.0), rss)
                cpu_seconds[name] = cpu.user + cpu.system
                total += rss
        except psutil.Error:
            pass
        peaks["total"] = max(peaks.get("total", 0.0), total)
        stop.wait(0.1)


def run_once(args: argparse.Namespace, flags: tuple[str, ...] = ()) -> dict[str, Any]:
    """One ``circumnav run`` of the benchmark (``flags``: e.g. ``--secure``); its figures."""
    out = Path(tempfile.mkdtemp(prefix="circumnav-bench-"))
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
        args.strategy,
        "--robots-per-process",
        str(args.per_process),
        "--out",
        str(out),
        "--quiet",
        *flags,
    ]
    peaks: dict[str, float] = {}
    cpu: dict[str, float] = {}
    stop = threading.Event()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
    watcher = threading.Thread(
        target=watch_peaks, args=(psutil.Process(proc.pid), peaks, stop, cpu), daemon=True
    )
    watcher.start()
    rc = proc.wait()
    wall = time.perf_counter() - t0
    stop.set()
    watcher.join()
    if rc not in (0, 3):  # walkers leave obstacles unexplored: incomplete (3) by design
        sys.exit(f"run failed with status {rc}; see {out}/logs")
    metrics = json.loads((out / "metrics.json").read_text())
    shutil.rmtree(out, ignore_errors=True)
    return {"metrics": metrics, "wall": wall, "peaks": peaks, "cpu": cpu}


def report(args: argparse.Namespace, r: dict[str, Any]) -> None:
    """Print one run's figures."""
    metrics, peaks, cpu = r["metrics"], r["peaks"], r["cpu"]
    run_wall = metrics["wall_seconds"]
    actions = metrics["actions"]
    wire = metrics["wire"]
    messages = wire["received"] + wire["replies"]
    agent_peaks = [v for k, v in peaks.items() if k.startswith("agents")]
    print(f"machine: {machine()}")
    print(
        f"run: {args.robots} robots, grid {args.obstacles} obstacles, strategy {args.strategy}, "
        f"{args.per_process} robots per process"
    )
    print(f"wall: {r['wall']:.1f} s for the whole command, {run_wall:.1f} s oracle run time")
    print(f"robot actions: {actions}  ->  {actions / run_wall:,.0f} actions per wall second")
    print(
        f"messages (commands + replies): {messages}  ->  {messages / run_wall:,.0f} per wall second"
    )
    print(f"virtual clock batches: {metrics.get('batches')}")
    print(
        f"peak RSS: oracle {peaks.get('oracle', 0):.0f} MiB "
        f"(+ coverage worker {peaks.get('oracle-coverage', 0):.0f} MiB"
        + (f", recorder {peaks['oracle-recorder']:.0f} MiB" if "oracle-recorder" in peaks else "")
        + "); agent processes "
        f"max {max(agent_peaks, default=0):.0f} MiB; all at once {peaks.get('total', 0):.0f} MiB "
        f"over {len(agent_peaks)} agent processes"
    )
    print(
        "CPU seconds (incl. start-up): " + ", ".join(f"{k} {v:.1f}" for k, v in sorted(cpu.items()))
    )


def pairs(args: argparse.Namespace, flag: str) -> None:
    """``--pairs N``: N runs without and N with ``flag``, interleaved, the order alternating."""
    load_before = os.getloadavg()
    rows = []
    for i in range(args.pairs):
        order = [(), (flag,)] if i % 2 == 0 else [(flag,), ()]
        got = {}
        for flags in order:
            r = run_once(args, flags)
            got[bool(flags)] = r["metrics"]["actions"] / r["metrics"]["wall_seconds"]
            got[f"cpu{bool(flags)}"] = sum(r["cpu"].values())
        rows.append(got)
        print(
            f"pair {i + 1}: plain {got[False]:,.0f} actions/s, {flag} {got[True]:,.0f} "
            f"(ratio {got[True] / got[False]:.3f}); CPU s plain {got['cpuFalse']:.1f}, "
            f"{flag} {got['cpuTrue']:.1f}",
            flush=True,
        )
    load_after = os.getloadavg()
    ratios = [r[True] / r[False] for r in rows]
    cpu_ratios = [r["cpuTrue"] / r["cpuFalse"] for r in rows]
    print(f"machine: {machine()}")
    print(
        f"run: {args.robots} robots, grid {args.obstacles}, {args.strategy} "
        f"({args.steps} steps), {args.per_process} robots per process"
    )
    print(
        f"load average (1, 5, 15 min): before {load_before[0]:.1f} {load_before[1]:.1f} "
        f"{load_before[2]:.1f}, after {load_after[0]:.1f} {load_after[1]:.1f} {load_after[2]:.1f}"
    )
    print(
        f"{flag} / plain throughput over {len(rows)} pairs: median "
        f"{statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f}); "
        f"whole run's CPU seconds: median {statistics.median(cpu_ratios):.3f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--robots", type=int, default=576)
    ap.add_argument("--obstacles", type=int, default=144)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--per-process", type=int, default=192)
    ap.add_argument("--strategy", default="bench.walkers:walk")
    ap.add_argument("--secure", action="store_true", help="run with --secure")
    ap.add_argument("--tls", action="store_true", help="run with --tls")
    ap.add_argument(
        "--pairs", type=int, default=0, help="N interleaved pairs without/with --secure (--tls)"
    )
    args = ap.parse_args()
    flag = "--tls" if args.tls else "--secure"
    if args.pairs:
        pairs(args, flag)
        return
    report(args, run_once(args, (flag,) if args.secure or args.tls else ()))


if __name__ == "__main__":
    main()
