"""``circumnav run``: start the oracle and the agent processes, show progress, summarise.

The oracle and every agent process are separate OS processes talking over Zenoh on loopback (peer
mode, the oracle listening, the agents connecting, multicast scouting off). This module only
starts them, watches the oracle's status key for the progress bar and collects the results; the
run itself is exactly what ``circumnav oracle`` and ``circumnav agents`` do across hosts.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import os
import signal
import socket
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgpack
import yaml

from circumnav.deploy.faults import parse_fault_plan
from circumnav.deploy.scenario import Scenario
from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.errors import Interrupted, UserError
from circumnav.protocol.transport import TransportConfig, open_transport


def free_port() -> int:
    """A TCP port on loopback that nobody listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


#: Robots per agent process when the scenario does not say.
ROBOTS_PER_PROCESS = 50
#: Wall seconds an interrupted oracle gets to write its metrics and close its recording.
STOP_GRACE = 30.0


def auto_robots_per_process(robots: int, cores: int | None = None) -> int:
    """The default split: 50 robots per agent process, but no more processes than cores + 1.

    Every agent process costs a Python start-up (1-2 s of CPU) and its share of the machine;
    one more process than cores keeps the cores busy while one waits on the network. Measured
    on 2 cores (``bench/bench_runtime.py``): 576 robots run fastest in 3 processes of 192.
    """
    cores = cores if cores is not None else (os.cpu_count() or 1)
    processes = max(1, min(math.ceil(robots / ROBOTS_PER_PROCESS), cores + 1))
    return math.ceil(robots / processes)


def agent_ranges(robots: int, per_process: int | None) -> list[tuple[int, int]]:
    """The robot ids of each agent process (``per_process=None``: the default split)."""
    return id_ranges(robots, per_process or auto_robots_per_process(robots))


def id_ranges(n: int, per_process: int) -> list[tuple[int, int]]:
    """Split robot ids ``0..n-1`` into inclusive ranges of at most ``per_process`` ids."""
    return [(a, min(n, a + per_process) - 1) for a in range(0, n, per_process)]


def parse_ids(text: str) -> list[int]:
    """Parse ``"0-9,12,20-21"`` into a sorted list of robot ids."""
    ids: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if lo > hi:
                    raise ValueError
                ids.update(range(lo, hi + 1))
            else:
                ids.add(int(part))
        except ValueError:
            raise UserError(f"--ids: {part!r} is not an id or a range like 0-9") from None
    if not ids or min(ids) < 0:
        raise UserError("--ids: give at least one non-negative robot id, e.g. 0-9")
    return sorted(ids)


