"""The oracle as a process on a Zenoh network (``circumnav oracle``): a small runtime and its
plug-ins.

:func:`serve` opens the transport and the recording, builds the run's
:class:`~circumnav.world.session.WorldSession`, feeds it every command that arrives, and turns a
loop that lets each plug-in (:mod:`.plugin`) do its part -- status, joins and losses, nudges,
fault reports -- until every robot has finished or crashed. Then it writes the results.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from circumnav.protocol import keys
from circumnav.protocol import messages as m
from circumnav.protocol.gc_tuning import freeze_long_lived
from circumnav.protocol.transport import Transport, TransportConfig, open_transport
from circumnav.world.fault_log import FaultLog
from circumnav.world.faults import FaultPlan
from circumnav.world.hosts import HostTable
from circumnav.world.picture_worker import PictureWorker
from circumnav.world.service.joins import Joins
from circumnav.world.service.link_faults import FaultReports, faulty_replies
from circumnav.world.service.nudge import Nudger
from circumnav.world.service.options import PICTURE_WORKER_CORES, ServiceOptions
from circumnav.world.service.plugin import Plugin, RunContext
from circumnav.world.service.recording import open_recorder
from circumnav.world.service.results import write_results
from circumnav.world.service.routes import HostRoutes
from circumnav.world.service.status import StatusPublisher
from circumnav.world.service.watchdog import Watchdog
from circumnav.world.session import RunSettings, WorldSession

log = logging.getLogger(__name__)


async def serve(
    map_: Any,
    settings: RunSettings,
    transport_cfg: TransportConfig,
    out_dir: Path,
    options: ServiceOptions | None = None,
    *,
    on_status: Callable[[m.Status], None] | None = None,
    transport: Transport | None = None,
    faults: FaultPlan | None = None,
    plan: Mapping[int, Iterable[int]] | None = None,
) -> dict[str, Any]:
    """Run the oracle until every robot has finished or crashed; return the metrics.

    Cancelling it (Ctrl-C under :func:`asyncio.run`) or SIGTERM ends the run early: the metrics
    so far are written (``"interrupted": true``) and returned, the recording is closed.

    ``faults``: the radio faults and crashes are the world's (:mod:`circumnav.world.faults`);
    link faults are injected here on the replies, by wrapping the transport they leave on.
    ``plan``: which host owns which robots (``{host: robot ids}``); without one a robot belongs
    to the first host that joins it (:mod:`circumnav.world.hosts`).
    """
    options = options if options is not None else ServiceOptions()
    run = keys.check_run_id(settings.run_id)
    out_dir.mkdir(parents=True, exist_ok=True)
    loop = asyncio.get_running_loop()
    tr = transport if transport is not None else open_transport(transport_cfg, loop)
    recorder = open_recorder(out_dir, map_, settings, faults, options, loop)
    pictures = _picture_worker(options)
    session: WorldSession | None = None
    plugins: list[Plugin] = []
    ctx: RunContext | None = None
    token = None
    try:
        out = tr
        if faults is not None:
            out = faulty_replies(tr, faults, settings.seed, run, lambda: _fault_log(session))
        hosts = HostTable(plan)
        routes = HostRoutes(out, run, hosts)
        session = WorldSession(
            map_,
            settings,
            send=routes.send,
            recorder=recorder,
            faults=faults,
            coverage_worker=options.coverage_worker,
            hosts=hosts,
            send_host=routes.send_host,
        )
        ctx = RunContext(session, tr, run, out_dir, options, asyncio.Event(), time.monotonic())
        status = StatusPublisher(ctx, recorder, on_status)
        plugins = _plugins(ctx, routes, status)
        freeze_long_lived()
        token = tr.declare_token(keys.oracle_alive(run))
        session.clock.on_deadline = ctx.wake.set
        session.clock.start()
        interrupted = await _loop(ctx, plugins)
        status.final()
        return write_results(
            session,
            out_dir,
            wall_seconds=time.monotonic() - ctx.started,
            interrupted=interrupted,
            picture=options.picture,
            picture_worker=pictures,
        )
    finally:
        for p in plugins:
            with contextlib.suppress(Exception):
                p.close()
        for s in ctx.subscriptions if ctx is not None else ():
            s.undeclare()
        if token is not None:
            token.undeclare()
        recorder.close()
        if session is not None:
            session.close()
        if transport is None:
            await tr.close()
        if pictures is not None:
            # Drawn while the above closed; an error here must not hide the run's own.
            with contextlib.suppress(Exception):
                pictures.finish()
        with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
            loop.remove_signal_handler(signal.SIGTERM)


def _already_ending() -> None:
    log.info("oracle: SIGTERM while writing the results; finishing them first")


def _picture_worker(options: ServiceOptions) -> PictureWorker | None:
    """The picture worker, if final.png is wanted and the options (or the cores) allow it."""
    use = options.picture_worker
    if use is None:
        use = (os.cpu_count() or 1) >= PICTURE_WORKER_CORES
    return PictureWorker() if options.picture and use else None


def _fault_log(session: WorldSession | None) -> FaultLog | None:
    return session.fault_log if session is not None else None


def _plugins(ctx: RunContext, routes: HostRoutes, status: StatusPublisher) -> list[Plugin]:
    """The run's plug-ins, and the subscription that feeds the session its commands."""
    session = ctx.session
    oracle = session.oracle

    def on_envelope(key: str, payload: bytes) -> None:
        routes.on_envelope(key, payload, oracle)
        if oracle.done:
            ctx.wake.set()

    ctx.subscribe(keys.all_host_cmds(ctx.run_id), on_envelope)
    plugins: list[Plugin] = [Joins(ctx, routes.hosts), Nudger(ctx), status, Watchdog(ctx)]
    if session.fault_log is not None:
        plugins.append(FaultReports(ctx, session.fault_log))
    if ctx.options.view_rate is not None:
        from circumnav.world.service.view import view_plugin

        plugins.append(view_plugin(ctx))
    return plugins


