"""``circumnav run`` resolves the run once into ``run.yaml``; the oracle and every agent process
are started on that file alone (real processes over real Zenoh)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.integration

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
ROOT = Path(__file__).resolve().parents[2]


def _cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    # From the repository's root, so that agent processes can import tests.helpers.
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_agents_run_what_run_yaml_says(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = _cli(
        "run",
        "--generate",
        "grid",
        "--obstacles",
        "4",
        "--robots",
        "3",
        "--robots-per-process",
        "2",
        "--strategy",
        "tests.helpers.strategies:walk_steps",
        "--param",
        "steps=4",
        "--out",
        str(out),
        "--quiet",
    )
    # Four steps leave obstacles unexplored: the run ends incomplete, by design (status 3).
    assert proc.returncode == 3, proc.stderr[-2000:]
    assert "run incomplete: every robot finished" in proc.stderr
    config = yaml.safe_load((out / "run.yaml").read_text())
    assert set(config) == {"run_id", "out", "world", "agents", "transport", "faults"}
    assert config["agents"]["strategy_params"] == {"steps": 4}
    assert config["agents"]["processes"] == [[0, 1], [2, 2]]
    metrics = json.loads((out / "metrics.json").read_text())
    # Each robot observed, stepped 4 times and finished: the parameter reached both processes.
    assert metrics["actions"] == 3 * (1 + 4 + 1)
    assert metrics["run_id"] == config["run_id"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["oracle", "--config", "/nonexistent/run.yaml"], "no such file"),
        (["oracle", "--config", "X", "--robots", "3"], "--config holds the whole run"),
        (["agents", "--config", "/nonexistent/run.yaml", "--process", "0"], "no such file"),
        (["agents"], "give --ids"),
        (["agents", "--ids", "0-1", "--process", "0"], "--process needs --config"),
        (["run", "--param", "novalue"], "give KEY=VALUE"),
    ],
)
def test_bad_configuration_flags_are_one_line(args: list[str], needle: str) -> None:
    proc = _cli(*args, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr


def test_a_process_the_file_does_not_have(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert _cli("run", "--generate", "grid", "--obstacles", "4", "--robots", "2",
                "--out", str(out), "--quiet").returncode == 0  # fmt: skip
    proc = _cli("agents", "--config", str(out / "run.yaml"), "--process", "5")
    assert proc.returncode == 2
    assert "agent processes 0..0" in proc.stderr
