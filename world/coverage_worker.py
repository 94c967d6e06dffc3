"""Coverage computed beside the oracle, in a process of its own.

Coverage -- each visited vertex's visibility polygon cut out of the unseen region -- is the most
expensive geometry of a run (seconds on a 144-obstacle grid) and has no influence on anything a
robot observes. Inside the oracle's event loop it took half of the oracle's CPU, and the oracle
is the critical path of every virtual-clock batch. So the oracle process only notes each newly
visited vertex and hands it to a worker process, which keeps a
:class:`~circumnav.world.geometry.coverage.CoverageTracker` and reports its latest figure back.

* During the run :meth:`CoverageWorker.coverage` with a budget never blocks: it returns the
  worker's latest figure, a lower bound that lags a little behind (as the in-process budgeted
  tracker did).
* Without a budget it asks for the exact figure and waits for it: the metrics at the end of a
  run are as exact as before.
* If the worker cannot start or dies, the same tracker is built in the oracle's process from the
  visits noted so far, and the run goes on (a warning is logged): coverage is never lost.
* The worker runs at idle priority, which a busy machine may never serve. While the oracle waits
  for an exact figure it checks that the worker gets CPU time: one that got less than
  :data:`STARVED_SHARE` of a core over :data:`EXACT_PATIENCE` seconds is given up the same way,
  so that the final metrics (and a Ctrl-C) never wait on a starved process.

The worker is started with the ``spawn`` method: the oracle process runs Zenoh's threads, and
forking a process with threads is unsafe.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import signal
import time
from multiprocessing.connection import Connection
from typing import Any

import psutil

from circumnav.protocol.proc_name import set_process_name
from circumnav.world.geometry.coverage import CoverageTracker, everything_seen
from circumnav.world.geometry.layout import VertexLayout

log = logging.getLogger(__name__)

#: The worker's process name, as ``top`` and ``ps -o comm`` show it.
PROCESS_NAME = "cn-coverage"
#: Seconds of geometry the worker does between looks at its inbox (keeps it responsive).
SLICE = 0.05
#: How much lower the worker's scheduling priority is than the oracle's.
NICENESS = 10
#: Visits are handed over in batches of at least this many vertices, or at a coverage query.
HANDOFF = 32
#: Seconds of waiting for an exact figure after which the oracle checks the worker's CPU time.
EXACT_PATIENCE = 5.0
#: A worker that got less than this share of a core over EXACT_PATIENCE counts as starved.
STARVED_SHARE = 0.05


def _serve(conn: Connection, layout: VertexLayout, sensor_range: float | None) -> None:
    """The worker's loop: take visits, shrink the unseen region, report the figure."""
    # Ctrl-C reaches the whole process group; the oracle decides when the worker stops (it
    # still needs the final figure).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    set_process_name(PROCESS_NAME)
    _background()
    tracker = CoverageTracker(layout, sensor_range=sensor_range)
    last = -1.0
    while True:
        # Block only when there is no geometry left to do.
        if tracker.pending == 0 or conn.poll():
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                return  # the oracle is gone
            kind = msg[0]
            if kind == "visit":
                for v in msg[1]:
                    tracker.visit(int(v))
            elif kind == "exact":
                try:
                    conn.send(("exact", msg[1], tracker.coverage()))
                except (BrokenPipeError, OSError):
                    return
                last = -1.0
            elif kind == "stop":
                return
            continue
        value = tracker.coverage(budget=SLICE)
        if value != last:
            try:
                conn.send(("value", value))
            except (BrokenPipeError, OSError):
                return  # the oracle closed the pipe while this figure was under way
            last = value


def _cpu_seconds(pid: int) -> float:
    """CPU time a process has had so far (0 if it cannot be read)."""
    try:
        times = psutil.Process(pid).cpu_times()
    except psutil.Error:
        return 0.0
    return float(times.user + times.system)


