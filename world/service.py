"""The world oracle as a service on a Zenoh network (``circumnav oracle``).

It listens for commands on every robot's command key, answers on each robot's reply key,
announces itself with a liveliness token, watches the robots' tokens (a robot whose process dies
is taken out of the virtual clock's barrier, so a crash never hangs a run), publishes progress,
records every message, and at the end writes ``metrics.json`` and ``final.png`` into the run
folder.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
import logging
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.envelope import Batcher, decode_envelope
from circumnav.protocol.errors import DecodeError
from circumnav.protocol.faults import STREAM_LINK_ORACLE, FaultyTransport, fault_rng
from circumnav.protocol.gc_tuning import freeze_long_lived
from circumnav.protocol.recorder_process import RecorderProcess
from circumnav.protocol.recording import DeferredRecorder
from circumnav.protocol.transport import Transport, TransportConfig, open_transport
from circumnav.world.clock import RealtimeClock
from circumnav.world.faults import FaultPlan
from circumnav.world.metrics import write_metrics
from circumnav.world.session import RunSettings, WorldSession

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ServiceOptions:
    """How the oracle process behaves, apart from the run's settings."""

    #: Wall seconds to wait for every robot to send its first command before starting without it.
    join_timeout: float = 60.0
    #: Wall seconds between progress publications.
    status_period: float = 0.25
    #: Draw final.png at the end.
    picture: bool = True
    #: Give up (and write what we have) after this many wall seconds; ``None``: never.
    wall_limit: float | None = None
    #: Wall seconds without progress after which the replies the barrier waits on are re-sent.
    nudge_after: float = 0.3
    #: Compute coverage in a worker process, off the oracle's critical path
    #: (:mod:`circumnav.world.coverage_worker`); ``None``: on maps of at least
    #: :data:`~circumnav.world.session.COVERAGE_WORKER_VERTICES` vertices.
    coverage_worker: bool | None = None
    #: Write the recording in a child process (:mod:`circumnav.protocol.recorder_process`);
    #: ``None``: for teams of at least :data:`RECORDER_PROCESS_ROBOTS` robots on machines with
    #: at least :data:`RECORDER_PROCESS_CORES` cores.
    recorder_process: bool | None = None


#: Teams at least this big get a recorder process when the caller leaves it open: below it the
#: writer costs the oracle little and a process start (about half a second) would cost more.
RECORDER_PROCESS_ROBOTS = 100
#: ... and machines with at least this many cores.
RECORDER_PROCESS_CORES = 4


