"""``circumnav run``'s exit status, through real processes: 0, 3, 2 and 130.

| status | meaning |
|---|---|
| 0 | complete |
| 3 | ended incomplete (stalled, no robot left, no progress), with one line saying why |
| 2 | bad input |
| 130 | interrupted (``test_interrupt.py`` covers it in depth; one quick case here) |
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
SMALL = ["--generate", "grid", "--obstacles", "4", "--robots-per-process", "2", "--quiet"]


def _run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, "run", *args],
        capture_output=True,
        text=True,
        timeout=240,
        env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
    )


def test_a_complete_run_exits_0(tmp_path: Path) -> None:
    out = tmp_path / "ok"
    r = _run(*SMALL, "--robots", "3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "metrics.json").read_text())["complete"] is True
    assert "incomplete" not in r.stderr


def test_no_robot_left_exits_3_with_one_line(tmp_path: Path) -> None:
    out = tmp_path / "crashed"
    r = _run(*SMALL, "--robots", "2", "--crash", "0@1", "--crash", "1@1", "--out", str(out))
    assert r.returncode == 3, r.stderr
    lines = r.stderr.strip().splitlines()
    assert lines == [
        f"circumnav: run incomplete: no robot is left: all 2 crashed, with 0 of 4 obstacles "
        f"circumnavigated; metrics in {out / 'metrics.json'}"
    ]


def test_a_stalled_run_exits_3_naming_the_waiting_robots(tmp_path: Path) -> None:
    # Waiting for ever is asked for: the scout crashes and its team waits for its report.
    out = tmp_path / "stalled"
    args = [*SMALL, "--robots", "3", "--crash", "0@1", "--wait-timeout", "none"]
    r = _run(*args, "--out", str(out))
    assert r.returncode == 3, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith("circumnav: run incomplete: stalled at virtual time ")
    assert "robot(s) 1, 2 wait for a message with no timeout" in line
    assert line.endswith(f"metrics in {out / 'metrics.json'}")
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ended"]["how"] == "stalled" and metrics["ended"]["waiting"] == [1, 2]


def test_a_run_without_progress_is_ended_by_the_watchdog(tmp_path: Path) -> None:
    # Robot 0 computes for ever in a live process: nothing else can end this run.
    out = tmp_path / "hung"
    args = [*SMALL, "--robots", "2", "--strategy", "tests.integration.hang:hang"]
    started = time.monotonic()
    r = _run(*args, "--out", str(out), env={"CIRCUMNAV_WATCHDOG": "3"})
    assert r.returncode == 3, r.stderr
    assert time.monotonic() - started < 60
    (line,) = r.stderr.strip().splitlines()
    assert "no progress for 3 wall s: no command from robot(s) 0" in line, line
    assert json.loads((out / "metrics.json").read_text())["ended"]["how"] == "no_progress"


@pytest.mark.parametrize(
    "args",
    [["--wait-timeout", "soon"], ["--wait-timeout", "-5"], ["--robots", "0"]],
)
def test_bad_input_exits_2(args: list[str]) -> None:
    r = _run(*args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "error" in r.stderr


def test_ctrl_c_exits_130(tmp_path: Path) -> None:
    out = tmp_path / "stopped"
    hang = ["--robots", "2", "--strategy", "tests.integration.hang:hang"]
    proc = subprocess.Popen(
        [*CLI, "run", *SMALL, *hang, "--out", str(out)],
        env={**os.environ, "PYTHONPATH": str(ROOT), "CIRCUMNAV_WATCHDOG": "0"},
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not (out / "recording.mcap").exists():
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.1)
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
