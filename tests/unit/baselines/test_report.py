"""The baselines report: its points, its words (fixed rules on the numbers), and a whole tiny
sweep run in worker processes into a report with its figure."""

from __future__ import annotations

import asyncio
import csv
import json
from pathlib import Path
from typing import Any, cast

import pytest

from circumnav.deploy import baselines_report as br
from circumnav.deploy import baselines_sweep as bs
from circumnav.deploy.sweep import SweepSpec, run_sweep


def test_the_frontier_runs_only_for_the_team_sizes_asked() -> None:
    pts = bs.points(("grid:16",), (5, 20), (0,), frontier_robots=(5,))
    frontier = [p.robots for p in pts if p.strategy == "frontier"]
    assert frontier == [5]
    assert len(pts) == 2 * len(bs.STRATEGIES) - 1
    assert len({p.key for p in pts}) == len(pts)


def _row(strategy: str, h: int, **metrics: Any) -> dict[str, Any]:
    return {"strategy": strategy, "backtrack": h, "robots": 5, "status": "ok", **metrics}


def test_the_verdicts_compare_the_paper_s_best_with_each_baseline() -> None:
    rows = [
        _row("distinguishable", 1, cumulative_distance=300.0, execution_time=40.0),
        _row("distinguishable", 0, cumulative_distance=200.0, execution_time=90.0),
        _row("indistinguishable", 0, cumulative_distance=900.0, execution_time=10.0),
        _row("centralised", 0, cumulative_distance=100.0, execution_time=20.0),
    ]
    for r in rows:
        r.update(time_first_target=None, time_all_targets=None, time_coverage_99=None)
    rows[0]["time_first_target"] = 3.0
    rows[3]["time_first_target"] = 6.0
    rows[3]["time_all_targets"] = 8.0
    (line,) = br.verdicts("m", rows)
    better, worse = line.split(" Worse: ")
    # Best distance 200 (h=0) is 2x the reference's; best time 10 (indistinguishable) is 2x
    # sooner; the first target 2x sooner (h=1); all targets never, the reference at 8.
    assert "travels 2.00x more (distinguishable h=0)" in worse
    assert "ends 2.00x sooner (indistinguishable)" in better
    assert "sees the first target 2.00x sooner (distinguishable h=1)" in better
    assert "has seen all targets (never; the baseline at 8.0)" in worse
    rows[0]["time_first_target"] = 6.03  # within 1% of the reference's 6.0
    (line,) = br.verdicts("m", rows)
    assert "About equal: sees the first target (distinguishable h=1, 6.0 vs 6.0)" in line


def test_the_centralised_check_says_where_it_does_not_hold() -> None:
    rows = [
        _row("distinguishable", 1, cumulative_distance=300.0, execution_time=40.0),
        _row("centralised", 0, cumulative_distance=350.0, execution_time=20.0, lower_bound=90.0),
    ]
    (line,) = br.centralised_check("m", rows)
    assert "does not hold" in line and "350" in line and "300" in line
    rows[1]["cumulative_distance"] = 250.0
    (line,) = br.centralised_check("m", rows)
    assert line.endswith("holds") and "does not" not in line


def test_coverage_time_is_the_first_moment_at_the_share(tmp_path: Path) -> None:
    run = tmp_path / "runs" / "k"
    run.mkdir(parents=True)
    curve = [[0.0, 0.2], [3.0, 0.98], [5.0, 0.995], [9.0, 1.0]]
    (run / "metrics.json").write_text(json.dumps({"coverage_curve": curve}))
    assert br.coverage_time(tmp_path, {"key": "k"}) == 5.0
    assert br.coverage_time(tmp_path, {"key": "k"}, share=1.0) == 9.0
    assert br.coverage_time(tmp_path, {"key": "missing"}) is None


def test_a_tiny_sweep_in_worker_processes_makes_the_report(tmp_path: Path) -> None:
    pts = bs.points(("grid:4",), (2,), (0,))
    spec = SweepSpec(timeout=600.0)
    asyncio.run(
        run_sweep(
            spec,
            tmp_path,
            jobs=2,
            points=cast(Any, pts),
            runner=bs.run_baseline_point_in_process,
        )
    )
    with (tmp_path / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["strategy"], r["backtrack"]) for r in rows) == sorted(
        (s, str(h)) for s, h in bs.STRATEGIES
    )
    assert all(r["status"] == "ok" and r["error"] == "" for r in rows), rows
    for r in rows:
        metrics = json.loads((tmp_path / "runs" / r["key"] / "metrics.json").read_text())
        assert metrics["targets"] == 3 and metrics["coverage_curve"]
    report = br.write_report(tmp_path, tmp_path / "report.md", command="test", in_process=True)
    text = report.read_text()
    assert "runs in one worker process each" in text
    assert (tmp_path / "figures" / "grid-4.png").stat().st_size > 10_000
    assert "centralised" in text and ": holds" in text


@pytest.mark.parametrize("bad", ["x", "0", ""])
def test_bad_team_sizes_are_user_errors(bad: str) -> None:
    from circumnav.deploy.baselines_cli import _ints
    from circumnav.protocol.errors import UserError

    with pytest.raises(UserError):
        _ints(bad, "robots")
