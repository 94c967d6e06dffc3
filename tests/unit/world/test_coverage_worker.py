"""The coverage worker gives the in-process tracker's figures and survives its own death."""

from __future__ import annotations

import contextlib
import os
import random
import signal
import time

import pytest

from circumnav.world import coverage_worker
from circumnav.world.coverage_worker import CoverageWorker
from circumnav.world.geometry.coverage import CoverageTracker
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps.generators import generate


@pytest.fixture(scope="module")
def env():  # type: ignore[no-untyped-def]
    return build_environment(generate("grid", obstacles=16, seed=0))


def _order(n: int, seed: int) -> list[int]:
    vs = list(range(n))
    random.Random(seed).shuffle(vs)
    return vs


def test_exact_coverage_matches_the_in_process_tracker(  # type: ignore[no-untyped-def]
    env, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The worker runs at idle priority, which a loaded machine (a shared CI runner) serves only
    # a few per cent of a core: the oracle would rightly give it up and compute in-process
    # (test_a_starved_worker_is_given_up), but this test is about the worker's own figure, so it
    # waits for it however slow it is (pytest-timeout bounds the wait).
    monkeypatch.setattr(coverage_worker, "STARVED_SHARE", 0.0)
    order = _order(env.n_vertices, 1)[: env.n_vertices // 3]
    worker = CoverageWorker(env.layout)
    local = CoverageTracker(env)
    try:
        for v in order:
            worker.visit(v)
            local.visit(v)
        exact = worker.coverage()
        assert not worker.in_process
        assert 0.0 < exact < 1.0
        assert exact == pytest.approx(local.coverage(), abs=1e-9)
        for v in range(env.n_vertices):
            worker.visit(v)
        assert worker.coverage() == pytest.approx(1.0, abs=1e-6)
    finally:
        worker.close()


def test_budgeted_figures_never_wait_and_are_lower_bounds(env) -> None:  # type: ignore[no-untyped-def]
    worker = CoverageWorker(env.layout)
    try:
        values = []
        order = _order(env.n_vertices, 2)[:-1]  # one short: no Theorem 2 short cut
        for v in order[: len(order) // 2]:
            worker.visit(v)
            values.append(worker.coverage(budget=0.0))
        # With the worker frozen, a budgeted figure must still come back (a call that waited
        # for the worker's geometry would never return).
        os.kill(worker._proc.pid, signal.SIGSTOP)
        try:
            for v in order[len(order) // 2 :]:
                worker.visit(v)
            frozen = worker.coverage(budget=0.0)
        finally:
            os.kill(worker._proc.pid, signal.SIGCONT)
        values.append(frozen)
        exact = worker.coverage()
        assert values == sorted(values)
        assert all(0.0 <= x <= exact + 1e-12 for x in values)
        # Once the worker has caught up, the budgeted figure is the exact one.
        deadline = time.monotonic() + 10
        while worker.coverage(budget=0.0) < exact and time.monotonic() < deadline:
            time.sleep(0.02)
        assert worker.coverage(budget=0.0) == pytest.approx(exact)
    finally:
        worker.close()


def test_a_killed_worker_falls_back_without_losing_visits(env) -> None:  # type: ignore[no-untyped-def]
    order = _order(env.n_vertices, 3)[:20]
    worker = CoverageWorker(env.layout)
    local = CoverageTracker(env)
    try:
        for v in order[:10]:
            worker.visit(v)
            local.visit(v)
        worker.coverage(budget=0.0)
        worker._proc.kill()  # the worker dies mid-run
        worker._proc.join()
        for v in order[10:]:
            worker.visit(v)
            local.visit(v)
        assert worker.coverage() == pytest.approx(local.coverage(), abs=1e-9)
        assert worker.in_process
    finally:
        worker.close()


def test_close_stops_the_process_and_is_idempotent(env) -> None:  # type: ignore[no-untyped-def]
    worker = CoverageWorker(env.layout)
    proc = worker._proc
    assert proc.is_alive()
    worker.close()
    worker.close()
    assert not proc.is_alive()


@pytest.mark.timeout(60)
def test_a_starved_worker_is_given_up(env, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    """At idle priority a busy machine may give the worker no CPU at all: the exact figure then
    comes from the oracle's own process instead of never."""
    monkeypatch.setattr(coverage_worker, "EXACT_PATIENCE", 0.5)
    order = _order(env.n_vertices, 4)[:25]
    worker = CoverageWorker(env.layout)
    local = CoverageTracker(env)
    pid = worker._proc.pid
    try:
        for v in order:
            worker.visit(v)
            local.visit(v)
        os.kill(pid, signal.SIGSTOP)  # as starved as a process can be
        assert worker.coverage() == pytest.approx(local.coverage(), abs=1e-9)
        assert worker.in_process
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGCONT)
        worker.close()


class _ClosedAfterVisits:
    """A pipe end whose oracle has gone: it hands over visits, then every send fails."""

    def __init__(self, visits: list[int]):
        self.inbox = [("visit", visits)]

    def poll(self) -> bool:
        return False  # nothing more arrives: the worker computes and reports

    def recv(self) -> tuple[object, ...]:
        return self.inbox.pop(0)

    def send(self, _msg: object) -> None:
        raise BrokenPipeError(32, "Broken pipe")


def test_the_worker_ends_quietly_when_the_oracle_closes_the_pipe_mid_figure(  # type: ignore[no-untyped-def]
    env, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The oracle closes its end when the run is over; a worker that was just sending a figure
    # must end without a traceback (one used to land in oracle.log: BrokenPipeError).
    # Keep this (the test) process at its own priority.
    monkeypatch.setattr(coverage_worker, "_background", lambda: None)
    monkeypatch.setattr(coverage_worker, "set_process_name", lambda _name: None)
    conn = _ClosedAfterVisits(_order(env.n_vertices, 2)[:40])
    coverage_worker._serve(conn, env.layout, None)  # type: ignore[arg-type]  # returns, no raise


def test_the_last_visits_reach_the_worker_at_once(  # type: ignore[no-untyped-def]
    env, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Visits are handed over in batches; the batch that completes the vertex set must not wait
    # for a coverage query (the oracle answers that one itself, by Theorem 2), or the worker
    # grinds through visibility polygons nobody needs for the rest of the run. With batches
    # too big ever to fill, the worker still gets every visit and reports full coverage.
    monkeypatch.setattr(coverage_worker, "HANDOFF", 10**9)
    worker = CoverageWorker(env.layout)
    try:
        for v in _order(env.n_vertices, 2):
            worker.visit(v)
        deadline = time.monotonic() + 60.0
        while worker._value < 1.0 and time.monotonic() < deadline:
            time.sleep(0.05)
            worker._drain()
        assert worker._value == pytest.approx(1.0, abs=1e-9)
    finally:
        worker.close()
