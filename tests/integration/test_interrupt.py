"""Ctrl-C on ``circumnav run``: the run stops, and what was measured so far is kept.

A person who interrupts a long run expects its partial metrics, a recording that is closed
properly (and replays), status 130 with one line saying where the results are, and no process
left behind -- whether the terminal sent SIGINT to the whole process group or someone sent it
to the launcher alone.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from circumnav.protocol.recording import read_recording

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "circumnav.deploy.cli"]


def _left_behind(out: Path) -> list[str]:
    found = []
    for p in psutil.process_iter(["cmdline"]):
        cmd = " ".join(p.info["cmdline"] or [])
        if str(out) in cmd:
            found.append(cmd)
    return found


@pytest.mark.parametrize("target", ["group", "launcher"])
def test_ctrl_c_keeps_partial_metrics_and_a_closed_recording(tmp_path: Path, target: str) -> None:
    out = tmp_path / "run"
    # Robots that walk for a very long time: the run is interrupted long before it ends.
    env = {**os.environ, "PYTHONPATH": str(ROOT), "CIRCUMNAV_BENCH_STEPS": "1000000"}
    args = ["run", "--generate", "grid", "--obstacles", "9", "--robots", "6"]
    args += ["--robots-per-process", "3", "--strategy", "bench.walkers:walk"]
    proc = subprocess.Popen(
        [*CLI, *args, "--out", str(out), "--quiet"],
        env=env,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        recording = out / "recording.mcap"
        while not (recording.exists() and recording.stat().st_size > 20_000):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run did not get going"
            time.sleep(0.1)
        if target == "group":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == [
        f"circumnav: interrupted; what was measured so far is in {out / 'metrics.json'}"
    ]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["interrupted"] is True and metrics["complete"] is False
    assert metrics["actions"] > 100
    damage: list[str] = []
    records = list(read_recording(recording, on_damage=damage.append))
    assert not damage and records  # closed properly: summary and index written
    assert (out / "final.png").exists()
    replay = subprocess.run(
        [*CLI, "replay", str(out)], capture_output=True, text=True, timeout=120, env=env
    )
    assert replay.returncode == 0 and "measures match" in replay.stdout, replay.stdout
    time.sleep(1.0)
    assert _left_behind(out) == []
