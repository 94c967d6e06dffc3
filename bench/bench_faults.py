"""How the team copes with faults: success rate and cost against the fault-free run.

For each seed, the fault-free run is made first, then one run per fault kind with the same seed,
all through the real distributed path (oracle and agent processes over Zenoh on loopback):

* 5% and 20% radio loss, 5% link loss (both directions), 50% duplication (radio and link);
* 1 robot in 10 crashing at a random virtual time (seeded, before the fault-free run's end);
* an agent process SIGKILLed at a random wall time.

A run *succeeds* when the survivors circumnavigate every reachable obstacle. Cost is the
cumulative distance and the execution time over the fault-free run's. Writes
``docs/figures/faults.png`` and ``docs/faults.md``::

    python -m bench.bench_faults --seeds 3
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from circumnav.deploy.launch import launch
from circumnav.deploy.scenario import Scenario
from circumnav.protocol.recording import read_recording
from circumnav.world.maps.generators import generate
from circumnav.world.maps.io import save_map

KINDS: dict[str, dict[str, Any]] = {
    "radio loss 5%": {"radio_loss": 0.05},
    "radio loss 20%": {"radio_loss": 0.2},
    "link loss 5%": {"link_loss": 0.05},
    "duplication 50%": {"duplicate": 0.5},
    "1 in 10 crashes": {},  # filled per seed
    "killed process": {},  # filled per seed
}


def _run(scenario: Scenario, map_path: Path, out: Path) -> dict[str, Any]:
    return asyncio.run(launch(scenario, map_path, out, timeout=600)).metrics


def _active_window(recording: Path, robots: range) -> tuple[float, float]:
    """Wall seconds, from the oracle's first status report, of the first command and the last
    reply of ``robots`` in a recorded run: when those robots were acting."""
    start = first = last = None
    keys_of = {f"/robot/{r}/" for r in robots}
    for r in read_recording(recording):
        if r.kind == "status" and start is None:
            start = r.wall
        elif r.kind in ("rx", "tx") and any(k in r.key for k in keys_of):
            if r.kind == "rx" and first is None:
                first = r.wall
            elif r.kind == "tx":
                last = r.wall
    if start is None or first is None or last is None:
        raise RuntimeError(f"{recording}: no status, command or reply recorded")
    return first - start, last - start


def _succeeded(m: dict[str, Any]) -> bool:
    return bool(m["obstacles_circumnavigated"] >= m["obstacles_reachable"] and not m["stalled"])


def run_bench(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every (seed, kind) run; one row each."""
    root = Path(tempfile.mkdtemp(prefix="bench-faults-"))
    rows = []
    for seed in range(args.seeds):
        map_ = generate(args.map, obstacles=args.obstacles, seed=seed)
        map_path = root / f"map{seed}.json"
        save_map(map_, map_path)
        base = Scenario(
            map=str(map_path),
            robots=args.robots,
            strategy=args.strategy,
            backtrack=args.backtrack,
            seed=seed,
            robots_per_process=max(1, args.robots // 2),
            wait_timeout=args.wait_timeout,
            name=f"seed{seed}",
        )
        t0 = time.perf_counter()
        ref = _run(base, map_path, root / f"s{seed}-none")
        rows.append(_row(seed, "none", ref, ref, time.perf_counter() - t0))
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0xBE7C,)))
        for kind, plan in KINDS.items():
            plan = dict(plan)
            if kind == "1 in 10 crashes":
                n = max(1, round(args.robots / 10))
                victims = rng.choice(args.robots, size=n, replace=False)
                at = rng.uniform(0.0, ref["execution_time"], size=n)
                plan["crash"] = [f"{int(r)}@{t:.3f}" for r, t in zip(victims, at, strict=True)]
            elif kind == "killed process":
                # Wall seconds from the start, at a random moment while the killed process's
                # robots were acting in the fault-free run (a fixed delay of 0.5-2 s missed the
                # run altogether once runs got fast: its robots had finished).
                killed = range(base.robots_per_process or 1, 2 * (base.robots_per_process or 1))
                begin, end = _active_window(root / f"s{seed}-none" / "recording.mcap", killed)
                plan["kill_process"] = [f"1@{begin + rng.uniform(0.2, 0.8) * (end - begin):.2f}"]
            s = Scenario(**{**base.__dict__, "faults": plan})
            t0 = time.perf_counter()
            metrics = _run(s, map_path, root / f"s{seed}-{kind.replace(' ', '_')}")
            rows.append(_row(seed, kind, metrics, ref, time.perf_counter() - t0))
            r = rows[-1]
            print(
                f"seed {seed} {kind:16s} ok={r['success']!s:5s} "
                f"distance x{r['distance_ratio']:.3f} time x{r['time_ratio']:.3f} "
                f"({r['wall']:.1f} s)",
                flush=True,
            )
    return rows