async def _wait_port(port: int, proc: asyncio.subprocess.Process, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.returncode is not None:
            return
        try:
            _, writer = await asyncio.open_connection("127.0.0.1", port)
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()
            return
        except OSError:
            await asyncio.sleep(0.05)
    raise UserError(f"the oracle did not start listening on port {port} within {timeout:.0f} s")


async def _kill_later(
    proc: asyncio.subprocess.Process,
    index: int,
    ids: tuple[int, int],
    after: float,
    transport: Any,
    run_id: str,
) -> None:
    """SIGKILL agent process ``index`` ``after`` wall seconds from now (a fault of the plan).

    The oracle is told first, so that it records the fault and takes the robots out at once,
    even if they had not joined yet (liveliness would only notice robots that had).
    """
    from circumnav.agents.host import wait_for_oracle

    started = time.monotonic()
    # Seeing the oracle's token means our session knows its subscriptions too.
    with contextlib.suppress(TimeoutError):
        await wait_for_oracle(transport, run_id, max(after, 5.0))
    await asyncio.sleep(max(0.0, after - (time.monotonic() - started)))
    if proc.returncode is not None:
        return
    report = {"fault": "kill", "process": index, "robots": list(range(ids[0], ids[1] + 1))}
    payload = msgpack.packb(report, use_bin_type=True)
    key = keys.fault_report(run_id, "launcher")
    transport.put(key, payload)
    await asyncio.sleep(0.05)  # let the report leave before the robots' tokens go
    with contextlib.suppress(ProcessLookupError):
        proc.send_signal(signal.SIGKILL)
    for _ in range(3):  # the oracle ignores repeats; they only guard against a lost report
        await asyncio.sleep(0.2)
        transport.put(key, payload)


def check_faults(scenario: Scenario) -> Any:
    """The scenario's fault plan, checked against the run (``None`` without faults).

    Called before anything is written, so a bad plan costs the user no half-made run folder.
    """
    plan = parse_fault_plan(scenario.faults) if scenario.faults is not None else None
    processes = len(agent_ranges(scenario.robots, scenario.robots_per_process))
    for k, _after in plan.kill if plan is not None else ():
        if k >= processes:
            raise UserError(
                f"kill_process: there is no agent process {k} (this run has {processes}, "
                f"numbered from 0)"
            )
    return plan


@dataclass
class Launch:
    """What a launched run produced."""

    metrics: dict[str, Any]
    out_dir: Path
    oracle_rc: int
    agent_rcs: list[int]


def _cli() -> list[str]:
    return [sys.executable, "-m", "circumnav.deploy.cli"]


async def _stop_gracefully(
    oracle: asyncio.subprocess.Process, agents: list[asyncio.subprocess.Process]
) -> None:
    """SIGTERM the oracle and wait for it (and then the agents) to end by themselves."""
    if oracle.returncode is None:
        with contextlib.suppress(ProcessLookupError):
            oracle.send_signal(signal.SIGTERM)
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(oracle.wait(), STOP_GRACE)
    for p in agents:
        if p.returncode is None:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(p.wait(), 5.0)


async def launch(
    scenario: Scenario,
    map_path: Path,
    out_dir: Path,
    *,
    on_status: Callable[[m.Status], None] | None = None,
    env: dict[str, str] | None = None,
    timeout: float | None = None,
    picture: bool = True,
) -> Launch:
    """Start the oracle and the agent processes (:func:`agent_ranges`); await the end.

    ``picture=False``: no final.png (sweeps: drawing hundreds of them costs minutes)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    logs = out_dir / "logs"
    logs.mkdir(exist_ok=True)
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    run_id = f"run{port}{os.getpid() % 1000}"
    plan = check_faults(scenario)
    ranges = agent_ranges(scenario.robots, scenario.robots_per_process)
    resolved = out_dir / "scenario.yaml"
    spec = scenario.as_dict()
    spec["map"] = str(map_path.resolve())
    resolved.write_text(yaml.safe_dump(spec, sort_keys=True))
    penv = dict(os.environ if env is None else env)
    penv.setdefault("PYTHONUNBUFFERED", "1")

    oracle_log = open(logs / "oracle.log", "wb")  # noqa: SIM115 -- closed below
    oracle = await asyncio.create_subprocess_exec(
        *_cli(),
        "oracle",
        str(resolved),
        "--listen",
        endpoint,
        "--run-id",
        run_id,
        "--out",
        str(out_dir),
        *(() if picture else ("--no-picture",)),
        stdout=oracle_log,
        stderr=asyncio.subprocess.STDOUT,
        env=penv,
    )
    agents: list[asyncio.subprocess.Process] = []
    agent_logs = []
    status_sub = None
    transport = None
    killers: list[asyncio.Task[None]] = []
    try:
        await _wait_port(port, oracle, 30.0)
        if oracle.returncode is not None:
            raise UserError(
                f"the oracle exited at start (status {oracle.returncode}); "
                f"see {logs / 'oracle.log'}"
            )
        for k, (a, b) in enumerate(ranges):
            f = open(logs / f"agents-{k}.log", "wb")  # noqa: SIM115 -- closed below
            agent_logs.append(f)
            args = [
                *_cli(),
                "agents",
                "--ids",
                f"{a}-{b}",
                "--connect",
                endpoint,
                "--run-id",
                run_id,
                "--strategy",
                scenario.strategy,
                "--backtrack",
                str(scenario.backtrack),
            ]
            if scenario.wait_timeout is not None:
                args += ["--wait-timeout", str(scenario.wait_timeout)]
            if plan is not None and plan.link_active:
                args += [
                    "--link-loss",
                    repr(plan.link_loss),
                    "--link-duplicate",
                    repr(plan.link_duplicate),
                    "--fault-seed",
                    str(plan.seed_for(scenario.seed)),
                    "--retransmit",
                    repr(plan.retransmit if plan.retransmit is not None else 0.25),
                ]
            agents.append(
                await asyncio.create_subprocess_exec(
                    *args, stdout=f, stderr=asyncio.subprocess.STDOUT, env=penv
                )
            )
        if on_status is not None or (plan is not None and plan.kill):
            transport = open_transport(
                TransportConfig(connect=(endpoint,)), asyncio.get_running_loop()
            )
        if plan is not None and transport is not None:
            for k, after in plan.kill:
                killers.append(
                    asyncio.create_task(
                        _kill_later(agents[k], k, ranges[k], after, transport, run_id)
                    )
                )
        if on_status is not None and transport is not None:

            def on_status_payload(_key: str, payload: bytes) -> None:
                try:
                    on_status(codec.decode(payload, m.Status))
                except Exception:
                    pass  # a progress bar must never break a run

            status_sub = transport.subscribe(keys.oracle_status(run_id), on_status_payload)
        try:
            await asyncio.wait_for(oracle.wait(), timeout)
        except TimeoutError:
            oracle.kill()
            await oracle.wait()
            raise UserError(f"the run did not finish within {timeout:.0f} s; see {logs}") from None
        except asyncio.CancelledError:
            # Ctrl-C: let the oracle write what was measured so far and close the recording
            # (SIGTERM is its "stop now"; a Ctrl-C on the terminal reached it already), then
            # let the agents notice it is gone. A second Ctrl-C kills everything at once.
            await _stop_gracefully(oracle, agents)
            raise Interrupted(
                f"what was measured so far is in {out_dir / 'metrics.json'}"
                if (out_dir / "metrics.json").exists()
                else f"the oracle wrote no metrics; see {logs}"
            ) from None
        # Agents end by themselves once their robots have finished; give stragglers a moment.
        rcs = []
        for p in agents:
            try:
                rcs.append(await asyncio.wait_for(p.wait(), 15.0))
            except TimeoutError:
                p.kill()
                rcs.append(await p.wait())
    finally:
        for task in killers:
            task.cancel()
        if status_sub is not None:
            status_sub.undeclare()
        if transport is not None:
            await transport.close()
        for p in [oracle, *agents]:
            if p.returncode is None:
                p.kill()
                with contextlib.suppress(Exception):
                    await p.wait()
        oracle_log.close()
        for f in agent_logs:
            f.close()
    if oracle.returncode != 0 or not (out_dir / "metrics.json").exists():
        tail = (logs / "oracle.log").read_text(errors="replace").strip().splitlines()[-1:] or ["?"]
        raise UserError(f"the oracle failed (status {oracle.returncode}): {tail[0]}")
    metrics = json.loads((out_dir / "metrics.json").read_text())
    return Launch(metrics, out_dir, oracle.returncode or 0, rcs)
