"""A run deployed as across machines: ``circumnav deploy keys``, then ``circumnav oracle --plan``
as the router and one ``circumnav agents`` client per host, each with its own credentials.

``prefix`` runs every process under a command prefix (``ip netns exec NS``), for the multi-host
test; without it they all run here on loopback.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
#: The strategy of the deployed test runs: the distinguishable one, each action PAUSE wall
#: seconds late, so that a run lasts several seconds (the virtual clock makes it the same run).
STRATEGY = "bench.walkers:slow_distinguishable"
PAUSE = 0.05
#: The scenario every deployed test run uses unless told otherwise.
SCENARIO = ["--generate", "grid", "--obstacles", "16", "--strategy", STRATEGY]
SCENARIO += ["--backtrack", "1", "--seed", "4"]


def deploy_keys(
    out: Path, *, hosts: int, robots: int, endpoint: str, tls: bool = False
) -> dict[str, Any]:
    """Make a deployment in ``out``; return its plan."""
    args = ["deploy", "keys", "--hosts", str(hosts), "--robots", str(robots)]
    args += ["--endpoint", endpoint, "-o", str(out)] + (["--tls"] if tls else [])
    res = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    plan: dict[str, Any] = yaml.safe_load((out / "plan.yaml").read_text())
    return plan


def ids_arg(ids: Sequence[int]) -> str:
    """``[3, 4, 5]`` as ``3-5`` (the plans give each host one range)."""
    return f"{min(ids)}-{max(ids)}"


@dataclass
class DeployedRun:
    """The processes of one deployed run."""

    deploy: Path
    out: Path
    scenario: list[str] = field(default_factory=lambda: list(SCENARIO))
    strategy: str = STRATEGY
    prefix: dict[str, list[str]] = field(default_factory=dict)  # role -> command prefix
    agent_args: list[str] = field(
        default_factory=lambda: ["--wait-timeout", "60", "--param", f"pause={PAUSE}"]
    )
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)

    @property
    def plan(self) -> dict[str, Any]:
        return yaml.safe_load((self.deploy / "plan.yaml").read_text())  # type: ignore[no-any-return]

    def _start(self, name: str, args: list[str], role: str) -> subprocess.Popen[bytes]:
        log = (self.out.parent / f"{self.out.name}-{name}.log").open("wb")
        cmd = [*self.prefix.get(role, []), *CLI, *args]
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        log.close()  # the child has its own copy
        self.procs[name] = proc
        return proc

    def start_oracle(self, *extra: str) -> None:
        args = ["oracle", "--zenoh-config", str(self.deploy / "oracle.json5")]
        args += ["--plan", str(self.deploy / "plan.yaml"), *self.scenario]
        args += ["--out", str(self.out), "--no-picture", "--join-timeout", "60", *extra]
        self._start("oracle", args, "oracle")

    def start_oracle_as_client(self) -> None:
        """The oracle as a client of a router of the deployment's own (a stock zenohd)."""
        args = ["oracle", "--zenoh-config", str(self.deploy / "oracle-client.json5")]
        args += ["--plan", str(self.deploy / "plan.yaml"), *self.scenario]
        args += ["--out", str(self.out), "--no-picture", "--join-timeout", "60"]
        self._start("oracle", args, "oracle")

    def start_host(self, k: int, *, config: Path | None = None, ids: str | None = None) -> None:
        robots = self.plan["hosts"][k]["robots"]
        args = ["agents", "--zenoh-config", str(config or self.deploy / f"host-{k}.json5")]
        args += ["--ids", ids or ids_arg(robots), "--strategy", self.strategy]
        args += ["--backtrack", "1", *self.agent_args]
        self._start(f"host-{k}", args, f"host-{k}")

    def start(self) -> None:
        self.start_oracle()
        self.wait_listening()
        for k in sorted(self.plan["hosts"]):
            self.start_host(k)

    def wait_listening(self, timeout: float = 60) -> None:
        """Until the oracle (the router) listens on the plan's port.

        A host that finds no router exits at once with the same one line as one whose
        credentials are refused (Zenoh says only "unable to connect"): a host started a moment
        before the router once failed the multi-host test that way."""
        if shutil.which("ss") is None:  # iproute2 missing: start as before (the race stays)
            return
        port = int(str(self.plan["endpoint"]).rsplit(":", 1)[1])
        pre = self.prefix.get("oracle", [])
        ns = pre[3] if pre[:3] == ["ip", "netns", "exec"] else None
        cmd = ["ss", *(["-N", ns] if ns else []), "-ltnH"]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            assert self.procs["oracle"].poll() is None, self.log("oracle")
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=30).stdout
            if f":{port} " in out:
                return
            time.sleep(0.1)
        raise AssertionError(f"the oracle never listened on port {port}: {self.log('oracle')}")

    def wait(self, timeout: float = 240) -> dict[str, Any]:
        """Wait for the oracle and the hosts; return the metrics."""
        assert self.procs["oracle"].wait(timeout=timeout) == 0, self.log("oracle")
        deadline = time.monotonic() + 30
        for name, p in self.procs.items():
            if name.startswith("host-"):
                p.wait(timeout=max(1.0, deadline - time.monotonic()))
        return json.loads((self.out / "metrics.json").read_text())  # type: ignore[no-any-return]

    def log(self, name: str) -> str:
        path = self.out.parent / f"{self.out.name}-{name}.log"
        return path.read_text(errors="replace")[-3000:] if path.exists() else ""

    def kill(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()


#: Measures that legitimately differ between two runs of one scenario (wall time, the run id)
#: or that count the wire rather than the world.
NOT_COMPARED = ("wall_seconds", "run_id", "wire")


def comparable(metrics: dict[str, Any]) -> dict[str, Any]:
    """``metrics`` without :data:`NOT_COMPARED`."""
    return {k: v for k, v in metrics.items() if k not in NOT_COMPARED}