def _row(seed: int, kind: str, m: dict[str, Any], ref: dict[str, Any], wall: float) -> dict:
    return {
        "seed": seed,
        "kind": kind,
        "success": _succeeded(m),
        "distance_ratio": m["cumulative_distance"] / ref["cumulative_distance"],
        "time_ratio": m["execution_time"] / ref["execution_time"],
        "crashed": len(m["robots_crashed"]),
        "wall": wall,
        "faults": m.get("faults"),
    }


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per fault kind: runs, success fraction, mean cost ratios."""
    out = []
    for kind in ["none", *KINDS]:
        rs = [r for r in rows if r["kind"] == kind]
        if not rs:
            continue
        out.append(
            {
                "kind": kind,
                "runs": len(rs),
                "success": sum(r["success"] for r in rs) / len(rs),
                "distance_ratio": statistics.fmean(r["distance_ratio"] for r in rs),
                "time_ratio": statistics.fmean(r["time_ratio"] for r in rs),
                "wall": statistics.fmean(r["wall"] for r in rs),
            }
        )
    return out


def write_outputs(summary: list[dict[str, Any]], args: argparse.Namespace, total: float) -> None:
    """docs/figures/faults.png and docs/faults.md."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures = Path(args.out) / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    kinds = [s["kind"] for s in summary]
    x = np.arange(len(kinds))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
    axes[0].bar(x, [100 * s["success"] for s in summary], color="tab:green")
    axes[0].set_ylabel("% runs: survivors circumnavigate every obstacle")
    axes[0].set_ylim(0, 105)
    w = 0.38
    axes[1].bar(x - w / 2, [s["distance_ratio"] for s in summary], w, label="distance")
    axes[1].bar(x + w / 2, [s["time_ratio"] for s in summary], w, label="time")
    axes[1].axhline(1.0, color="k", lw=0.8)
    axes[1].set_ylabel("cost / fault-free run (same seed)")
    axes[1].legend()
    for ax in axes:
        ax.set_xticks(x, kinds, rotation=30, ha="right", fontsize=8)
    fig.suptitle(
        f"{args.strategy}, {args.robots} robots, {args.map} {args.obstacles}, "
        f"{args.seeds} seeds, wait timeout {args.wait_timeout:g}",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(figures / "faults.png")
    plt.close(fig)
    lines = [
        "# Fault injection: success and cost",
        "",
        "Made by `python -m bench.bench_faults "
        f"--seeds {args.seeds} --robots {args.robots} --map {args.map} "
        f"--obstacles {args.obstacles} --strategy {args.strategy} "
        f"--wait-timeout {args.wait_timeout:g}` on {platform.node()} "
        f"({os.cpu_count()} cores, Python {platform.python_version()}) in {total:.0f} s. "
        "Every run goes through real processes over Zenoh; success means the survivors "
        "circumnavigated every reachable obstacle; cost is the mean ratio to the fault-free run "
        "with the same seed.",
        "",
        "![faults](figures/faults.png)",
        "",
        "| fault | runs | success | distance ratio | time ratio | wall s / run |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for s in summary:
        lines.append(
            f"| {s['kind']} | {s['runs']} | {100 * s['success']:.0f}% | "
            f"{s['distance_ratio']:.3f} | {s['time_ratio']:.3f} | {s['wall']:.1f} |"
        )
    lines += USAGE
    (Path(args.out) / "faults.md").write_text("\n".join(lines) + "\n")


USAGE = [
    "",
    "The strategies' fault-tolerant protocol (acknowledged shares, crash takeover at the "
    "root gathering, a new leader when the leader never comes, bounded holds at a crashed "
    'robot\'s starting marker) is described in `docs/algorithms.md`, "Faults". Before it, the '
    "same command gave distance x4.45 / time x6.11 for 5% radio loss, x4.45 / x7.93 for 20%, "
    "x3.47 / x3.54 for 1 in 10 crashes (a lost share was waited out for 60 s, then each robot "
    "went on alone), and a 4-robot run with a crash at t=5 left 1 of 9 obstacles unexplored.",
    "",
    "The kill of the last row is timed from the fault-free run's recording, inside the window "
    "in which the killed process's robots were acting. At this machine's speed that window is "
    "about a tenth of a second of wall time and start-up jitters by as much, so the kill takes "
    "the process out around its robots' first actions: the row shows the survivors completing "
    "the exploration without them (their share of the distance is simply not walked, and on "
    "this map the survivors' schedule does not change), not a takeover in the middle of the "
    "run. A kill at a virtual time would make that case reproducible; it is not built.",
    "",
    "## Injecting faults",
    "",
    "`circumnav run` takes `--radio-loss P`, `--link-loss P`, "
    "`--duplicate P` (radio and link), `--delay MEAN` with `--delay-distribution "
    "exponential|uniform|fixed`, `--reorder P`, `--crash ID@T` (repeatable, virtual time), "
    "`--kill-process K@SECONDS` (repeatable: SIGKILL agent process K, wall seconds after the "
    "agent processes started), "
    "`--fault-seed N` and `--fault-plan FILE` (YAML, the same keys as a scenario's `faults:` "
    "mapping; see `circumnav.deploy.faults`); `circumnav oracle` takes the same but "
    "`--kill-process`, and `circumnav agents` takes `--link-loss`, `--link-duplicate`, "
    "`--fault-seed` and `--retransmit`. Radio faults and crashes are applied by the "
    "oracle with generators derived from the run seed, so a virtual-clock run stays "
    "deterministic; link faults are injected in the transports of both sides, so the "
    "retransmission protocol is exercised for real. A delayed message is delivered later in "
    "virtual time only if its addressee still stands at the rendezvous; otherwise it is lost.",
    "",
    "Every fault is a `fault` record in `recording.mcap`; the plan is in `faults.yaml` and in "
    "the `faults` section of `metrics.json`, with counts (radio: transmissions, delivered, "
    "lost, late, duplicated, delayed, reordered; link: commands and replies dropped and "
    "duplicated; crashed robots; killed processes). A run in which every survivor waits for "
    "ever ends with `stalled: true`.",
    "",
    "## Replay",
    "",
    "* `circumnav replay RUN_DIR` recomputes the metrics from the recording (re-applying the "
    "recorded commands and crashes, in order, to a fresh oracle) and checks them against "
    "`metrics.json`; exit status 1 on a mismatch. Realtime-clock runs replay too: their "
    'commands are applied when they arrive, at a wall-clock "now" the oracle takes on the '
    "nanosecond grid the recording stores times on, and the replies of one release sit next to "
    "each other in the file, so the replay re-applies each command at its recorded time and "
    "releases the same events together (`deploy/replay.py: _replay_realtime`). What a realtime "
    "recording does not hold is when timed world events ran (delayed messages, crashes at a "
    "virtual time): such realtime runs are refused with one line. `--verify` is refused for "
    "realtime runs (a rerun is not reproducible by design).",
    "* `--agent ID` feeds robot ID's recorded replies to a fresh agent running the recorded "
    "strategy and reports the first command that differs (seq, expected, got).",
    "* `--verify` reruns the whole run through real processes from the recorded seed and "
    "configuration and compares both recordings command for command and reply for reply.",
    "* `--render FILE.gif` (or `.mp4` with an ffmpeg writer) animates the run.",
    "* A truncated recording (a crashed oracle) replays up to its last intact chunk.",
]


def main() -> None:
    """Command line."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--robots", type=int, default=10)
    p.add_argument("--map", default="grid")
    p.add_argument("--obstacles", type=int, default=9)
    p.add_argument("--strategy", default="distinguishable")
    p.add_argument("--backtrack", type=int, default=1)
    p.add_argument("--wait-timeout", type=float, default=60.0)
    p.add_argument("--out", default="docs")
    p.add_argument("--json", help="Also write every row to this JSON file.")
    p.add_argument("--from-json", help="Only redraw the outputs from a --json file.")
    args = p.parse_args()
    t0 = time.perf_counter()
    if args.from_json:
        saved = json.loads(Path(args.from_json).read_text())
        rows, total = saved["rows"], saved["seconds"]
    else:
        rows = run_bench(args)
        total = time.perf_counter() - t0
    summary = summarise(rows)
    write_outputs(summary, args, total)
    if args.json:
        Path(args.json).write_text(
            json.dumps({"rows": rows, "seconds": total}, indent=1, default=str)
        )
    print(f"\n{'fault':18s} {'runs':>4s} {'success':>8s} {'distance':>9s} {'time':>7s}")
    for s in summary:
        print(
            f"{s['kind']:18s} {s['runs']:4d} {100 * s['success']:7.0f}% "
            f"{s['distance_ratio']:9.3f} {s['time_ratio']:7.3f}"
        )
    print(f"{len(rows)} runs in {total:.0f} s on {platform.node()} ({os.cpu_count()} cores)")
    assert all(math.isfinite(s["distance_ratio"]) for s in summary)


if __name__ == "__main__":
    main()
