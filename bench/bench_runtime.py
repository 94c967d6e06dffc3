"""Benchmark the distributed path: oracle + agent processes over Zenoh on loopback.

Default: 576 robots on a 144-obstacle grid (the paper's video experiment size), each making
CIRCUMNAV_BENCH_STEPS moves. Reports robot actions per wall second, messages per second and the
peak memory (RSS) of the oracle and of each agent process.

    python bench/bench_runtime.py [--robots 576] [--obstacles 144] [--steps 100] [--per-process 192]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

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


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--robots", type=int, default=576)
    ap.add_argument("--obstacles", type=int, default=144)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--per-process", type=int, default=192)
    ap.add_argument("--strategy", default="bench.walkers:walk")
    args = ap.parse_args()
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
    print(f"wall: {wall:.1f} s for the whole command, {run_wall:.1f} s oracle run time")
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


if __name__ == "__main__":
    main()
