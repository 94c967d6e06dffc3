"""The sweep machinery without processes: points, keys, the table, resuming, failures."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import pytest

from circumnav.deploy.sweep import (
    MapSpec,
    Point,
    SweepSpec,
    failed_row,
    flatten,
    metrics_row,
    pending,
    run_sweep,
)
from circumnav.deploy.table import ResultsTable, latest_by_key, read_rows
from circumnav.protocol.errors import ScenarioError, UserError


def test_map_spec_parse_and_label() -> None:
    assert MapSpec.parse("grid:144") == MapSpec("grid", 144, None)
    assert MapSpec.parse("world") == MapSpec("world")
    assert MapSpec.parse("few:30@2") == MapSpec("few", 30, 2)
    assert MapSpec.parse("few:30@2").label == "few:30@2"
    assert MapSpec("grid", 9).scenario_value(5) == {"generate": "grid", "obstacles": 9, "seed": 5}
    assert MapSpec("grid", 9, 1).scenario_value(5)["seed"] == 1
    for bad in ("grid:x", ":3", "grid:0", "grid@-1"):
        with pytest.raises(UserError):
            MapSpec.parse(bad)


def test_points_are_the_full_grid_with_h_collapsed_for_indistinguishable() -> None:
    spec = SweepSpec.from_mapping(
        {
            "robots": "5,10",
            "backtrack": [0, 1, 2],
            "strategy": "distinguishable,indistinguishable",
            "maps": "grid:9,chain:4",
            "seeds": 2,
        }
    )
    pts = spec.points()
    # distinguishable: 2 maps x 2 robots x 3 h x 2 seeds; indistinguishable: h = 0 only.
    assert len(pts) == 2 * 2 * 3 * 2 + 2 * 2 * 1 * 2
    assert {p.backtrack for p in pts if p.strategy == "indistinguishable"} == {0}
    keys = [p.key for p in pts]
    assert len(set(keys)) == len(keys)
    assert keys == [p.key for p in spec.points()]  # deterministic


def test_point_key_depends_only_on_outcome_settings() -> None:
    p = Point(MapSpec("grid", 9), 5, "distinguishable", 1, 0)
    assert p.key == Point(MapSpec("grid", 9), 5, "distinguishable", 1, 0).key
    assert p.key.startswith("grid-9_disti_r5_h1_s0_")
    others = [
        Point(MapSpec("grid", 9), 5, "distinguishable", 1, 1),
        Point(MapSpec("grid", 9), 5, "distinguishable", 2, 0),
        Point(MapSpec("grid", 9, 0), 5, "distinguishable", 1, 0),
        Point(MapSpec("grid", 16), 5, "distinguishable", 1, 0),
        Point(MapSpec("grid", 9), 5, "distinguishable", 1, 0, wait_timeout=5.0),
    ]
    assert len({p.key, *(o.key for o in others)}) == 1 + len(others)


def test_sweep_file(tmp_path: Path) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("robots: [5, 10]\nmaps: [grid:16, world]\nseeds: [3, 4]\ntimeout: 30\n")
    spec = SweepSpec.load(f)
    assert spec.robots == (5, 10)
    assert [m.label for m in spec.maps] == ["grid:16", "world"]
    assert spec.seeds == (3, 4)
    assert spec.timeout == 30
    f.write_text("robotz: 3\n")
    with pytest.raises(UserError, match="robotz"):
        SweepSpec.load(f)


def test_flatten_nested_metrics() -> None:
    flat = flatten({"a": 1, "m": {"sent": 2, "x": {"y": 3}}, "d": [1.0, 3.0], "c": [], "n": None})
    assert flat == {
        "a": 1,
        "m.sent": 2,
        "m.x.y": 3,
        "d.max": 3.0,
        "d.mean": 2.0,
        "c.count": 0,
        "n": None,
    }


def test_table_widens_header_and_parses_cells(tmp_path: Path) -> None:
    t = ResultsTable(tmp_path / "r.csv")
    t.append({"key": "a", "status": "failed", "error": "boom, with comma"})
    t.append({"key": "b", "status": "ok", "cumulative_distance": 1.5, "complete": True})
    t.append({"key": "c", "status": "ok", "cumulative_distance": 2})
    rows = read_rows(tmp_path / "r.csv")
    assert [r["key"] for r in rows] == ["a", "b", "c"]
    assert rows[0]["error"] == "boom, with comma" and rows[0]["cumulative_distance"] is None
    assert rows[1]["cumulative_distance"] == 1.5 and rows[1]["complete"] is True
    assert rows[2]["cumulative_distance"] == 2
    assert t.header()[0] == "key"
    t.append({"key": "a", "status": "ok"})
    assert [r["status"] for r in latest_by_key(t.rows())] == ["ok", "ok", "ok"]
    assert t.finished_keys(include_failed=False) == {"a", "b", "c"}


def _fake_metrics(p: Point) -> dict[str, Any]:
    return {
        "complete": True,
        "cumulative_distance": 10.0 * p.robots + p.backtrack,
        "execution_time": 100.0 / p.robots,
        "messages": {"sent": 3},
        "robot_distance": [1.0, 2.0],
        "map": f"{p.map.kind}-x",
        "robots": p.robots,
    }


def test_resume_runs_nothing_new_and_failures_are_rows(tmp_path: Path) -> None:
    spec = SweepSpec.from_mapping(
        {
            "robots": [2, 3],
            "backtrack": [0, 1],
            "strategy": "distinguishable",
            "maps": "grid:4",
            "seeds": 1,
        }
    )
    calls: list[str] = []

    async def runner(p: Point, runs: Path) -> dict[str, Any]:
        calls.append(p.key)
        if p.robots == 3 and p.backtrack == 1:
            return failed_row(p, "UserError: the oracle failed", wall=0.1)
        return metrics_row(p, _fake_metrics(p), wall=0.1)

    first = asyncio.run(run_sweep(spec, tmp_path, jobs=2, runner=runner))
    assert len(first) == 4 and len(calls) == 4
    rows = read_rows(tmp_path / "results.csv")
    assert len(rows) == 4
    by = {(r["robots"], r["backtrack"]): r for r in rows}
    assert by[(3, 1)]["status"] == "failed"
    assert "oracle failed" in by[(3, 1)]["error"]
    ok = by[(2, 1)]
    assert ok["status"] == "ok" and ok["cumulative_distance"] == 21.0
    assert ok["messages.sent"] == 3 and ok["robot_distance.mean"] == 1.5
    assert (
        ok["map"] == "grid:4" and ok["map_name"] == "grid-x" and ok["strategy"] == "distinguishable"
    )

    again = asyncio.run(run_sweep(spec, tmp_path, jobs=2, runner=runner))
    assert again == [] and len(calls) == 4
    assert len(read_rows(tmp_path / "results.csv")) == 4
    assert [p.key for p in pending(spec, tmp_path, retry_failed=True)] == [by[(3, 1)]["key"]]

    retried = asyncio.run(run_sweep(spec, tmp_path, retry_failed=True, runner=runner))
    assert [r.point.key for r in retried] == [by[(3, 1)]["key"]]
    assert len(read_rows(tmp_path / "results.csv")) == 5  # appended, never rewritten away


def test_run_point_records_an_unresolvable_map_as_failed(tmp_path: Path) -> None:
    from circumnav.deploy.sweep import run_point

    p = Point(MapSpec("nosuchkind", 3), 2, "distinguishable", 0, 0)
    row = asyncio.run(run_point(p, tmp_path))
    assert row["status"] == "failed"
    assert "nosuchkind" in row["error"]
    assert row["key"] == p.key and row["robots"] == 2


def test_light_points_share_the_jobs_and_heavy_points_run_alone(tmp_path: Path) -> None:
    from circumnav.deploy.sweep import HEAVY_ROBOTS

    spec = SweepSpec.from_mapping(
        {
            "robots": [2, 3, HEAVY_ROBOTS, 4, 5],
            "backtrack": [0],
            "strategy": "distinguishable",
            "maps": "grid:4",
            "seeds": 1,
        }
    )
    running: list[int] = []
    seen: list[tuple[int, ...]] = []

    async def runner(p: Point, runs: Path) -> dict[str, Any]:
        running.append(p.robots)
        seen.append(tuple(running))
        await asyncio.sleep(0.02)
        running.remove(p.robots)
        return metrics_row(p, _fake_metrics(p), wall=0.02)

    asyncio.run(run_sweep(spec, tmp_path, jobs=2, runner=runner))
    assert max(len(s) for s in seen) == 2  # light points do run two at a time
    assert all(len(s) == 1 for s in seen if HEAVY_ROBOTS in s)
    assert len(read_rows(tmp_path / "results.csv")) == 5


def test_range_params_and_group_enter_the_points_and_keys() -> None:
    base = Point(MapSpec("grid", 9), 5, "distinguishable", 1, 0)
    # The settings added later are hashed only when set: an older table's key stays valid
    # (docs/paper-report/results.csv has grid-144_disti_r5_h0_s0_28dcd861 from before them).
    assert base.key == "grid-9_disti_r5_h1_s0_13b310ad"
    spec = SweepSpec.from_mapping(
        {
            "robots": 5,
            "backtrack": 1,
            "strategy": "distinguishable",
            "maps": "grid:9",
            "seeds": 1,
            "sensor_range": [None, 2, 4.5],
            "strategy_params": [{}, {"gather": "subtree"}],
            "group": "range",
        }
    )
    points = spec.points()
    assert len(points) == 6 and len({p.key for p in points}) == 6
    assert {p.sensor_range for p in points} == {None, 2.0, 4.5}
    assert {p.settings()["params"] for p in points} == {"", "gather=subtree"}
    assert all(p.key.startswith("range_grid-9") and p.group == "range" for p in points)
    assert base.key not in {p.key for p in points}
    for bad in ({"sensor_range": [-1]}, {"strategy_params": ["gather"]}):
        with pytest.raises((UserError, ScenarioError)):
            SweepSpec.from_mapping(bad)
