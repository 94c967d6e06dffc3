"""``circumnav run``: start the oracle and the agent processes, show progress, summarise.

The oracle and every agent process are separate OS processes talking over Zenoh on loopback (peer
mode, the oracle listening, the agents connecting, multicast scouting off). This module resolves
the run once into ``RUN/run.yaml`` (:mod:`.run_config`), starts ``circumnav oracle --config`` and
``circumnav agents --config --process K`` on it, watches the oracle's status key for the progress
bar and collects the results; the run itself is exactly what those commands do across hosts.

With ``secure`` it first makes a deployment in ``RUN/deploy/`` (:mod:`.credentials`): the oracle
is then the router with access control, every agent process a client with its own credentials,
and the launcher itself the operator (the only party that may read the status key).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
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

from circumnav.deploy.faults import parse_fault_plan
from circumnav.deploy.run_config import RunConfig, resolve_run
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


#: Wall seconds an interrupted oracle gets to write its metrics and close its recording.
STOP_GRACE = 30.0


async def _wait_port(
    port: int,
    proc: asyncio.subprocess.Process,
    timeout: float,
    run_deadline: float | None = None,
    run_timeout: float | None = None,
) -> None:
    """Wait until the oracle listens on ``port`` (or exits). ``run_deadline``: the whole run's
    end, which may come first; then the run did not finish in its ``run_timeout``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if run_deadline is not None and time.monotonic() >= run_deadline:
            proc.kill()
            await proc.wait()
            raise UserError(f"the run did not finish within {run_timeout:g} s (still starting)")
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
    key = keys.operator_faults(run_id)
    transport.put(key, payload)
    await asyncio.sleep(0.05)  # let the report leave before the robots' tokens go
    with contextlib.suppress(ProcessLookupError):
        proc.send_signal(signal.SIGKILL)
    for _ in range(3):  # the oracle ignores repeats; they only guard against a lost report
        await asyncio.sleep(0.2)
        transport.put(key, payload)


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
    view: Any = None,
    secure: bool = False,
    tls: bool = False,
) -> Launch:
    """Resolve ``scenario`` on ``map_path`` into ``out_dir/run.yaml`` and run it
    (:func:`launch_config`); on a fresh loopback port, with a fresh run id. ``view``: a
    :class:`~circumnav.deploy.view_live.LiveView` to serve while the run goes. ``secure``: with
    a deployment of its own (``out_dir/deploy``), ``tls``: over mutual TLS."""
    port = free_port()
    proto = "tls" if tls else "tcp"
    config = resolve_run(
        scenario,
        map_path,
        run_id=f"run{port}{os.getpid() % 1000}",
        endpoint=f"{proto}/127.0.0.1:{port}",
        out=out_dir,
    )
    if secure or tls:
        config = secure_config(config, out_dir / "deploy", tls=tls)
    return await launch_config(
        config, out_dir, on_status=on_status, env=env, timeout=timeout, picture=picture, view=view
    )


def secure_config(config: RunConfig, folder: Path, *, tls: bool) -> RunConfig:
    """``config`` with a deployment of its own in ``folder``: one host per agent process."""
    from circumnav.deploy.credentials import make_deployment
    from circumnav.deploy.plan import split_plan

    plan = split_plan(config.run_id, config.transport.endpoint, list(config.agents.processes), tls)
    make_deployment(folder, plan, force=True)
    transport = dataclasses.replace(config.transport, deploy=str(folder.resolve()))
    return dataclasses.replace(config, transport=transport)


class _Processes:
    """The oracle and agent processes of one run, with their log files."""

    def __init__(self, logs: Path, env: dict[str, str]):
        self.logs = logs
        self.env = env
        self.oracle: asyncio.subprocess.Process | None = None
        self.agents: list[asyncio.subprocess.Process] = []
        self._files: list[Any] = []

    async def start(self, name: str, *args: str) -> asyncio.subprocess.Process:
        """Start ``circumnav ARGS``, its output going to ``logs/NAME.log``."""
        f = open(self.logs / f"{name}.log", "wb")  # noqa: SIM115 -- closed by close()
        self._files.append(f)
        return await asyncio.create_subprocess_exec(
            *_cli(), *args, stdout=f, stderr=asyncio.subprocess.STDOUT, env=self.env
        )

    async def close(self) -> None:
        """Kill whatever still runs; close the logs."""
        for p in [*([self.oracle] if self.oracle else []), *self.agents]:
            if p.returncode is None:
                p.kill()
                with contextlib.suppress(Exception):
                    await p.wait()
        for f in self._files:
            f.close()

    def oracle_tail(self) -> str:
        """The last line the oracle logged."""
        text = (self.logs / "oracle.log").read_text(errors="replace").strip().splitlines()
        return text[-1] if text else "?"


