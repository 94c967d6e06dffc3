"""``circumnav sweep`` through real processes: rows, resuming, a failed point recorded."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from circumnav.deploy.table import read_rows

pytestmark = pytest.mark.integration

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]


def sweep(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, "sweep", "--quiet", *args], capture_output=True, text=True, timeout=240
    )


def test_sweep_runs_resumes_and_records_failures(tmp_path: Path) -> None:
    out = tmp_path / "sw"
    grid = ["--map", "grid:4", "--robots", "2", "--strategy", "distinguishable", "--seeds", "1"]
    res = sweep(*grid, "--backtrack", "0,1", "--pictures", "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert "2 runs, 0 failed" in res.stdout
    rows = read_rows(out / "results.csv")
    assert len(rows) == 2
    assert {r["backtrack"] for r in rows} == {0, 1}
    for r in rows:
        assert r["status"] == "ok" and r["complete"] is True
        assert r["map"] == "grid:4" and r["robots"] == 2 and r["obstacles"] == 4
        assert r["cumulative_distance"] > 0 and r["execution_time"] > 0
        run = out / "runs" / str(r["key"])
        metrics = json.loads((run / "metrics.json").read_text())
        assert metrics["cumulative_distance"] == pytest.approx(r["cumulative_distance"])
        assert (run / "final.png").exists() and (run / "recording.mcap").exists()

    again = sweep(*grid, "--backtrack", "0,1", "-o", str(out))
    assert again.returncode == 0, again.stderr
    assert "0 runs, 0 failed" in again.stdout
    assert len(read_rows(out / "results.csv")) == 2

    # Without --pictures a run leaves no final.png (but its metrics and recording).
    plain = sweep(*grid, "--backtrack", "3", "-o", str(out))
    assert plain.returncode == 0, plain.stderr
    row = next(r for r in read_rows(out / "results.csv") if r["backtrack"] == 3)
    run = out / "runs" / str(row["key"])
    assert (run / "metrics.json").exists() and (run / "recording.mcap").exists()
    assert not (run / "final.png").exists()

    # A run that cannot finish in its time limit is a failed row, and the sweep goes on. The
    # limit covers the whole run, start-up included: five Python processes cannot start in
    # 0.2 s, so this run fails however fast the oracle's own part is.
    bad = sweep(*grid, "--backtrack", "2", "--timeout", "0.2", "-o", str(out))
    assert bad.returncode == 0, bad.stderr
    assert "1 runs, 1 failed" in bad.stdout
    rows = read_rows(out / "results.csv")
    assert len(rows) == 4
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) == 1 and failed[0]["backtrack"] == 2
    assert "did not finish within 0.2 s" in failed[0]["error"]


def test_a_disc_sweep_runs_discs_beside_points(tmp_path: Path) -> None:
    # --robot-radius reaches the runs: the disc row has the disc metrics and its run folder's
    # run.yaml says discs; the point row is a point run.
    out = tmp_path / "discs"
    grid = ["--map", "grid:4", "--robots", "2", "--strategy", "distinguishable", "--seeds", "1"]
    res = sweep(*grid, "--backtrack", "1", "--robot-radius", "0,0.3", "-o", str(out))
    assert res.returncode == 0, res.stderr
    rows = {float(r["robot_radius"]): r for r in read_rows(out / "results.csv")}
    assert sorted(rows) == [0.0, 0.3]
    disc, point = rows[0.3], rows[0.0]
    assert disc["status"] == "ok" and disc["collisions"] == 0 and disc["min_separation"] >= 0.6
    assert "_R0.3_" in str(disc["key"]) and "_R" not in str(point["key"])
    assert "robot_radius: 0.3" in (out / "runs" / str(disc["key"]) / "run.yaml").read_text()
    assert "robot_radius: 0.0" in (out / "runs" / str(point["key"]) / "run.yaml").read_text()
    bad = sweep("--map", "grid:4", "--robot-radius", "-1", "-o", str(out))
    assert bad.returncode == 2 and "robot_radius" in bad.stderr and "Traceback" not in bad.stderr
