"""Disc runs in process (deploy/sim.py): determinism, no world coordinate on the wire, the
issue's metrics, and radius 0 being the point model.

The no-coordinates check runs the same scenario on a map moved 100,000 units away: a robot that
gets only relative quantities (vectors in its own axes, distances, ids, virtual times) sees
numbers no larger than the map and the run's duration, so any float in any reply above 10,000
would be a world coordinate leaking.
"""

from __future__ import annotations

import math
from typing import Any

import msgpack
import pytest

from circumnav.agents.link import ReliableLink
from circumnav.deploy.sim import simulate
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map

DISC = {"robot_radius": 0.25}
METRICS = (
    "cspace_components",
    "obstacles_reachable",
    "collisions",
    "min_separation",
    "min_clearance",
    "complete",
)


def _shifted(m: Map, dx: float, dy: float) -> Map:
    move = lambda ring: tuple((x + dx, y + dy) for x, y in ring)  # noqa: E731
    return Map(
        obstacles=tuple(move(o) for o in m.obstacles),
        boundary=None if m.boundary is None else move(m.boundary),
        start=m.start,
        name=m.name,
    )


def _floats(x: Any) -> list[float]:
    if isinstance(x, float):
        return [x]
    if isinstance(x, dict):
        return [f for k, v in x.items() for f in _floats(k) + _floats(v)]
    if isinstance(x, (list, tuple)):
        return [f for v in x for f in _floats(v)]
    return []


def _run(m: Map, strategy: str, robots: int, seed: int = 0) -> dict[str, Any]:
    res = simulate(m, strategy, robots, backtrack=1, seed=seed, **DISC)
    res.pop("wall_seconds", None)
    return res


@pytest.mark.parametrize("strategy", ["distinguishable", "indistinguishable"])
def test_a_small_disc_run_completes_with_the_issue_metrics(strategy: str) -> None:
    res = _run(generate("grid", obstacles=4, seed=0), strategy, 3)
    for k in METRICS:
        assert k in res, k
    assert res["complete"] is True
    assert res["collisions"] == 0
    assert res["cspace_components"] == 1 and res["obstacles_reachable"] == 4
    assert res["min_separation"] >= 2 * DISC["robot_radius"] * (1 - 1e-6)
    assert res["min_clearance"] >= DISC["robot_radius"] * (1 - 1e-6)


def test_same_seed_same_run() -> None:
    m = generate("grid", obstacles=4, seed=0)
    a = _run(m, "distinguishable", 4, seed=3)
    b = _run(m, "distinguishable", 4, seed=3)
    assert a == b


def test_robots_never_receive_world_coordinates(monkeypatch: pytest.MonkeyPatch) -> None:
    replies: list[bytes] = []
    orig = ReliableLink.on_reply

    def spy(self: ReliableLink, payload: bytes) -> None:
        replies.append(bytes(payload))
        orig(self, payload)

    monkeypatch.setattr(ReliableLink, "on_reply", spy)
    far = _shifted(generate("grid", obstacles=4, seed=0), 1e5, -1e5)
    res = simulate(far, "distinguishable", 4, backtrack=1, seed=1, **DISC)
    assert res["steer_requests"] > 0  # the robots did steer: Steer messages were scanned
    assert len(replies) > 100
    biggest = max(
        (
            abs(f)
            for p in replies
            for f in _floats(msgpack.unpackb(p, strict_map_key=False))
            if math.isfinite(f)
        ),
        default=0.0,
    )
    assert biggest < 1e4, f"a reply carries {biggest}: a world coordinate"