async def serve(
    map_: Any,
    settings: RunSettings,
    transport_cfg: TransportConfig,
    out_dir: Path,
    options: ServiceOptions = ServiceOptions(),
    *,
    on_status: Callable[[m.Status], None] | None = None,
    transport: Transport | None = None,
    faults: FaultPlan | None = None,
) -> dict[str, Any]:
    """Run the oracle until every robot has finished or crashed; return the metrics.

    Cancelling it (Ctrl-C under :func:`asyncio.run`) or SIGTERM ends the run early: the metrics
    so far are written (``"interrupted": true``) and returned, the recording is closed.

    ``faults``: the radio faults and crashes are the world's (:mod:`circumnav.world.faults`);
    link faults are injected here on the replies, by wrapping the transport they leave on.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    loop = asyncio.get_running_loop()
    own_transport = transport is None
    tr = transport if transport is not None else open_transport(transport_cfg, loop)
    use_process = options.recorder_process
    if use_process is None:
        # A child only helps when it has a core of its own: on 2 cores it was measured to cost
        # the agents as much as it saved the oracle (docs/runtime.md).
        use_process = (
            settings.robots >= RECORDER_PROCESS_ROBOTS
            and (os.cpu_count() or 1) >= RECORDER_PROCESS_CORES
        )
    recorder: DeferredRecorder | RecorderProcess = (
        RecorderProcess if use_process else DeferredRecorder
    )(
        out_dir / "recording.mcap",
        metadata={
            "settings": json.dumps(settings.as_dict(), sort_keys=True),
            "map": getattr(map_, "name", "") or "",
            "schema_version": str(m.SCHEMA_VERSION),
            "faults": json.dumps(faults.as_dict() if faults is not None else None),
        },
        loop=loop,
    )
    run = settings.run_id
    keys.check_run_id(run)
    # Replies go back in envelopes to the agent process a robot's commands came from (learned
    # from the envelopes), or on the robot's own key if it sent its commands alone.
    routes: dict[int, str] = {}
    out: Transport = tr
    if faults is not None and faults.link_active:
        out = FaultyTransport(
            tr,
            fault_rng(faults.seed_for(settings.seed), STREAM_LINK_ORACLE),
            loss=faults.link_loss,
            duplicate=faults.link_duplicate,
            match=lambda k: k.endswith("/obs") or keys.is_host_inbox(run, k),
            on_fault=lambda f: oracle.on_link_fault(f),
        )
    batcher = Batcher(out.put, keys.oracle_inbox(run))

    def send(rid: int, payload: bytes) -> None:
        dest = routes.get(rid)
        if dest is None:
            out.put(keys.robot_obs(run, rid), payload)
        else:
            batcher.add(dest, keys.robot_obs(run, rid), payload)

    session = WorldSession(
        map_,
        settings,
        send=send,
        recorder=recorder,
        faults=faults,
        coverage_worker=options.coverage_worker,
    )
    oracle = session.oracle
    freeze_long_lived()
    wake = asyncio.Event()

    def on_cmd(key: str, payload: bytes) -> None:
        oracle.on_command(key, payload)
        if oracle.done or isinstance(session.clock, RealtimeClock):
            wake.set()

    def on_envelope(key: str, payload: bytes) -> None:
        try:
            reply_to, pairs = decode_envelope(payload)
        except DecodeError as exc:
            oracle.bad_payload(key, payload, str(exc))
            return
        if not keys.is_host_inbox(run, reply_to):
            oracle.bad_payload(key, payload, f"reply address {reply_to!r} is not a host inbox")
            return
        for inner_key, inner in pairs:
            rid = keys.robot_of_key(inner_key)
            if rid is not None and rid in session.core.robots and inner_key.endswith("/cmd"):
                routes[rid] = reply_to
            on_cmd(inner_key, inner)

    def on_alive(key: str, alive: bool) -> None:
        rid = keys.robot_of_key(key)
        if rid is None or rid not in session.core.robots:
            return
        if not alive:
            oracle.robot_lost(rid)
            wake.set()

    def on_fault_report(key: str, payload: bytes) -> None:
        oracle.on_fault_report(key, payload)
        wake.set()

    subs = [
        tr.subscribe(keys.all_fault_reports(run), on_fault_report),
        tr.subscribe(keys.all_robot_cmds(run), on_cmd),
        tr.subscribe(keys.oracle_inbox(run), on_envelope),
        tr.watch_liveliness(keys.all_robots_alive(run), on_alive, history=True),
    ]
    token = tr.declare_token(keys.oracle_alive(run))
    if isinstance(session.clock, RealtimeClock):
        session.clock.start()
    started = time.monotonic()
    last_status = 0.0
    status_key = keys.oracle_status(run)
    progress_mark = (-1, 0.0)
    nudge_after = options.nudge_after
    # SIGTERM (the launcher's "stop now") and Ctrl-C (asyncio cancels this task) both end the
    # run early but cleanly: the metrics so far are written, marked interrupted, and the
    # recording is closed properly.
    stop = asyncio.Event()

    def on_sigterm() -> None:
        stop.set()
        wake.set()

    with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
        loop.add_signal_handler(signal.SIGTERM, on_sigterm)
    interrupted = False
    try:
        while not oracle.done:
            if stop.is_set():
                interrupted = True
                log.warning("oracle: stopped (SIGTERM); writing what was measured so far")
                break
            delay = options.status_period
            if isinstance(session.clock, RealtimeClock):
                due = session.clock.wall_delay()
                if due is not None:
                    delay = min(delay, due)
            try:
                await asyncio.wait_for(wake.wait(), timeout=max(delay, 0.0005))
            except TimeoutError:
                pass
            except asyncio.CancelledError:
                interrupted = True
                log.warning("oracle: interrupted; writing what was measured so far")
                break
            wake.clear()
            if isinstance(session.clock, RealtimeClock):
                oracle.pump()
            now = time.monotonic()
            if now - started > options.join_timeout:
                for rid, robot in session.core.robots.items():
                    if not robot.joined and robot.live:
                        log.warning("oracle: robot %d never joined; starting without it", rid)
                        oracle.robot_lost(rid)
            if options.wall_limit is not None and now - started > options.wall_limit:
                log.error(
                    "oracle: wall-time limit of %.0f s reached; stopping the run",
                    options.wall_limit,
                )
                break
            # Progress is any message in either direction. Only a wire that has been silent for
            # a while suggests a lost reply; re-sending then (with back-off) unblocks the
            # barrier, while re-sending to robots that are merely busy would only add load.
            traffic = oracle.stats.received + oracle.stats.replies
            if traffic != progress_mark[0]:
                progress_mark = (traffic, now)
                nudge_after = options.nudge_after
            elif now - progress_mark[1] > nudge_after:
                oracle.resend_overdue()
                progress_mark = (traffic, now)
                nudge_after = min(nudge_after * 2, 5.0)
            if now - last_status >= options.status_period:
                last_status = now
                status = _status(session)
                payload = codec.encode(status)
                tr.put(status_key, payload)
                recorder.record("status", status_key, payload, status.time)
                recorder.flush()
                if on_status is not None:
                    on_status(status)
        final = _status(session, exact=True)
        final = dataclasses.replace(final, done=True)
        payload = codec.encode(final)
        tr.put(status_key, payload)
        recorder.record("status", status_key, payload, final.time)
        if on_status is not None:
            on_status(final)
        metrics = session.metrics(wall_seconds=time.monotonic() - started)
        metrics["run_id"] = run
        if interrupted:
            metrics["interrupted"] = True
            metrics["complete"] = False
        write_metrics(metrics, out_dir / "metrics.json")
        if options.picture:
            try:
                from circumnav.world.picture import draw_run

                draw_run(session, out_dir / "final.png", metrics=metrics)
            except Exception:  # a picture must never cost the run its metrics
                log.exception("oracle: could not draw final.png")
        return metrics
    finally:
        with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
            loop.remove_signal_handler(signal.SIGTERM)
        for s in subs:
            s.undeclare()
        token.undeclare()
        recorder.close()
        session.close()
        if own_transport:
            await tr.close()


def _status(session: WorldSession, exact: bool = False) -> m.Status:
    status = session.oracle.status()
    # During the run coverage gets a small time budget per report (it may lag a little);
    # the final report is exact.
    coverage = min(1.0, max(0.0, session.coverage_now(budget=None if exact else 0.01)))
    return dataclasses.replace(status, coverage=coverage)
