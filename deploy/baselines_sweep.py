"""The runs behind the baselines report (docs/baselines/report.md), through the distributed path.

Every point is one ``circumnav run``-equivalent launch (an oracle process and agent processes
over Zenoh) of a strategy on a map with a robot count, searching for ``targets`` seeded targets
and recording coverage over time. The sweep machinery of :mod:`.sweep` runs them (resumable, one
CSV row each); this module says which points and how each one is set up.

The frontier baseline's grid and radio scale with the map: ``cell`` is chosen so that a map is
some 200-400 cells across (finer on the chain, whose margins are 0.8 wide), the radio reaches
about a fifth of the map (see :data:`FRONTIER`).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from circumnav.deploy.scenario import Scenario, resolve_map
from circumnav.deploy.sweep import MapSpec, failed_row
from circumnav.protocol.errors import Interrupted

#: The report's maps (the paper's Figs 8a, 8b, 10a and 11a).
MAPS = ("grid:144", "few:30", "chain:20", "world")
ROBOTS = (5, 20, 100)
#: (strategy, backtracking height) pairs: the paper's two strategies, then the baselines.
STRATEGIES = (
    ("distinguishable", 0),
    ("distinguishable", 1),
    ("indistinguishable", 0),
    ("centralised", 0),
    ("frontier", 0),
)
TARGETS = 3
#: Frontier settings per map kind: grid cell (map units), radio range, leg length.
FRONTIER: dict[str, dict[str, float]] = {
    "grid": {"cell": 0.25, "comm_range": 10.0, "leg": 4.0},
    "chain": {"cell": 0.1, "comm_range": 10.0, "leg": 2.0},  # 0.8-wide margins: finer cells
    "few": {"cell": 0.25, "comm_range": 30.0, "leg": 4.0},  # 2-wide corridors at any angle
    "world": {"cell": 1.0, "comm_range": 40.0, "leg": 16.0},
    "default": {"cell": 0.25, "comm_range": 10.0, "leg": 4.0},
}


@dataclass(frozen=True)
class BaselinePoint:
    """One run of the report."""

    map: MapSpec
    robots: int
    strategy: str
    backtrack: int
    seed: int
    targets: int = TARGETS

    def settings(self) -> dict[str, Any]:
        return {
            "map": self.map.label,
            "map_kind": self.map.kind,
            "robots": self.robots,
            "strategy": self.strategy,
            "backtrack": self.backtrack,
            "seed": self.seed,
            "targets": self.targets,
        }

    @property
    def key(self) -> str:
        digest = hashlib.sha1(json.dumps(self.settings(), sort_keys=True).encode()).hexdigest()
        m = self.map.label.replace(":", "-").replace("@", "-m")
        return f"{m}_{self.strategy[:5]}_r{self.robots}_h{self.backtrack}_s{self.seed}_{digest[:8]}"

    def scenario(self, out: Path) -> Scenario:
        params: dict[str, Any] = {}
        comm = None
        if self.strategy == "frontier":
            f = FRONTIER.get(self.map.kind, FRONTIER["default"])
            params = {"cell": f["cell"], "leg": f["leg"]}
            comm = f["comm_range"]
        return Scenario(
            map=self.map.scenario_value(self.seed),
            robots=self.robots,
            strategy=self.strategy,
            backtrack=self.backtrack,
            seed=self.seed,
            name=self.key,
            out=str(out),
            targets=self.targets,
            coverage_curve=True,
            comm_range=comm,
            strategy_params=params,
        )


def points(
    maps: tuple[str, ...] = MAPS,
    robots: tuple[int, ...] = ROBOTS,
    seeds: tuple[int, ...] = (0,),
    frontier_robots: tuple[int, ...] | None = None,
) -> list[BaselinePoint]:
    """Every point, small teams first (a partial run already covers every map).
    ``frontier_robots``: the team sizes of the frontier baseline's runs (default ``robots``;
    its large teams cost the most by far)."""
    out = []
    for n in robots:
        for label in maps:
            for strategy, h in STRATEGIES:
                skip = frontier_robots is not None and n not in frontier_robots
                if strategy == "frontier" and skip:
                    continue
                for s in seeds:
                    out.append(BaselinePoint(MapSpec.parse(label), n, strategy, h, s))
    return out


#: Metrics a row keeps (the rest stays in the run's metrics.json).
KEEP = (
    "complete",
    "stalled",
    "coverage",
    "cumulative_distance",
    "execution_time",
    "targets_found",
    "time_first_target",
    "distance_first_target",
    "time_all_targets",
    "distance_all_targets",
    "time_all_targets_known",
    "distance_all_targets_known",
    "time_all_obstacles_circumnavigated",
    "obstacles",
    "obstacles_circumnavigated",
    "actions",
    "wall_seconds",
)


def _row(point: BaselinePoint, metrics: dict[str, Any], wall: float) -> dict[str, Any]:
    row: dict[str, Any] = {"key": point.key, **point.settings(), "error": ""}
    row["status"] = "ok" if metrics.get("complete") else "incomplete"
    row["sweep_wall_seconds"] = round(wall, 3)
    row.update({k: metrics.get(k) for k in KEEP})
    row["lower_bound"] = (metrics.get("lower_bounds") or {}).get("total")
    return row


async def run_baseline_point(point: Any, runs_dir: Path) -> dict[str, Any]:
    """Run one point through real processes; its table row (a failure is a row too)."""
    from circumnav.deploy.launch import launch
    from circumnav.world.maps.io import save_map

    out = runs_dir / point.key
    t0 = time.perf_counter()
    try:
        scenario = point.scenario(out)
        map_ = resolve_map(scenario)
        out.mkdir(parents=True, exist_ok=True)
        map_path = out / "map.json"
        save_map(map_, map_path)
        result = await launch(scenario, map_path, out, timeout=3600.0, picture=False)
    except Interrupted:
        raise
    except Exception as exc:  # recorded, never dropped
        failed = failed_row(point, f"{type(exc).__name__}: {exc}", wall=time.perf_counter() - t0)
        return {**failed, **point.settings()}
    return _row(point, result.metrics, time.perf_counter() - t0)


def simulate_point(point: BaselinePoint, out: Path) -> dict[str, Any]:
    """Run one point in this process (:func:`~circumnav.deploy.sim.simulate`: the same oracle
    core, virtual clock and metrics, without Zenoh); write ``map.json`` and ``metrics.json``
    into ``out`` and return the metrics."""
    from circumnav.deploy.sim import simulate
    from circumnav.world.maps.io import save_map

    scenario = point.scenario(out)
    map_ = resolve_map(scenario)
    out.mkdir(parents=True, exist_ok=True)
    save_map(map_, out / "map.json")
    metrics = simulate(
        map_,
        point.strategy,
        point.robots,
        backtrack=point.backtrack,
        seed=point.seed,
        targets=point.targets,
        comm_range=scenario.comm_range,
        params=dict(scenario.strategy_params or {}),
        coverage_curve=True,
        run_id=point.key,
    )
    (out / "metrics.json").write_text(json.dumps(metrics, default=str) + "\n")
    return metrics


#: The file in a point's run folder that names the point (for its worker process).
POINT_FILE = "point.json"


def point_from(out: Path) -> BaselinePoint:
    """The point whose settings :func:`run_baseline_point_in_process` wrote into ``out``."""
    s = json.loads((out / POINT_FILE).read_text())
    return BaselinePoint(
        MapSpec.parse(s["map"]), s["robots"], s["strategy"], s["backtrack"], s["seed"], s["targets"]
    )


async def run_baseline_point_in_process(point: Any, runs_dir: Path) -> dict[str, Any]:
    """Run one point in a fresh worker process (``circumnav baselines --run-point DIR``, which
    calls :func:`simulate_point`: no oracle or agent processes, the report's cheap path); its
    table row (a failure is a row too). Cancelled (Ctrl-C), it kills the worker."""
    import asyncio
    import subprocess
    import sys

    out = runs_dir / point.key
    out.mkdir(parents=True, exist_ok=True)
    (out / POINT_FILE).write_text(json.dumps(point.settings()))
    t0 = time.perf_counter()
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "circumnav.deploy.cli",
        "baselines",
        "--run-point",
        str(out),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        _, err = await proc.communicate()
    except BaseException:
        proc.kill()
        await proc.wait()
        raise
    wall = time.perf_counter() - t0
    if proc.returncode != 0 or not (out / "metrics.json").exists():
        last = (err.decode(errors="replace").strip().splitlines() or ["no output"])[-1]
        failed = failed_row(point, f"worker exit {proc.returncode}: {last}", wall=wall)
        return {**failed, **point.settings()}
    return _row(point, json.loads((out / "metrics.json").read_text()), wall)
