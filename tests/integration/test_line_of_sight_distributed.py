"""The line-of-sight radio through the distributed path: real oracle and agent processes over real
Zenoh on loopback, ``--radio line-of-sight`` and ``--comm-range`` on the command line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from circumnav.deploy.sim import simulate
from circumnav.protocol.recording import read_recording
from circumnav.world.maps.io import load_map

pytestmark = pytest.mark.integration

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]


def run_cli(*args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


def trace(run_dir: Path) -> list[tuple[str, float, str, bytes]]:
    out = []
    for r in read_recording(run_dir / "recording.mcap"):
        if r.kind in ("rx", "tx"):
            out.append((r.kind, r.vtime, "/".join(r.key.split("/")[2:]), r.payload))
    return out


RUN = [
    "run",
    "--generate",
    "random",
    "--obstacles",
    "10",
    "--robots",
    "6",
    "--strategy",
    "distinguishable",
    "--backtrack",
    "1",
    "--seed",
    "3",
    "--radio",
    "line-of-sight",
    "--comm-range",
    "12",
    "--quiet",
]


def test_a_line_of_sight_run_over_processes_is_the_in_process_run(tmp_path: Path) -> None:
    traces, metrics = [], []
    for split in (3, 4):  # two agent processes, split differently
        out = tmp_path / f"r{split}"
        res = run_cli(*RUN, "--robots-per-process", str(split), "--out", str(out))
        assert res.returncode == 0, res.stderr[-2000:]
        traces.append(trace(out))
        metrics.append(json.loads((out / "metrics.json").read_text()))
    assert len(traces[0]) > 100 and traces[0] == traces[1]
    got = metrics[0]
    assert got["complete"]
    assert got["radio"] == {
        "kind": "line-of-sight",
        "comm_range": 12.0,
        "robot_radius": 0.0,
        "relayed": 0,
        "relays": 0,
    }
    world = yaml.safe_load((tmp_path / "r3" / "run.yaml").read_text())["world"]
    assert (world["radio"], world["comm_range"]) == ("line-of-sight", 12.0)
    # The same run in one process gives the same metrics.
    here = simulate(
        load_map(tmp_path / "r3" / "map.json"),
        "distinguishable",
        6,
        backtrack=1,
        seed=3,
        radio="line-of-sight",
        comm_range=12.0,
    )
    for key in ("messages", "radio", "actions", "cumulative_distance", "execution_time"):
        assert got[key] == here[key], key


def test_radio_faults_over_line_of_sight(tmp_path: Path) -> None:
    out = tmp_path / "faulty"
    res = run_cli(
        "run",
        "--generate",
        "grid",
        "--obstacles",
        "16",
        "--robots",
        "5",
        "--strategy",
        "indistinguishable",
        "--seed",
        "2",
        "--radio",
        "line-of-sight",
        "--radio-loss",
        "0.2",
        "--delay",
        "0.5",
        "--wait-timeout",
        "30",  # lost messages are waited for this long (the strategies' fault tolerance)
        "--robots-per-process",
        "3",
        "--out",
        str(out),
        "--quiet",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] and metrics["radio"]["kind"] == "line-of-sight"
    radio = metrics["faults"]["radio"]
    assert radio["transmissions"] > 0 and radio["lost"] + radio["delayed"] > 0


@pytest.mark.parametrize(
    ("flags", "needle"),
    [
        (["--radio", "wifi"], "radio must be one of rendezvous, line-of-sight"),
        (["--radio", "line-of-sight", "--comm-range", "-1"], "comm_range must be a positive"),
        (["--radio", "line-of-sight", "--comm-range", "nan"], "comm_range must be a positive"),
        (["--radio", "line-of-sight", "--comm-range", "0"], "comm_range must be a positive"),
        (["--comm-range", "5"], "setting of the line-of-sight radio"),
        (["--radio", "rendezvous", "--comm-range", "5"], "setting of the line-of-sight radio"),
        (["--radio", "line-of-sight", "--comm-range", "far"], "--comm-range"),
    ],
)
def test_bad_radio_flags_are_one_line_and_status_2(
    flags: list[str], needle: str, tmp_path: Path
) -> None:
    out = tmp_path / "never"
    res = run_cli("run", "--robots", "2", *flags, "--out", str(out), "--quiet", timeout=60)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert not out.exists()  # no half-made run folder


def test_bad_radio_in_a_scenario_or_run_yaml(tmp_path: Path) -> None:
    bad = tmp_path / "s.yaml"
    for text, needle in [
        ("radio: wifi\n", "radio"),
        ("radio: line-of-sight\ncomm_range: -2\n", "comm_range"),
        ("comm_range: 3\n", "line-of-sight"),
    ]:
        bad.write_text(text)
        res = run_cli("run", str(bad), "--quiet", timeout=60)
        assert res.returncode == 2, (text, res.stderr)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], res.stderr
    config = tmp_path / "run.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "run_id": "x",
                "out": str(tmp_path),
                "world": {"map": str(tmp_path / "m.json"), "radio": "smoke-signals"},
                "agents": {"strategy": "distinguishable"},
                "transport": {"endpoint": "tcp/127.0.0.1:7447"},
            }
        )
    )
    res = run_cli("oracle", "--config", str(config), timeout=60)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "smoke-signals" in lines[0], res.stderr
