"""Where the cost of ``--secure`` comes from: the runtime benchmark in four transport set-ups.

    python bench/bench_secure_parts.py [--rounds 2] [--robots 576] [--obstacles 144]

``peer`` is the plain run (every process a Zenoh peer); the others start from the deployment
``circumnav run --secure`` makes and take parts away from its Zenoh files: ``router`` (the oracle
the router, every agent process its client; no passwords, no access control), ``auth``
(passwords, no access control) and ``secure`` (all of it). Each round runs every set-up once,
the order reversed every other round; it prints robot actions per wall second.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.bench_runtime import machine  # noqa: E402

VARIANTS = ("peer", "router", "auth", "secure")


def _strip(folder: Path, *, acl: bool, auth: bool) -> None:
    """Take access control (and passwords) out of every Zenoh file of a deployment."""
    for f in folder.glob("*.json5"):
        head, body = f.read_text().split("\n", 1)
        data = json.loads(body)
        if acl:
            data.pop("access_control", None)
        if auth:
            data["transport"].pop("auth", None)
        f.write_text(head + "\n" + json.dumps(data))


def one(variant: str, args: argparse.Namespace, out: Path) -> float:
    """One run of ``variant``: robot actions per wall second."""
    from circumnav.deploy.launch import free_port, launch_config, secure_config
    from circumnav.deploy.run_cli import build_scenario
    from circumnav.deploy.run_config import resolve_run
    from circumnav.deploy.scenario import resolve_map
    from circumnav.world.maps.io import save_map

    s = build_scenario(
        None,
        map_file=None,
        generate="grid",
        obstacles=args.obstacles,
        robots=args.robots,
        strategy="bench.walkers:walk",
        robots_per_process=args.per_process,
    )
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    map_path = out / "map.json"
    save_map(resolve_map(s), map_path)
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    config = resolve_run(s, map_path, run_id=f"parts{port}", endpoint=endpoint, out=out)
    if variant != "peer":
        config = secure_config(config, out / "deploy", tls=False)
        _strip(out / "deploy", acl=variant in ("router", "auth"), auth=variant == "router")
    metrics = asyncio.run(launch_config(config, out, picture=False)).metrics
    return float(metrics["actions"] / metrics["wall_seconds"])


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--robots", type=int, default=576)
    ap.add_argument("--obstacles", type=int, default=144)
    ap.add_argument("--per-process", type=int, default=192)
    ap.add_argument("--steps", type=int, default=100)
    args = ap.parse_args()
    os.environ["CIRCUMNAV_BENCH_STEPS"] = str(args.steps)
    os.environ["PYTHONPATH"] = str(ROOT)
    tmp = Path(tempfile.mkdtemp(prefix="circumnav-parts-"))
    print(f"machine: {machine()}")
    for r in range(args.rounds):
        order = VARIANTS if r % 2 == 0 else VARIANTS[::-1]
        row = {v: one(v, args, tmp / v) for v in order}
        load = os.getloadavg()[0]
        figures = ", ".join(f"{v} {row[v]:,.0f}" for v in VARIANTS)
        print(f"round {r + 1}: {figures} actions/s (load {load:.1f})", flush=True)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
