"""Fault injection and replay through the distributed path (real processes over real Zenoh).

One run with every kind of fault but a killed process is shared by most tests: its faults must
be counted and recorded, its metrics must replay exactly from the recording, each agent must
replay against its recorded replies, and a rerun from the recorded seed must give the same
recording message for message, faults included.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import msgpack
import pytest

from circumnav.protocol import codec
from circumnav.protocol import messages as m
from circumnav.protocol.recording import Recorder, read_metadata, read_recording

pytestmark = pytest.mark.integration

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
SMALL = ["--generate", "grid", "--obstacles", "9", "--robots", "4", "--robots-per-process", "2"]


def run_cli(*args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def faulty_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("faults") / "run"
    plan = out.parent / "plan.yaml"
    plan.write_text("radio_delay: 0.3\nradio_reorder: 0.5\ncrash: [2@30]\n")
    res = run_cli(
        "run",
        *SMALL,
        "--seed",
        "3",
        "--wait-timeout",
        "50",
        "--fault-plan",
        str(plan),
        "--radio-loss",
        "0.2",
        "--link-loss",
        "0.05",
        "--duplicate",
        "0.2",
        "--out",
        str(out),
        "--quiet",
    )
    assert res.returncode == 0, res.stderr
    return out


def test_every_fault_is_counted_and_recorded(faulty_run: Path) -> None:
    metrics = json.loads((faulty_run / "metrics.json").read_text())
    faults = metrics["faults"]
    assert faults["plan"]["radio_loss"] == 0.2 and faults["plan"]["link_duplicate"] == 0.2
    assert faults["crashed"] == [{"robot": 2, "at": 30.0}]
    assert metrics["robots_crashed"] == [2] and metrics["robots_finished"] == 3
    for side in ("commands", "replies"):
        assert faults["link"][side]["drop"] > 0 and faults["link"][side]["duplicate"] > 0
    radio = faults["radio"]
    assert radio["transmissions"] > 0 and radio["delayed"] > 0
    assert radio["delivered"] + radio["dropped"] + radio["duplicated"] >= radio["transmissions"]
    assert metrics["wire"]["duplicates"] > 0  # the oracle's dedup was exercised for real
    assert "radio_loss: 0.2" in (faulty_run / "faults.yaml").read_text()
    assert json.loads(read_metadata(faulty_run / "recording.mcap")["faults"])["radio_loss"] == 0.2
    kinds: dict[str, int] = {}
    for r in read_recording(faulty_run / "recording.mcap"):
        if r.kind == "fault":
            k = msgpack.unpackb(r.payload)["fault"]
            kinds[k] = kinds.get(k, 0) + 1
    assert {"crash", "radio-delay", "drop", "duplicate"} <= set(kinds)
    drops = faults["link"]["commands"]["drop"] + faults["link"]["replies"]["drop"]
    assert kinds["drop"] == drops


def test_replay_recomputes_the_metrics(faulty_run: Path, tmp_path: Path) -> None:
    res = run_cli("replay", str(faulty_run))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "measures match" in res.stdout and "MISMATCH" not in res.stdout
    # A metrics.json that does not match its recording is caught.
    copy = tmp_path / "run"
    shutil.copytree(faulty_run, copy)
    metrics = json.loads((copy / "metrics.json").read_text())
    metrics["cumulative_distance"] += 1.0
    (copy / "metrics.json").write_text(json.dumps(metrics))
    res = run_cli("replay", str(copy))
    assert res.returncode == 1 and "cumulative_distance" in res.stdout


def _tampered(src: Path, dst: Path, robot: int, seq: int) -> m.Action:
    """Copy ``src``'s recording into ``dst`` with robot's command ``seq`` changed."""
    shutil.copytree(src, dst)
    path = dst / "recording.mcap"
    records = list(read_recording(src / "recording.mcap"))
    changed: m.Action | None = None
    with Recorder(path, read_metadata(src / "recording.mcap")) as rec:
        for r in records:
            payload = r.payload
            if r.kind == "rx":
                cmd = codec.decode(payload, m.Command)
                if cmd.robot == robot and cmd.seq == seq:
                    changed = m.Observe() if not isinstance(cmd.action, m.Observe) else m.Wait(1.0)
                    payload = codec.encode(dataclasses.replace(cmd, action=changed))
            rec.record(r.kind, r.key, payload, r.vtime, r.wall)
    assert changed is not None
    return changed


def test_replay_agent_matches_and_finds_a_tampered_command(
    faulty_run: Path, tmp_path: Path
) -> None:
    for robot in (0, 2):  # a survivor and the robot that crashed at t=30
        res = run_cli("replay", str(faulty_run), "--agent", str(robot))
        assert res.returncode == 0, res.stdout + res.stderr
        assert "sent exactly" in res.stdout
    changed = _tampered(faulty_run, tmp_path / "run", robot=1, seq=7)
    res = run_cli("replay", str(tmp_path / "run"), "--agent", "1")
    assert res.returncode == 1
    assert "diverges at seq 7" in res.stdout and type(changed).__name__ in res.stdout


def test_verify_reruns_the_faulty_run_message_for_message(faulty_run: Path, tmp_path: Path) -> None:
    res = run_cli("replay", str(faulty_run), "--verify", "--verify-out", str(tmp_path / "rerun"))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "commands and replies match" in res.stdout


def test_a_truncated_recording_still_replays(faulty_run: Path, tmp_path: Path) -> None:
    copy = tmp_path / "run"
    shutil.copytree(faulty_run, copy)
    (copy / "metrics.json").unlink()  # as an oracle that crashed leaves it
    data = (copy / "recording.mcap").read_bytes()
    (copy / "recording.mcap").write_bytes(data[: len(data) // 2])
    res = run_cli("replay", str(copy), "--render", str(tmp_path / "run.gif"), "--frames", "8")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "ends early" in res.stdout and "no metrics.json" in res.stdout
    assert (tmp_path / "run.gif").read_bytes()[:3] == b"GIF"


def test_a_process_killed_before_its_robots_join_does_not_hang_the_run(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = run_cli(
        "run",
        *SMALL,
        "--seed",
        "3",
        "--wait-timeout",
        "50",
        "--kill-process",
        "1@0.2",
        "--out",
        str(out),
        "--quiet",
        timeout=60,  # far below the oracle's 60 s join timeout
    )
    assert res.returncode == 0, res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["robots_crashed"] == [2, 3]
    assert metrics["faults"]["killed_processes"] == [{"process": 1, "robots": [2, 3]}]
    assert metrics["obstacles_circumnavigated"] == 9
    res = run_cli("replay", str(out))
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.parametrize(
    "flags, needle",
    [
        (["--radio-loss", "1.5"], "radio_loss"),
        (["--crash", "two@3"], "crash"),
        (["--delay-distribution", "gamma", "--delay", "1"], "delay_distribution"),
        (["--kill-process", "7@1"], "kill_process"),
    ],
)
def test_bad_fault_flags_get_one_line_and_status_2(flags: list[str], needle: str) -> None:
    res = run_cli("run", *SMALL, *flags, "--quiet", timeout=60)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr


def run_and_load(out: Path, *flags: str, timeout: float = 240) -> dict[str, Any]:
    """``circumnav run FLAGS --out OUT --quiet``, which must succeed; its metrics."""
    res = run_cli("run", *flags, "--out", str(out), "--quiet", timeout=timeout)
    assert res.returncode == 0, res.stderr
    return json.loads((out / "metrics.json").read_text())  # type: ignore[no-any-return]


def test_a_realtime_run_replays_exactly(tmp_path: Path) -> None:
    # Under the realtime clock commands are applied when they arrive; the recording says when
    # and which events were released together, which is all a replay needs -- also with lost,
    # duplicated and retransmitted messages on both the radio and the wire.
    out = tmp_path / "rt"
    metrics = run_and_load(
        out,
        *SMALL,
        *("--strategy", "distinguishable", "--clock", "realtime", "--realtime-scale", "100"),
        *("--seed", "3", "--radio-loss", "0.2", "--link-loss", "0.05", "--duplicate", "0.2"),
        *("--wait-timeout", "50"),
    )
    assert metrics["clock"] == "realtime" and metrics["complete"]
    # Boundary chains went on without replies: the recording says when each step was released.
    assert metrics["wire"]["chained"] > 0
    res = run_cli("replay", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "measures match" in res.stdout and "MISMATCH" not in res.stdout
    # A rerun cannot be compared message for message: refused in one line.
    res = run_cli("replay", str(out), "--verify")
    assert res.returncode == 2 and "not reproducible" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_a_realtime_run_with_delayed_messages_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "rt"
    run_and_load(
        out,
        *SMALL,
        "--clock",
        "realtime",
        "--realtime-scale",
        "200",
        "--delay",
        "0.5",
        *("--wait-timeout", "50"),
    )
    res = run_cli("replay", str(out))
    assert res.returncode == 2 and "delayed messages" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_heavy_duplication_causes_no_chain_reaction(tmp_path: Path) -> None:
    # Regression: with half of all messages duplicated, copies of an old reply made robots
    # resend their command, whose copies the oracle answered with copies of its cached reply...
    # This run (seed 0, 10 robots, grid 9) once received 20 million duplicates for 431 actions.
    metrics = run_and_load(
        tmp_path / "dup",
        *("--generate", "grid", "--obstacles", "9", "--robots", "10", "--robots-per-process", "5"),
        *("--seed", "0", "--duplicate", "0.5", "--wait-timeout", "60"),
        timeout=120,
    )
    assert metrics["complete"]
    assert metrics["wire"]["duplicates"] < 20 * metrics["actions"], metrics["wire"]
