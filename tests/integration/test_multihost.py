"""A real multi-host run: three Linux network namespaces joined by veth pairs and a bridge.

The oracle (the router) runs in one namespace, two agent hosts in two others, each reaching it
only over its own veth link, with the deployment's credentials and access control, over TCP and
over TLS. Mid-run the test cuts host 1's link (``ip link set down``): the router's lease runs
out, host 1's token goes, its robots count as crashed, and host 0's robots complete with the
fault-tolerant strategy.

Needs root and ``ip netns`` (iproute2); skipped otherwise. The namespaces are removed even when
the test fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.helpers.deployed import DeployedRun, deploy_keys

pytestmark = [pytest.mark.integration, pytest.mark.slow]

PORT = 7447


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=30)


def _can_make_namespaces() -> bool:
    if shutil.which("ip") is None or os.geteuid() != 0:
        return False
    name = f"cnprobe{os.getpid()}"
    try:
        _ip("netns", "add", name)
    except (subprocess.CalledProcessError, OSError):
        return False
    _ip("netns", "del", name)
    return True


class Network:
    """Namespaces ``o`` (the oracle, 10.77.0.1 on a bridge) and ``h0``, ``h1`` (10.77.0.2, .3),
    each host joined to the bridge by a veth pair whose oracle-side end is ``vo<k>``."""

    def __init__(self) -> None:
        tag = f"{os.getpid() % 100000}"
        self.ns = {"o": f"cno{tag}", "h0": f"cnh0{tag}", "h1": f"cnh1{tag}"}
        self.made: list[str] = []

    def up(self) -> None:
        o = self.ns["o"]
        for ns in self.ns.values():
            _ip("netns", "add", ns)
            self.made.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        _ip("-n", o, "link", "add", "br0", "type", "bridge")
        _ip("-n", o, "addr", "add", "10.77.0.1/24", "dev", "br0")
        _ip("-n", o, "link", "set", "br0", "up")
        for k in (0, 1):
            h = self.ns[f"h{k}"]
            _ip("-n", o, "link", "add", f"vo{k}", "type", "veth", "peer", "name", "vh", "netns", h)
            _ip("-n", o, "link", "set", f"vo{k}", "master", "br0")
            _ip("-n", o, "link", "set", f"vo{k}", "up")
            _ip("-n", h, "addr", "add", f"10.77.0.{2 + k}/24", "dev", "vh")
            _ip("-n", h, "link", "set", "vh", "up")

    def cut(self, k: int) -> None:
        """Take host ``k``'s link down (the cable pulled)."""
        _ip("-n", self.ns["o"], "link", "set", f"vo{k}", "down")

    def prefix(self, role: str) -> list[str]:
        return ["ip", "netns", "exec", self.ns[role]]

    def down(self) -> None:
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)
        self.made.clear()


@pytest.fixture
def network() -> Iterator[Network]:
    if not _can_make_namespaces():
        pytest.skip("needs root and `ip netns` (iproute2)")
    net = Network()
    try:
        net.up()
        yield net
    finally:
        net.down()


def _progress(recording: Path) -> int:
    return recording.stat().st_size if recording.exists() else 0


@pytest.mark.parametrize("tls", [False, True], ids=["tcp", "tls"])
def test_three_hosts_and_a_cut_link(tmp_path: Path, network: Network, tls: bool) -> None:
    dep = tmp_path / "deploy"
    plan = deploy_keys(dep, hosts=2, robots=6, endpoint=f"tcp/10.77.0.1:{PORT}", tls=tls)
    assert plan["endpoint"] == f"{'tls' if tls else 'tcp'}/10.77.0.1:{PORT}"
    prefix = {
        "oracle": network.prefix("o"),
        "host-0": network.prefix("h0"),
        "host-1": network.prefix("h1"),
    }
    # A map big enough that the run is still going when the link is cut.
    scenario = ["--generate", "grid", "--obstacles", "36", "--strategy", "distinguishable"]
    scenario += ["--backtrack", "1", "--seed", "4"]
    run = DeployedRun(dep, tmp_path / "run", scenario=scenario, prefix=prefix)
    try:
        run.start()
        recording = tmp_path / "run" / "recording.mcap"
        deadline = time.monotonic() + 120
        while _progress(recording) < 30_000:  # the hosts joined over their links and act
            assert run.procs["oracle"].poll() is None, run.log("oracle")
            assert time.monotonic() < deadline, "the run did not get going over the veths"
            time.sleep(0.1)
        network.cut(1)
        metrics = run.wait(timeout=300)
        host1 = run.procs["host-1"]
        host1.wait(timeout=60)  # it notices the router is gone and stops
    finally:
        run.kill()
    lost = plan["hosts"][1]["robots"]
    assert metrics["robots_crashed"] == lost, run.log("oracle")
    assert metrics["robots_finished"] == len(plan["hosts"][0]["robots"])
    assert metrics["complete"] is True  # the survivors explored everything
    assert metrics["wire"]["refused_foreign"] == metrics["wire"]["bad"] == 0
