"""End-to-end runs through the distributed path: real processes over real Zenoh on loopback.

Each test starts the oracle and agent processes exactly as ``circumnav run`` (or a user on two
hosts) would, and checks what they leave in the run folder.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import msgpack
import pytest

from circumnav.deploy.replay import unbound
from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.envelope import ENVELOPE_VERSION
from circumnav.protocol.recording import read_recording

pytestmark = pytest.mark.integration

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]


def run_cli(*args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wire_trace(run_dir: Path) -> list[tuple[str, float, str, bytes]]:
    """(kind, virtual time, key without the run id, payload) of applied commands and replies;
    commands without their run id and session nonce, which differ from run to run by design."""
    out = []
    for r in read_recording(run_dir / "recording.mcap"):
        if r.kind in ("rx", "tx"):
            key = "/".join(r.key.split("/")[2:])  # drop "circumnav/<run>"
            out.append((r.kind, r.vtime, key, unbound(r.payload) if r.kind == "rx" else r.payload))
    return out


def test_run_leaves_metrics_recording_and_picture(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = run_cli(
        "run",
        "--generate",
        "grid",
        "--obstacles",
        "9",
        "--robots",
        "4",
        "--strategy",
        "distinguishable",
        "--robots-per-process",
        "2",
        "--seed",
        "3",
        "--out",
        str(out),
        "--quiet",
    )
    assert res.returncode == 0, res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "complete",
        "obstacles",
        "obstacles_circumnavigated",
        "coverage",
        "cumulative_distance",
        "robot_distance",
        "execution_time",
        "time_all_obstacles_circumnavigated",
        "bitangents",
        "bitangents_traveled",
        "messages",
        "collisions",
        "wall_seconds",
        "seed",
        "robots",
        "strategy",
        "backtrack",
        "lower_bounds",
        "distance_ratio",
    ):
        assert key in metrics, key
    assert metrics["complete"] is True
    assert metrics["obstacles_circumnavigated"] == metrics["obstacles"] == 9
    assert metrics["coverage"] == pytest.approx(1.0, abs=1e-6)
    assert len(metrics["robot_distance"]) == 4
    assert metrics["cumulative_distance"] >= metrics["lower_bounds"]["total"] - 1e-9
    t_all = metrics["time_all_obstacles_circumnavigated"]
    d_all = metrics["distance_all_obstacles_circumnavigated"]
    assert 0 < t_all <= metrics["execution_time"]
    assert metrics["lower_bounds"]["perimeters"] - 1e-9 <= d_all  # no boundary: obstacles only
    assert d_all <= metrics["cumulative_distance"] + 1e-9
    assert set(metrics["messages"]) >= {"sent", "delivered", "dropped"}
    assert (out / "final.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    trace = wire_trace(out)
    # Every action is a command applied, or a step of a boundary chain (no command of its own).
    rx = sum(1 for k, *_ in trace if k == "rx")
    assert rx + metrics["wire"]["chained"] == metrics["actions"]
    assert metrics["wire"]["chained"] > 0
    # log dump prints the recording as JSON lines
    dump = run_cli("log", "dump", str(out / "recording.mcap"), "--kind", "rx")
    assert dump.returncode == 0, dump.stderr
    lines = [json.loads(x) for x in dump.stdout.splitlines()]
    assert len(lines) == rx and lines[0]["message"]["type"] == "Command"


def test_same_seed_gives_an_identical_recording(tmp_path: Path) -> None:
    traces = []
    for i in range(2):
        out = tmp_path / f"r{i}"
        res = run_cli(
            "run",
            "--generate",
            "random",
            "--obstacles",
            "8",
            "--robots",
            "5",
            "--strategy",
            "indistinguishable",
            "--robots-per-process",
            str(2 + i),
            "--seed",
            "11",
            "--out",
            str(out),
            "--quiet",
        )
        assert res.returncode == 0, res.stderr
        traces.append(wire_trace(out))
    assert len(traces[0]) > 50
    assert traces[0] == traces[1]


def test_observations_on_the_wire_carry_no_coordinates(tmp_path: Path) -> None:
    from circumnav.world.maps.generators import generate
    from circumnav.world.maps.io import map_to_dict

    # The world map moved to coordinates no length or angle can equal by accident.
    d = map_to_dict(generate("world", seed=2))
    d["obstacles"] = [
        [[x * 1.0137 + 1234.567, y * 1.0137 - 4321.123] for x, y in o] for o in d["obstacles"]
    ]
    map_file = tmp_path / "world.json"
    map_file.write_text(json.dumps(d))
    out = tmp_path / "run"
    res = run_cli(
        "run",
        "--map",
        str(map_file),
        "--robots",
        "3",
        "--strategy",
        "distinguishable",
        "--seed",
        "2",
        "--out",
        str(out),
        "--quiet",
    )
    assert res.returncode == 0, res.stderr
    world = json.loads((out / "map.json").read_text())
    coords = {c for o in world["obstacles"] for p in o for c in p}
    n_obstacles = len(world["obstacles"])
    seen = 0
    for kind, _, _key, payload in wire_trace(out):
        if kind != "tx":
            continue
        reply = codec.decode(payload, m.Reply)
        obs = reply.result
        if not isinstance(obs, m.Observation):
            continue
        seen += 1
        n = len(obs.bitangents)
        assert all(b.rank == i and b.angle not in coords for i, b in enumerate(obs.bitangents))
        assert all(b.colour is not None and 0 <= b.colour <= n_obstacles for b in obs.bitangents)
        assert obs.arrival_rank is None or 0 <= obs.arrival_rank < n
        assert all(0 <= r < 3 for r in obs.robots)
        assert obs.traveled not in coords
    assert seen > 10


def _start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as f:  # the child keeps its own copy of the descriptor
        return subprocess.Popen([*CLI, *args], stdout=f, stderr=subprocess.STDOUT)


def _observer(ep: str, run: str, oracle: subprocess.Popen[bytes], timeout: float = 40) -> Any:
    """A Zenoh session connected to the oracle at ``ep``, returned once it sees the oracle's
    liveliness token (then it knows the oracle's subscriptions too)."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["{ep}"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    deadline = time.monotonic() + timeout
    session = None
    while session is None:
        assert oracle.poll() is None, "the oracle exited"
        assert time.monotonic() < deadline, "could not connect to the oracle"
        try:
            session = zenoh.open(conf)
        except Exception:
            time.sleep(0.2)  # the oracle is not listening yet: retry
    while True:
        assert oracle.poll() is None, "the oracle exited"
        assert time.monotonic() < deadline, "the oracle never became visible"
        replies = session.liveliness().get(keys.oracle_alive(run), timeout=1.0)
        if any(r.ok is not None for r in replies):
            return session


def _wait_matched(session: Any, keys_: list[str], timeout: float = 20) -> list[Any]:
    """Publishers on ``keys_``, returned once each has a matching subscriber (the oracle's)."""
    pubs = [session.declare_publisher(k) for k in keys_]
    deadline = time.monotonic() + timeout
    while not all(p.matching_status.matching for p in pubs):
        assert time.monotonic() < deadline, "the oracle does not subscribe to " + repr(keys_)
        time.sleep(0.02)
    return pubs


def _wait_status(session: Any, run: str, until: Any, timeout: float = 120) -> m.Status:
    """The first status the oracle publishes that satisfies ``until``."""
    seen: list[m.Status] = []
    sub = session.declare_subscriber(
        keys.operator_status(run),
        lambda sample: seen.append(codec.decode(sample.payload.to_bytes(), m.Status)),
    )
    try:
        deadline = time.monotonic() + timeout
        while True:
            hits = [st for st in list(seen) if until(st)]
            if hits:
                return hits[0]
            assert time.monotonic() < deadline, f"no such status; last {seen[-1:]}"
            time.sleep(0.02)
    finally:
        sub.undeclare()


def test_oracle_survives_garbage_on_its_keys(tmp_path: Path) -> None:
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    out = tmp_path / "run"
    oracle = _start(
        [
            "oracle",
            "--generate",
            "grid",
            "--obstacles",
            "4",
            "--robots",
            "2",
            "--strategy",
            "distinguishable",
            "--listen",
            ep,
            "--run-id",
            "g1",
            "--out",
            str(out),
        ],
        tmp_path / "oracle.log",
    )
    try:
        session = _observer(ep, "g1", oracle)
        junk = [
            b"",
            b"\xff\xfe",
            msgpack.packb([ENVELOPE_VERSION, [msgpack.packb([2, 40, 0, 0, [3, -5], "g1", 1])]]),
            msgpack.packb([9, 9, 9]),
            msgpack.packb([ENVELOPE_VERSION, [msgpack.packb([2, 40, 1, 0, [1]])]]),
            os.urandom(3000),
        ]
        targets = [
            "circumnav/g1/host/0/cmd",
            "circumnav/g1/host/1/cmd",
            "circumnav/g1/host/77/cmd",
        ]
        # Each key reaches a subscriber of the oracle's before anything is said on it.
        for pub in _wait_matched(session, targets):
            for payload in junk:
                pub.put(payload)
        # The old envelope form, naming a reply address: nothing is ever sent where it says.
        forged = msgpack.packb(
            [1, "circumnav/g1/robot/1/obs", [["circumnav/g1/robot/0/cmd", b"x"]]]
        )
        session.put("circumnav/g1/host/0/cmd", forged)
        agents = _start(
            [
                "agents",
                "--ids",
                "0-1",
                "--connect",
                ep,
                "--run-id",
                "g1",
                "--strategy",
                "distinguishable",
            ],
            tmp_path / "agents.log",
        )
        # More garbage while the run goes on.
        for _ in range(20):
            for payload in junk:
                session.put("circumnav/g1/host/0/cmd", payload)
            time.sleep(0.01)
        assert oracle.wait(timeout=120) == 0
        assert agents.wait(timeout=30) == 0
        session.close()
    finally:
        for p in (oracle,):
            if p.poll() is None:
                p.kill()
    metrics = json.loads((out / "metrics.json").read_text())
    print("bad payloads counted:", metrics["wire"]["bad"])
    # Everything said before the run is counted (the keys were matched first), plus the forged
    # envelope; of what was said during the run, whatever arrived before the end.
    assert len(targets) * len(junk) + 1 <= metrics["wire"]["bad"]
    assert metrics["wire"]["bad"] <= len(targets) * len(junk) + 2 + 20 * len(junk)
    assert metrics["complete"] is True


@pytest.mark.slow  # 30 s of waiting for the oracle to notice; CI runs the slow tests too
def test_a_killed_agent_process_does_not_hang_the_run(tmp_path: Path) -> None:
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    out = tmp_path / "run"
    oracle = _start(
        [
            "oracle",
            "--generate",
            "grid",
            "--obstacles",
            "16",
            "--robots",
            "6",
            "--strategy",
            "distinguishable",
            "--listen",
            ep,
            "--run-id",
            "k1",
            "--out",
            str(out),
            "--clock",
            "realtime",
            "--realtime-scale",
            "20",
        ],
        tmp_path / "oracle.log",
    )
    session = _observer(ep, "k1", oracle)
    common = [
        "--connect",
        ep,
        "--run-id",
        "k1",
        "--strategy",
        "distinguishable",
        "--wait-timeout",
        "60",
    ]
    survivors = _start(["agents", "--ids", "0-2", *common], tmp_path / "a0.log")
    victims = _start(["agents", "--ids", "3-5", *common], tmp_path / "a1.log")
    try:
        # Kill once the run is well under way (6 robots joined and acting), not after a guess.
        _wait_status(session, "k1", lambda st: st.actions >= 60 and not st.done)
        assert oracle.poll() is None, "the run ended before the kill"
        victims.send_signal(signal.SIGKILL)
        assert oracle.wait(timeout=180) == 0
        assert survivors.wait(timeout=30) == 0
    finally:
        session.close()
        for p in (oracle, survivors, victims):
            if p.poll() is None:
                p.kill()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["robots_crashed"] == [3, 4, 5]
    assert metrics["robots_finished"] == 3


def test_bounded_sensor_range_through_real_processes(tmp_path: Path) -> None:
    """Sec 6.4 through the oracle process: gaps 3, 3, 2, 2, 4, ... and a range of 3.5 leave the
    robots five reachable obstacles of eight (tests/unit/strategies/test_bounded_range_runs.py)."""
    out = tmp_path / "run"
    res = run_cli(
        "run",
        *("--generate", "chain", "--obstacles", "8", "--seed", "5", "--robots", "3"),
        *("--strategy", "distinguishable", "--sensor-range", "3.5", "--out", str(out), "--quiet"),
    )
    assert res.returncode == 0, res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] and metrics["sensor_range"] == 3.5
    assert metrics["obstacles_reachable"] == metrics["obstacles_circumnavigated"] == 5
    assert 0 < metrics["longest_bitangent_traveled"] <= 3.5 and metrics["coverage"] < 1
    assert "sensor_range: 3.5" in (out / "run.yaml").read_text()


@pytest.mark.parametrize(
    "args, needle",
    [
        (["run", "--robots", "0"], "--robots"),
        (["run", "--generate", "nosuchkind", "--quiet"], "nosuchkind"),
        (["run", "--strategy", "nosuch", "--quiet"], "nosuch"),
        (["run", "--clock", "sundial", "--quiet"], "clock"),
        (["agents", "--ids", "x-y"], "--ids"),
        (["run", "--sensor-range", "0", "--quiet"], "sensor_range"),
    ],
)
def test_bad_command_lines_get_one_line_and_status_2(args: list[str], needle: str) -> None:
    res = run_cli(*args, timeout=60)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr


def test_bad_scenario_file(tmp_path: Path) -> None:
    bad = tmp_path / "s.yaml"
    for text, needle in [
        ("robots: [1, 2\n", "YAML"),
        ("robots: -3\n", "robots"),
        ("speeed: 2\n", "speeed"),
        ("map: nowhere.json\n", "nowhere.json"),
    ]:
        bad.write_text(text)
        res = run_cli("run", str(bad), "--quiet", timeout=60)
        assert res.returncode == 2, (text, res.stderr)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], res.stderr
