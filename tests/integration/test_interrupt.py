"""Ctrl-C on ``circumnav run``: the run stops, and what was measured so far is kept.

A person who interrupts a long run expects its partial metrics, a recording that is closed
properly (and replays), status 130 with one line saying where the results are, and no process
left behind -- whether the terminal sent SIGINT to the whole process group or someone sent it
to the launcher alone.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import psutil
import pytest

from circumnav.protocol.recording import read_recording

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "circumnav.deploy.cli"]


def _descendants(pid: int) -> dict[int, psutil.Process]:
    try:
        return {p.pid: p for p in psutil.Process(pid).children(recursive=True)}
    except psutil.NoSuchProcess:
        return {}


def _role(p: psutil.Process) -> str:
    """What a process of the run is: the oracle, an agent process, or a named helper."""
    try:
        name, cmd = p.name(), p.cmdline()
    except (psutil.NoSuchProcess, psutil.AccessDenied):
        return "gone"
    if name in ("cn-coverage", "cn-recorder"):
        return name
    for role in ("oracle", "agents"):
        if role in cmd:
            return role
    return name  # e.g. multiprocessing's resource tracker


@pytest.mark.parametrize(
    ("target", "starve"), [("group", False), ("launcher", True)], ids=["group", "launcher"]
)
def test_ctrl_c_keeps_partial_metrics_and_a_closed_recording(
    tmp_path: Path, target: str, starve: bool
) -> None:
    """With ``starve``, the coverage worker is stopped (SIGSTOP) before the Ctrl-C: the state a
    busy machine leaves an idle-priority process in. The final coverage must not wait on it."""
    out = tmp_path / "run"
    # Robots that walk for a very long time: the run is interrupted long before it ends. Grid 64
    # has 256 vertices: coverage goes to its worker process; the recorder is forced into its own.
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "CIRCUMNAV_BENCH_STEPS": "1000000",
        "CIRCUMNAV_RECORDER_PROCESS": "1",
    }
    args = ["run", "--generate", "grid", "--obstacles", "64", "--robots", "6"]
    args += ["--robots-per-process", "3", "--strategy", "bench.walkers:walk"]
    proc = subprocess.Popen(
        [*CLI, *args, "--out", str(out), "--quiet"],
        env=env,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    children: dict[int, psutil.Process] = {}
    try:
        deadline = time.monotonic() + 90
        recording = out / "recording.mcap"
        wanted = Counter({"oracle": 1, "agents": 2, "cn-coverage": 1, "cn-recorder": 1})
        # Wait until every process of the run is up and the run is under way.
        while True:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, ("the run did not get going", children)
            children.update(_descendants(proc.pid))
            roles = Counter(_role(p) for p in children.values() if p.is_running())
            under_way = recording.exists() and recording.stat().st_size > 20_000
            if roles & wanted == wanted and under_way:
                break
            time.sleep(0.1)
        children.update(_descendants(proc.pid))
        if starve:
            for p in children.values():
                if _role(p) == "cn-coverage":
                    p.suspend()
        if target == "group":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    # Every process the run started must be gone: agents, oracle, coverage worker, recorder.
    _, alive = psutil.wait_procs(list(children.values()), timeout=30)
    left = [(p.pid, _role(p)) for p in alive]
    for p in alive:  # a failing run must not leave them behind for the next test either
        with contextlib.suppress(psutil.Error):
            p.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == [
        f"circumnav: interrupted; what was measured so far is in {out / 'metrics.json'}"
    ]
    assert left == []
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


def test_a_sigterm_right_after_the_ctrl_c_does_not_cost_the_metrics(tmp_path: Path) -> None:
    # The launcher answers a Ctrl-C with SIGTERM to the oracle, a moment after the Ctrl-C
    # itself reached the oracle: that SIGTERM used to find the oracle writing its results with
    # no handler left, and killed it (no metrics.json; one CI run in three).
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "CIRCUMNAV_BENCH_STEPS": "1000000"}
    args = ["run", "--generate", "grid", "--obstacles", "16", "--robots", "4"]
    args += ["--strategy", "bench.walkers:walk", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(
        [*CLI, *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 90
        recording = out / "recording.mcap"
        while not (recording.exists() and recording.stat().st_size > 20_000):
            assert proc.poll() is None and time.monotonic() < deadline, "the run did not start"
            time.sleep(0.05)
        oracle = next(p for p in _descendants(proc.pid).values() if _role(p) == "oracle")
        oracle.send_signal(signal.SIGINT)
        time.sleep(0.02)  # the loop has been cancelled and the results are being written
        oracle.send_signal(signal.SIGTERM)
        proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["interrupted"] is True and metrics["complete"] is False
    assert proc.returncode == 130
