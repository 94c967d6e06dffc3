"""Whole runs with the line-of-sight radio: the range lookahead never changes a run, the same
seed gives the same recording, and both strategies, written for the rendezvous, still complete
on point robots."""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from circumnav.agents.robot import ActionRefused, Robot
from circumnav.agents.strategies import StrategyConfig
from circumnav.deploy.sim import simulate
from circumnav.world.clock.lookahead import TIES_ONLY, PairwiseBound, reach_bound
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.session import WorldSession
from circumnav.world.settings import RunSettings
from tests.helpers.recording import Collect


def lattice(n: int, gap: float = 2.0) -> Map:
    obstacles = []
    for i in range(n):
        for j in range(n):
            x, y = i * (1 + gap), j * (1 + gap)
            obstacles.append(((x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)))
    return Map(obstacles=tuple(obstacles), name=f"lattice{n}")


def shouting(steps: int, seed: int) -> Any:
    """Random robots that broadcast often, wherever they are (so far robots hear them), and
    react to what they hear by moving on or waiting: every radio interaction matters."""

    async def strategy(robot: Robot, config: StrategyConfig) -> None:
        rng = random.Random(seed * 1000 + robot.id)
        obs = await robot.observe()
        for _ in range(steps):
            roll = rng.random()
            try:
                if roll < 0.35:
                    obs = await robot.follow_boundary()
                elif roll < 0.55 and obs.bitangents:
                    obs = await robot.travel(rng.randrange(len(obs.bitangents)))
                elif roll < 0.62:
                    await robot.place_marker("generic")
                elif roll < 0.8:
                    await robot.send([robot.id, robot.time])
                else:
                    heard = await robot.wait(timeout=rng.choice([0.25, 0.5, 1.0, 3.0]))
                    if heard and rng.random() < 0.5:
                        obs = await robot.follow_boundary()
            except ActionRefused:
                pass

    return strategy


def test_reach_bound_is_the_euclidean_gap() -> None:
    pts = np.array([[0.0, 0.0], [3.0, 4.0], [10.0, 0.0]])
    b = reach_bound(pts, 2.0, 0.5)
    assert isinstance(b, PairwiseBound)
    want = np.maximum(np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)) - 2, 0)
    assert np.allclose(b.dist, want / 0.5) and (b.dist <= want / 0.5).all()
    assert reach_bound(pts, float("inf"), 1.0) is TIES_ONLY


def test_the_radio_declares_its_bound() -> None:
    m_ = lattice(2)

    def bound(**kw: Any) -> Any:
        s = WorldSession(m_, RunSettings(robots=3, **kw), send=lambda r, p: None)
        return s.clock.bound

    assert isinstance(bound(), PairwiseBound)  # the rendezvous: travel times
    assert bound(radio="line-of-sight") is TIES_ONLY
    ranged = bound(radio="line-of-sight", comm_range=1.0)
    travel = bound()
    assert isinstance(ranged, PairwiseBound)
    assert (ranged.dist <= travel.dist).all() and (ranged.dist < travel.dist).any()
    # Two hops of 1 across: places closer than 2 map units are within reach at once.
    env = WorldSession(m_, RunSettings(), send=lambda r, p: None).env
    pts = np.array([env.position(v) for v in range(env.n_vertices)])
    near = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)) <= 2.0
    assert (ranged.dist[near] == 0).all() and (ranged.dist[~near] > 0).all()


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    robots=st.integers(2, 6),
    size=st.integers(2, 3),
    comm_range=st.sampled_from([None, 0.5, 1.5, 3.0]),
)
def test_range_lookahead_equals_ties_only(
    seed: int, robots: int, size: int, comm_range: float | None
) -> None:
    """Released with the range bound, or one instant at a time: every robot gets the same
    replies (the bound is safe). The runs must also batch differently, or the test says
    nothing."""
    world = lattice(size)
    fast, slow = Collect(), Collect()
    kw: dict[str, Any] = {"seed": seed, "radio": "line-of-sight", "comm_range": comm_range}
    a = simulate(world, shouting(50, seed), robots, recorder=fast, **kw)
    b = simulate(world, shouting(50, seed), robots, recorder=slow, lookahead=0.0, **kw)
    assert fast.by_robot == slow.by_robot
    assert a["messages"] == b["messages"] and a["cumulative_distance"] == b["cumulative_distance"]
    assert a["batches"] <= b["batches"]


def test_the_range_lookahead_batches_fewer() -> None:
    world = lattice(3)
    kw: dict[str, Any] = {"seed": 4, "radio": "line-of-sight", "comm_range": 0.5}
    a = simulate(world, shouting(60, 4), 3, **kw)
    b = simulate(world, shouting(60, 4), 3, lookahead=0.0, **kw)
    assert a["batches"] < b["batches"]


def test_same_seed_same_recording() -> None:
    m_ = generate("random", obstacles=8, seed=2)
    runs = []
    for _ in range(2):
        rec = Collect()
        metrics = simulate(
            m_, "distinguishable", 6, backtrack=1, seed=9, recorder=rec, radio="line-of-sight"
        )
        runs.append((rec.by_robot, metrics["messages"], metrics["radio"]))
    assert runs[0] == runs[1]
    assert runs[0][1]["sent"] > 0


@pytest.mark.parametrize("strategy", ["distinguishable", "indistinguishable"])
@pytest.mark.parametrize(("kind", "n", "robots"), [("grid", 16, 6), ("random", 10, 5)])
@pytest.mark.parametrize("comm_range", [None, 6.0])
def test_strategies_complete_with_line_of_sight_on_points(
    strategy: str, kind: str, n: int, robots: int, comm_range: float | None
) -> None:
    m_ = generate(kind, obstacles=n, seed=1)
    los = simulate(
        m_, strategy, robots, backtrack=1, seed=3, radio="line-of-sight", comm_range=comm_range
    )
    assert los["complete"] and los["strategy_failures"] == 0
    assert los["radio"]["kind"] == "line-of-sight" and los["radio"]["relays"] == 0
    rdv = simulate(m_, strategy, robots, backtrack=1, seed=3)
    assert "radio" not in rdv  # point runs' metrics stay as they were
    # Whoever hears at a rendezvous hears with line of sight (same vertex, clear line).
    assert los["messages"]["delivered"] >= rdv["messages"]["delivered"] or (
        los["messages"]["sent"] != rdv["messages"]["sent"]
    )