async def _loop(ctx: RunContext, plugins: list[Plugin]) -> bool:
    """Turn until the run is over; True if it was stopped early (SIGTERM or cancelled)."""
    oracle = ctx.session.oracle
    clock = ctx.session.clock
    options = ctx.options
    loop = asyncio.get_running_loop()
    # SIGTERM (the launcher's "stop now") and Ctrl-C (asyncio cancels this task) both end the
    # run early but cleanly: the metrics so far are written, marked interrupted.
    stop = asyncio.Event()

    def on_sigterm() -> None:
        stop.set()
        ctx.wake.set()

    with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
        loop.add_signal_handler(signal.SIGTERM, on_sigterm)
    try:
        while not oracle.done:
            if stop.is_set():
                log.warning("oracle: stopped (SIGTERM); writing what was measured so far")
                return True
            delay = options.status_period
            due = clock.wall_delay()
            if due is not None:
                delay = min(delay, due)
            try:
                await asyncio.wait_for(ctx.wake.wait(), timeout=max(delay, 0.0005))
            except TimeoutError:
                pass
            except asyncio.CancelledError:
                log.warning("oracle: interrupted; writing what was measured so far")
                return True
            ctx.wake.clear()
            oracle.pump()  # the wall clock may have reached events (the virtual clock: no-op)
            now = time.monotonic()
            if options.wall_limit is not None and now - ctx.started > options.wall_limit:
                log.error("oracle: wall-time limit of %.0f s reached; stopping", options.wall_limit)
                why = f"the wall-time limit of {options.wall_limit:.0f} s was reached"
                oracle.ended = {"how": "wall_limit", "why": why}
                return False
            for p in plugins:
                p.tick(now)
        return False
    finally:
        # The run is over, the results are being written: a SIGTERM now (the launcher's, a
        # moment after a Ctrl-C that reached the whole process group) must not kill the
        # process before its metrics are on disk. serve() removes this at its very end.
        with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
            loop.add_signal_handler(signal.SIGTERM, _already_ending)
