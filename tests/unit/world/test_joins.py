"""A host that leaves: its live robots are taken out, loudly; a host whose robots all ended
leaves quietly (every run ends that way)."""

from __future__ import annotations

import logging
from types import SimpleNamespace

import pytest

from circumnav.protocol import keys
from circumnav.world.hosts import HostTable
from circumnav.world.robots import Phase
from circumnav.world.service.joins import Joins


def _joins(phases: dict[int, Phase]) -> tuple[Joins, list[int]]:
    lost: list[int] = []
    robots = {rid: SimpleNamespace(phase=p, live=p in (Phase.COMPUTING, Phase.BLOCKED))
              for rid, p in phases.items()}  # fmt: skip
    oracle = SimpleNamespace(
        sessions={rid: SimpleNamespace(host=1) for rid in phases}, robot_lost=lost.append
    )
    ctx = SimpleNamespace(
        run_id="j1",
        transport=SimpleNamespace(watch_liveliness=lambda *a, **k: SimpleNamespace()),
        session=SimpleNamespace(oracle=oracle, core=SimpleNamespace(robots=robots)),
        wake=SimpleNamespace(set=lambda: None),
    )
    return Joins(ctx, HostTable({1: list(phases)})), lost  # type: ignore[arg-type]


def test_a_host_whose_robots_ended_leaves_quietly(caplog: pytest.LogCaptureFixture) -> None:
    joins, lost = _joins({0: Phase.FINISHED, 1: Phase.CRASHED})
    with caplog.at_level(logging.WARNING):
        joins.on_alive(keys.host_alive("j1", 1), False)
    assert caplog.records == []
    assert lost == [0, 1]  # still handed to the oracle, which ignores ended robots


def test_a_host_that_leaves_live_robots_names_only_those(caplog: pytest.LogCaptureFixture) -> None:
    joins, lost = _joins({0: Phase.FINISHED, 1: Phase.COMPUTING, 2: Phase.BLOCKED})
    with caplog.at_level(logging.WARNING):
        joins.on_alive(keys.host_alive("j1", 1), False)
    assert [r.getMessage() for r in caplog.records] == [
        "oracle: host 1 is gone; taking out its robots [1, 2]"
    ]
    assert lost == [0, 1, 2]