async def launch_config(
    config: RunConfig,
    out_dir: Path,
    *,
    on_status: Callable[[m.Status], None] | None = None,
    env: dict[str, str] | None = None,
    timeout: float | None = None,
    picture: bool = True,
    view: Any = None,
) -> Launch:
    """Write ``out_dir/run.yaml``, start the oracle and one agent process per range of
    ``config.agents.processes`` on it; await the end. ``picture=False``: no final.png (sweeps:
    drawing hundreds of them costs minutes). ``view``: a
    :class:`~circumnav.deploy.view_live.LiveView`, started before the oracle (a port in use
    stops the run before it starts). ``timeout``: wall seconds for the whole run, start-up
    included (a sweep's per-run limit means the run, not the part after the oracle listens)."""
    # The deadline starts here: counted from when the oracle listens, a fast run could beat a
    # limit its start-up alone exceeds, and a slow start-up was not limited at all.
    deadline = None if timeout is None else time.monotonic() + timeout
    out_dir.mkdir(parents=True, exist_ok=True)
    logs = out_dir / "logs"
    logs.mkdir(exist_ok=True)
    path = str(config.write(out_dir))
    penv = dict(os.environ if env is None else env)
    penv.setdefault("PYTHONUNBUFFERED", "1")
    procs = _Processes(logs, penv)
    plan = parse_fault_plan(config.faults) if config.faults is not None else None
    watchers: list[Any] = []
    if view is not None:
        await view.start()
    try:
        flags: tuple[str, ...] = ("--no-picture",) if not picture else ()
        if view is not None:
            flags += ("--view-rate", repr(view.rate))
        procs.oracle = await procs.start("oracle", "oracle", "--config", path, *flags)
        # The agent processes start at once, not when the oracle listens: their imports and
        # sessions overlap the oracle's start-up (half a second of a 576-robot run), and they
        # wait for the oracle themselves (peers retry the endpoint; clients open_waiting).
        for k in range(len(config.agents.processes)):
            procs.agents.append(
                await procs.start(f"agents-{k}", "agents", "--config", path, "--process", str(k))
            )
        port = int(config.transport.endpoint.rsplit(":", 1)[1])
        await _wait_port(port, procs.oracle, 30.0, deadline, timeout)
        if procs.oracle.returncode is not None:
            raise UserError(
                f"the oracle exited at start (status {procs.oracle.returncode}); "
                f"see {logs / 'oracle.log'}"
            )
        watchers = await _watch(config, procs, plan, on_status, view)
        rcs = await _await_end(procs, out_dir, deadline, timeout)
    finally:
        if view is not None:
            await view.stop()
        for w in watchers:
            await w.close()
        await procs.close()
    oracle_rc = procs.oracle.returncode if procs.oracle is not None else None
    if oracle_rc != 0 or not (out_dir / "metrics.json").exists():
        raise UserError(f"the oracle failed (status {oracle_rc}): {procs.oracle_tail()}")
    metrics = json.loads((out_dir / "metrics.json").read_text())
    return Launch(metrics, out_dir, oracle_rc or 0, rcs)


async def _await_end(
    procs: _Processes, out_dir: Path, deadline: float | None, timeout: float | None
) -> list[int]:
    """Wait for the oracle to end by ``deadline`` (Ctrl-C: stop it gracefully), then for the
    agents."""
    oracle = procs.oracle
    assert oracle is not None
    left = None if deadline is None else max(0.0, deadline - time.monotonic())
    try:
        await asyncio.wait_for(oracle.wait(), left)
    except TimeoutError:
        oracle.kill()
        await oracle.wait()
        raise UserError(f"the run did not finish within {timeout:g} s; see {procs.logs}") from None
    except asyncio.CancelledError:
        # Ctrl-C: let the oracle write what was measured so far and close the recording
        # (SIGTERM is its "stop now"; a Ctrl-C on the terminal reached it already), then
        # let the agents notice it is gone. A second Ctrl-C kills everything at once.
        await _stop_gracefully(oracle, procs.agents)
        raise Interrupted(
            f"what was measured so far is in {out_dir / 'metrics.json'}"
            if (out_dir / "metrics.json").exists()
            else f"the oracle wrote no metrics; see {procs.logs}"
        ) from None
    # Agents end by themselves once their robots have finished; give stragglers a moment.
    rcs = []
    for p in procs.agents:
        try:
            rcs.append(await asyncio.wait_for(p.wait(), 15.0))
        except TimeoutError:
            p.kill()
            rcs.append(await p.wait())
    return rcs


class _Watcher:
    """The launcher's own Zenoh session: the status key for the progress bar, the kills of the
    fault plan and the live view's frames."""

    def __init__(self, transport: Any):
        self.transport = transport
        self.tasks: list[asyncio.Task[None]] = []
        self.subs: list[Any] = []

    async def close(self) -> None:
        for task in self.tasks:
            task.cancel()
        for s in self.subs:
            s.undeclare()
        await self.transport.close()


async def _watch(
    config: RunConfig,
    procs: _Processes,
    plan: Any,
    on_status: Callable[[m.Status], None] | None,
    view: Any = None,
) -> list[_Watcher]:
    kills = plan.kill if plan is not None else ()
    if on_status is None and not kills and view is None:
        return []
    endpoint = config.transport.endpoint
    if config.transport.deploy is not None:  # the launcher is the deployment's operator
        from circumnav.deploy.credentials import OPERATOR

        operator = Path(config.transport.deploy) / f"{OPERATOR}.json5"
        cfg = TransportConfig(mode=None, config_file=str(operator))
    else:
        cfg = TransportConfig(connect=(endpoint,))
    w = _Watcher(open_transport(cfg, asyncio.get_running_loop()))
    for k, after in kills:
        ids = config.agents.processes[k]
        w.tasks.append(
            asyncio.create_task(
                _kill_later(procs.agents[k], k, ids, after, w.transport, config.run_id)
            )
        )
    if on_status is not None:

        def on_status_payload(_key: str, payload: bytes) -> None:
            try:
                on_status(codec.decode(payload, m.Status))
            except Exception:
                pass  # a progress bar must never break a run

        w.subs.append(w.transport.subscribe(keys.operator_status(config.run_id), on_status_payload))
    if view is not None:
        view.attach(w.transport, config.run_id)
    return [w]
