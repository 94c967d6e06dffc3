"""Authenticated, access-controlled runs with real processes (``circumnav deploy keys``).

The oracle is the Zenoh router with the deployment's access control; every host is a client
with its own credentials. A compromised host (host 1's credentials in an attacker's process,
:mod:`tests.helpers.attack`) publishes forged commands, garbage and replays on every key it can
name while the run goes on; nothing of it may change the run.
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.recording import read_recording
from tests.helpers.attack import MARK, forbidden_keys
from tests.helpers.deployed import CLI, DeployedRun, comparable, deploy_keys

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_listening(port: int, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            time.sleep(0.1)
    raise AssertionError(f"nothing listens on {port}")


def _edited(src: Path, dst: Path, pattern: str, repl: str) -> Path:
    text, n = re.subn(pattern, repl, src.read_text())
    assert n, pattern
    dst.write_text(text)
    return dst


def _agent(config: Path, ids: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [*CLI, "agents", "--zenoh-config", str(config), "--ids", ids],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _one_line_exit_2(proc: subprocess.Popen[str], within: float = 15.0) -> str:
    """``proc`` must exit with status 2 and one line on stderr within ``within`` seconds (of
    which a Python start-up on a loaded machine takes a few); return the line."""
    _, err = proc.communicate(timeout=within)
    lines = err.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def baseline(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:  # type: ignore[type-arg]
    """A secure run unattacked: its metrics, and its recording (the attacker replays it)."""
    tmp = tmp_path_factory.mktemp("baseline")
    deploy_keys(tmp / "deploy", hosts=2, robots=6, endpoint=f"tcp/127.0.0.1:{free_port()}")
    run = DeployedRun(tmp / "deploy", tmp / "run")
    try:
        run.start()
        metrics = run.wait()
    finally:
        run.kill()
    assert metrics["complete"] is True
    return tmp / "run", metrics


def test_a_compromised_host_changes_nothing(tmp_path: Path, baseline: tuple[Path, dict]) -> None:  # type: ignore[type-arg]
    base_dir, base_metrics = baseline
    port = free_port()
    dep = tmp_path / "deploy"
    plan = deploy_keys(dep, hosts=2, robots=6, endpoint=f"tcp/127.0.0.1:{port}")
    run = DeployedRun(dep, tmp_path / "run")
    attacker = None
    checks: list[subprocess.Popen[str]] = []
    try:
        run.start_oracle()
        summary_path = tmp_path / "attack.json"
        attacker = subprocess.Popen(
            [
                *(sys.executable, "-m", "tests.helpers.attack", "--deploy", str(dep)),
                *("--replay", str(base_dir / "recording.mcap"), "--out", str(summary_path)),
                *("--stop-at", str(base_metrics["actions"] // 3)),
            ],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        _wait_listening(port)
        # A wrong password, an unknown user, and host 1's real credentials claiming host 0's
        # robots: each agent process exits with one line and status 2; the run goes on.
        password = r'"password": "[^"]+"'
        wrong = _edited(dep / "host-0.json5", tmp_path / "wrong.json5", password, '"password": "x"')
        nobody = _edited(dep / "host-0.json5", tmp_path / "nobody.json5", r'"host-0"', '"nobody"')
        checks = [_agent(wrong, "0-2"), _agent(nobody, "0-2"), _agent(dep / "host-1.json5", "0-2")]
        outcomes = [_one_line_exit_2(p) for p in checks]
        assert "refused this session" in outcomes[0] and "refused this session" in outcomes[1]
        assert "refused robots 0-2 (not_yours" in outcomes[2], outcomes[2]
        assert attacker.stdout is not None
        line = attacker.stdout.readline().strip()
        assert line == "READY", line + attacker.communicate(timeout=30)[0]
        for k in (0, 1):
            run.start_host(k)
        metrics = run.wait()
        out, _ = attacker.communicate(timeout=120)
        assert attacker.returncode == 0, out
    finally:
        run.kill()
        for p in [*checks, *([attacker] if attacker is not None else [])]:
            if p.poll() is None:
                p.kill()
    summary = json.loads(summary_path.read_text())
    print("attack:", json.dumps(summary))  # the figures, with pytest -s
    assert not summary["late"], summary  # it stopped while the run was still going
    # The world never noticed: the same run as the unattacked one, measure for measure.
    assert metrics["complete"] is True
    assert comparable(metrics) == comparable(base_metrics)
    for counter in ("replies", "joins"):  # the same answers, the same sessions
        assert metrics["wire"][counter] == base_metrics["wire"][counter]
    # 0 forbidden publications delivered, out of at least 1,000.
    assert summary["forbidden_tried"] >= 1000
    delivered = summary["delivered"]
    # A subscription to ** gets host 1's own replies and nothing else.
    assert delivered["host1_everything_keys"] == [keys.host_obs(plan["run_id"], 1)]
    assert delivered["host1_everything_forged"] == 0
    assert delivered["host1_on_host0_keys"] == 0
    assert delivered["host0_obs_forged"] == delivered["host1_obs_forged"] == 0
    assert delivered["operator_forged"] == 0
    assert delivered["host1_saw_tokens"] == []
    assert summary["operator_received"] > 0 and summary["host0_obs_received"] > 0  # spies work
    # On its own key host 1 could publish: every message refused and counted, exactly.
    sent = summary["allowed_sent"]
    host0 = set(plan["hosts"][0]["robots"])
    replays = [r.payload for r in read_recording(base_dir / "recording.mcap") if r.kind == "rx"]
    replayed_host0 = sum(1 for p in replays if codec.decode(p, m.Command).robot in host0)
    wire = metrics["wire"]
    claimed = 3  # the joins of the process that claimed robots 0-2
    assert wire["refused_foreign"] == sent["commands"] + sent["joins"] + replayed_host0 + claimed
    assert wire["refused_run"] == len(replays) - replayed_host0
    assert wire["refused_session"] == 0
    assert wire["bad"] == sent["garbage"]
    # Nothing the attacker sent was applied, and nothing reached the oracle on a forbidden key.
    records = list(read_recording(tmp_path / "run" / "recording.mcap"))
    forbidden = set(forbidden_keys(plan["run_id"]))
    assert not [r for r in records if r.kind == "rx" and MARK in r.payload]
    arrivals = [r for r in records if r.kind in ("rx-bad", "rx-refused", "rx-dup")]
    assert arrivals and not [r for r in arrivals if r.key in forbidden and MARK in r.payload]
    host0_cmd = keys.host_cmd(plan["run_id"], 0)  # host 0's own retransmissions arrive there
    assert not [r for r in arrivals if r.key in forbidden and r.key != host0_cmd]
    own = keys.host_cmd(plan["run_id"], 1)
    refused_here = [r for r in records if r.kind == "rx-refused"]
    assert refused_here and all(r.key == own for r in refused_here)


def test_secure_and_tls_runs_match_the_plain_run(tmp_path: Path) -> None:
    args = ["run", "--generate", "grid", "--obstacles", "9", "--robots", "5"]
    args += ["--strategy", "indistinguishable", "--robots-per-process", "3", "--seed", "2"]
    results = {}
    for mode in ("plain", "secure", "tls"):
        out = tmp_path / mode
        flags = {"plain": [], "secure": ["--secure"], "tls": ["--tls"]}[mode]
        res = subprocess.run(
            [*CLI, *args, *flags, "--out", str(out), "--quiet"],
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert res.returncode == 0, res.stderr
        results[mode] = json.loads((out / "metrics.json").read_text())
    assert comparable(results["secure"]) == comparable(results["plain"])
    assert comparable(results["tls"]) == comparable(results["plain"])
    deploy = tmp_path / "tls" / "deploy"
    assert (deploy / "ca.pem").exists() and (deploy / "host-1.json5").exists()
    assert (deploy / "oracle.json5").stat().st_mode & 0o077 == 0


@pytest.mark.slow
def test_over_tls_a_missing_certificate_cannot_join(tmp_path: Path) -> None:
    port = free_port()
    dep = tmp_path / "deploy"
    deploy_keys(dep, hosts=2, robots=4, endpoint=f"tcp/127.0.0.1:{port}", tls=True)
    run = DeployedRun(dep, tmp_path / "run")
    try:
        run.start_oracle()  # the hosts come after the checks: the run itself takes a second
        _wait_listening(port)
        config = json.loads((dep / "host-0.json5").read_text().split("\n", 1)[1])
        tls = config["transport"]["link"]["tls"]
        del tls["connect_certificate_base64"], tls["connect_private_key_base64"]
        bare = tmp_path / "bare.json5"
        bare.write_text(json.dumps(config))
        assert "refused this session" in _one_line_exit_2(_agent(bare, "0-1"))
        # Host 1's certificate with host 0's password: authenticated, but no subject matches
        # (name AND certificate), so it may do nothing at all and never sees the oracle.
        with_other = json.loads(json.dumps(config))
        other = json.loads((dep / "host-1.json5").read_text().split("\n", 1)[1])
        with_other["transport"]["link"]["tls"] = other["transport"]["link"]["tls"]
        mixed = tmp_path / "mixed.json5"
        mixed.write_text(json.dumps(with_other))
        res = subprocess.run(
            [*CLI, "agents", "--zenoh-config", str(mixed), "--ids", "0-1", "--oracle-timeout", "3"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert res.returncode == 2 and "no oracle" in res.stderr, res.stderr
        for k in (0, 1):
            run.start_host(k)
        metrics = run.wait()
    finally:
        run.kill()
    assert metrics["complete"] is True and metrics["robots_crashed"] == []


ROUTER = r"""
import sys, time, zenoh
# What `cd DIR && zenohd -c oracle.json5` does: no zenohd is packaged, a router opened from
# Python with the same file enforces the same rules (docs/deploy.md).
session = zenoh.open(zenoh.Config.from_file("oracle.json5"))
print("listening", flush=True)
sys.stdin.read()  # until the test closes our stdin
session.close()
"""


def test_a_stock_router_with_the_same_config(tmp_path: Path) -> None:
    port = free_port()
    dep = tmp_path / "deploy"
    deploy_keys(dep, hosts=2, robots=4, endpoint=f"tcp/127.0.0.1:{port}")
    router = subprocess.Popen(
        [sys.executable, "-c", ROUTER],
        cwd=dep,  # the dictionary file is named relative to it
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    run = DeployedRun(dep, tmp_path / "run")
    try:
        assert router.stdout is not None and router.stdout.readline().strip() == "listening"
        run.start_oracle_as_client()
        for k in (0, 1):
            run.start_host(k)
        metrics = run.wait()
    finally:
        run.kill()
        router.communicate(input="", timeout=30)
    assert metrics["complete"] is True and metrics["robots_crashed"] == []
    assert metrics["wire"]["replies"] + metrics["wire"]["chained"] == metrics["actions"]


def test_the_issues_impostor_is_refused_at_once(tmp_path: Path) -> None:
    """Issue 13, as a new user found it: while a run goes on (no --secure), a second agent
    process claims robots 0-4. It used to be answered with their cached replies and hang; now
    it is refused (they have joined already) and exits 2 with one line; the run is unharmed."""
    out = tmp_path / "run"
    args = ["run", "--generate", "grid", "--obstacles", "16", "--robots", "10"]
    args += ["--strategy", "bench.walkers:slow_distinguishable", "--param", "pause=0.05"]
    args += ["--robots-per-process", "5", "--seed", "1", "--out", str(out), "--quiet"]
    run = subprocess.Popen([*CLI, *args], cwd=ROOT, stdout=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while (
            not (out / "recording.mcap").exists() or (out / "recording.mcap").stat().st_size < 5000
        ):
            assert run.poll() is None and time.monotonic() < deadline, "the run did not start"
            time.sleep(0.1)
        config = yaml.safe_load((out / "run.yaml").read_text())
        where = ["--run-id", config["run_id"], "--connect", config["transport"]["endpoint"]]
        impostor = subprocess.run(
            [*CLI, "agents", "--ids", "0-4", *where, "--strategy", "distinguishable"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert run.wait(timeout=240) == 0
    finally:
        if run.poll() is None:
            run.kill()
    lines = impostor.stderr.strip().splitlines()
    assert impostor.returncode == 2 and len(lines) == 1, impostor.stderr
    assert "refused robots 0-4 (in_session" in lines[0]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] is True and metrics["robots_crashed"] == []
    assert metrics["wire"]["refused_session"] == 5  # its five joins, and nothing else of it