def _background() -> None:
    """Make this process background work: the oracle and the robots come first.

    SCHED_IDLE (Linux) runs the worker only on otherwise idle CPU time, and any runnable thread
    of the run preempts it at once; a high niceness is the fallback elsewhere.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))  # type: ignore[attr-defined]
        return
    except (AttributeError, OSError):
        pass
    try:
        os.nice(NICENESS)
    except (AttributeError, OSError):
        pass


class CoverageWorker:
    """The oracle's handle on the coverage worker; same interface as ``CoverageTracker``
    where the oracle uses it (:meth:`visit`, :meth:`coverage`)."""

    def __init__(self, layout: VertexLayout, sensor_range: float | None = None):
        self.layout = layout
        self.sensor_range = sensor_range
        self._visited: set[int] = set()
        self._order: list[int] = []  # every visit, in order: what a fallback tracker replays
        self._sent = 0
        self._value = 0.0
        self._token = 0
        self._local: CoverageTracker | None = None
        self._conn: Connection | None = None
        self._proc: Any = None
        try:
            ctx = mp.get_context("spawn")
            parent, child = ctx.Pipe()
            proc = ctx.Process(
                target=_serve,
                args=(child, layout, sensor_range),
                name="circumnav-coverage",
                daemon=True,
            )
            proc.start()
            child.close()
            self._conn, self._proc = parent, proc
        except Exception as exc:  # no worker: compute here, slower but exact
            log.warning("coverage worker did not start (%s); computing coverage in-process", exc)
            self._fallback()

    @property
    def in_process(self) -> bool:
        """True once coverage is computed in this process (the worker failed)."""
        return self._local is not None

    def visit(self, vertex: int) -> None:
        """Note that a robot stood at ``vertex`` (O(1); handed over in batches)."""
        if vertex in self._visited:
            return
        self._visited.add(vertex)
        self._order.append(vertex)
        if self._local is not None:
            self._local.visit(vertex)
        elif len(self._order) - self._sent >= HANDOFF or self._everything_seen():
            # With every vertex visited the worker's tracker drops its pending geometry
            # (Theorem 2), so the last visits go at once: held back, they left the worker
            # computing thousands of visibility polygons nobody needs (16 of the 20 CPU
            # seconds of a 1,000-robot lattice run, on a core the robots need).
            self._hand_over()

    def _everything_seen(self) -> bool:
        return everything_seen(len(self._visited), self.layout.n_vertices, self.sensor_range)

    def coverage(self, budget: float | None = None) -> float:
        """The fraction of free area seen: with a ``budget`` the worker's latest figure (never
        waits); without one the exact figure (waits for the worker to finish)."""
        if self._local is not None:
            return self._local.coverage(budget)
        if self._everything_seen():
            # Theorem 2: no need to wait for the worker's geometry.
            self._value = 1.0
            return 1.0
        self._hand_over()
        if self._local is not None:  # the hand-over found the worker gone
            return self._local.coverage(budget)
        try:
            self._drain()
            if budget is not None:
                return self._value
            self._token += 1
            assert self._conn is not None
            self._conn.send(("exact", self._token))
            since, cpu = time.monotonic(), _cpu_seconds(self._proc.pid)
            while True:
                # Waiting in slices so that a dead or starved worker is noticed, not waited on.
                if self._conn.poll(0.5):
                    msg = self._conn.recv()
                    if msg[0] == "exact" and msg[1] == self._token:
                        self._value = float(msg[2])
                        return self._value
                    self._take(msg)
                elif not self._proc.is_alive():
                    raise EOFError("the coverage worker exited")
                elif time.monotonic() - since > EXACT_PATIENCE:
                    waited, got = time.monotonic() - since, _cpu_seconds(self._proc.pid) - cpu
                    if got < STARVED_SHARE * waited:
                        raise TimeoutError(f"the worker got {got:.2f} s of CPU in {waited:.0f} s")
                    since, cpu = time.monotonic(), got + cpu  # it is working: wait on
        except (EOFError, OSError, BrokenPipeError) as exc:
            log.warning("coverage worker lost (%s); computing coverage in-process", exc)
            self._fallback()
            assert self._local is not None
            return self._local.coverage(budget)

    def close(self) -> None:
        """Stop the worker (idempotent)."""
        conn, proc = self._conn, self._proc
        self._conn = self._proc = None
        if conn is not None:
            try:
                conn.send(("stop",))
            except (OSError, BrokenPipeError):
                pass
            conn.close()
        if proc is not None:
            proc.join(timeout=2.0)
            if proc.is_alive():
                proc.kill()
                # A killed process still has to be scheduled to exit, and one at idle priority
                # on a busy machine may wait seconds for that: wait, so none is left behind.
                proc.join(timeout=30.0)

    # ------------------------------------------------------------------ internals

    def _hand_over(self) -> None:
        if self._conn is None or self._sent == len(self._order):
            return
        try:
            self._conn.send(("visit", self._order[self._sent :]))
        except (OSError, BrokenPipeError) as exc:
            log.warning("coverage worker lost (%s); computing coverage in-process", exc)
            self._fallback()
            return
        self._sent = len(self._order)

    def _drain(self) -> None:
        assert self._conn is not None
        while self._conn.poll():
            self._take(self._conn.recv())

    def _take(self, msg: tuple[Any, ...]) -> None:
        if msg[0] == "value":
            self._value = max(self._value, float(msg[1]))

    def _fallback(self) -> None:
        started = time.perf_counter()
        if self._proc is not None:
            self._proc.kill()
        self._conn = self._proc = None
        local = CoverageTracker(self.layout, sensor_range=self.sensor_range)
        for v in self._order:
            local.visit(v)
        self._local = local
        log.debug("coverage fallback ready in %.2f s", time.perf_counter() - started)
