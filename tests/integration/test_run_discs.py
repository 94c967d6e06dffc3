"""A disc run through the distributed path: ``circumnav run`` with the oracle and two agent
processes over real Zenoh on loopback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
KEYS = (
    "complete",
    "collisions",
    "cspace_components",
    "obstacles_reachable",
    "obstacles_circumnavigated",
    "execution_time",
    "cumulative_distance",
    "control_steps",
)


def test_disc_run_over_zenoh_with_two_agent_processes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = [
        "run",
        "--map",
        "grid:4",
        "--robots",
        "4",
        "--robots-per-process",
        "2",
        "--robot-radius",
        "0.25",
        "--strategy",
        "distinguishable",
        "--seed",
        "1",
        "--out",
        str(out),
        "--quiet",
    ]
    res = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    got = json.loads((out / "metrics.json").read_text())
    assert got["complete"] is True and got["collisions"] == 0
    assert got["min_separation"] >= 0.5 * (1 - 1e-6)
    assert (out / "logs" / "agents-1.log").exists()  # two agent processes ran
    assert got["cspace_components"] == 1 and got["obstacles_reachable"] == 4
    assert got["control_steps"] > 0 and got["steer_requests"] > 0

    # The animation shows the discs to scale, along their true trajectories (issue 12, item 8).
    gif = tmp_path / "run.gif"
    res = subprocess.run(
        [*CLI, "replay", str(out), "--render", str(gif), "--frames", "6"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert gif.stat().st_size > 10_000
