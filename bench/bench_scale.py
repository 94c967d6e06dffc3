"""Benchmark the large runs of issue 15 through the whole distributed path (``circumnav run``).

Cases (``--cases``, comma-separated; all by default):

* ``dist-1000``: 1,000 robots on a 32 x 32 lattice (1,024 obstacles), distinguishable, h = 1;
* ``indist-1000``: the same, indistinguishable;
* ``dist-576``: 576 robots on a 12 x 12 lattice (144 obstacles), distinguishable, h = 1.

Targets: 60 s of wall time for each 1,000-robot command, 5 s for the 576-robot one, each the
whole command (start-up, run, results). The machine may be shared: the cases run as interleaved
rounds (``--rounds``: A B C, A B C, ...) so that load hits them alike, and every line says the
load average before and after it. For each run: exit status, wall time of the whole command and
of the oracle's run, robot actions, clock batches, CPU seconds and peak RSS of every process
(and the peak of their sum at one instant), and the largest reply in the recording.

    python -m bench.bench_scale [--cases dist-1000,indist-1000,dist-576] [--rounds 2] [--limit 600]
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

#: name -> (robots, obstacles, strategy, backtrack, target wall s)
CASES: dict[str, tuple[int, int, str, int, float]] = {
    "dist-1000": (1000, 1024, "distinguishable", 1, 60.0),
    "indist-1000": (1000, 1024, "indistinguishable", 1, 60.0),
    "dist-576": (576, 144, "distinguishable", 1, 5.0),
}


def command(name: str, out: Path) -> list[str]:
    """The ``circumnav run`` command of case ``name``, writing into ``out``."""
    robots, obstacles, strategy, h, _ = CASES[name]
    return [
        *CLI,
        "run",
        "--generate",
        "grid",
        "--obstacles",
        str(obstacles),
        "--robots",
        str(robots),
        "--strategy",
        strategy,
        "--backtrack",
        str(h),
        "--out",
        str(out),
        "--quiet",
    ]


def largest_reply(recording: Path) -> int:
    """The longest reply payload the oracle sent (bytes), from the recording."""
    from circumnav.protocol.recording import read_recording

    return max((len(r.payload) for r in read_recording(recording) if r.kind == "tx"), default=0)


def run_case(name: str, out: Path, limit: float) -> dict[str, Any]:
    """Run one case; what it measured."""
    peaks: dict[str, float] = {}
    cpu: dict[str, float] = {}
    stop = threading.Event()
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        command(name, out),
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    watcher = threading.Thread(
        target=watch_peaks, args=(psutil.Process(proc.pid), peaks, stop, cpu), daemon=True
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
    row: dict[str, Any] = {
        "case": name,
        "status": rc,
        "wall": wall,
        "load": (load0, os.getloadavg()[0]),
        "peaks": peaks,
        "cpu": cpu,
    }
    metrics_file = out / "metrics.json"
    if metrics_file.exists():
        m = json.loads(metrics_file.read_text())
        row.update(
            complete=m.get("complete"),
            run_wall=m.get("wall_seconds"),
            actions=m.get("actions"),
            batches=m.get("batches"),
        )
        row["largest_reply"] = largest_reply(out / "recording.mcap")
    return row


def report(row: dict[str, Any]) -> str:
    """One run as a few lines of text."""
    target = CASES[row["case"]][4]
    ok = row.get("complete") and row["wall"] <= target
    procs = ", ".join(
        f"{k} {row['peaks'][k]:.0f} MiB / {row['cpu'].get(k, 0.0):.1f} s CPU"
        for k in sorted(row["peaks"])
        if k != "total"
    )
    return (
        f"{row['case']}: status {row['status']}, complete {row.get('complete')}, "
        f"{row['wall']:.1f} s wall for the command (target {target:g} s: "
        f"{'met' if ok else 'NOT met'}), oracle run {row.get('run_wall') or 0:.1f} s, "
        f"{row.get('actions')} actions, {row.get('batches')} batches, largest reply "
        f"{row.get('largest_reply', 0):,} B, load {row['load'][0]:.1f} -> {row['load'][1]:.1f}\n"
        f"    peak RSS / CPU: {procs}; all processes at once {row['peaks'].get('total', 0):.0f} MiB"
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--limit", type=float, default=600.0)
    args = ap.parse_args()
    names = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = [n for n in names if n not in CASES]
    if unknown:
        ap.error(f"unknown case {unknown[0]!r} (known: {', '.join(CASES)})")
    print(f"machine: {machine()}")
    base = Path(tempfile.mkdtemp(prefix="circumnav-scale-"))
    for r in range(args.rounds):
        for name in names:
            out = base / f"{name}-{r}"
            print(" ".join(command(name, out)[2:]), flush=True)
            print(report(run_case(name, out, args.limit)), flush=True)


if __name__ == "__main__":
    main()
