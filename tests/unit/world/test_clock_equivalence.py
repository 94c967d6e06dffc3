"""The virtual clock's batching never changes a run.

Releasing events in parallel batches (conservative lookahead) must give every robot exactly the
replies that strictly one-instant-at-a-time release gives. Random, chatty robots -- moving,
marking, messaging and waiting at random -- stress every interaction the oracle has.
"""

from __future__ import annotations

import random
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from circumnav.agents.robot import ActionRefused, Robot
from circumnav.agents.strategies import StrategyConfig
from circumnav.deploy.sim import simulate
from circumnav.protocol import codec
from circumnav.protocol import messages as m
from circumnav.world.maps.model import Map
from tests.helpers.recording import Collect


def lattice(n: int, gap: float = 2.0) -> Map:
    """n x n unit squares with ``gap`` between them (lots of exact collinearity)."""
    obstacles = []
    for i in range(n):
        for j in range(n):
            x, y = i * (1 + gap), j * (1 + gap)
            obstacles.append(((x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)))
    return Map(obstacles=tuple(obstacles), name=f"lattice{n}")


def chatty(steps: int, seed: int) -> Any:
    async def strategy(robot: Robot, config: StrategyConfig) -> None:
        rng = random.Random(seed * 1000 + robot.id)
        obs = await robot.observe()
        for _ in range(steps):
            roll = rng.random()
            try:
                if roll < 0.35:
                    obs = await robot.follow_boundary()
                elif roll < 0.6 and obs.bitangents:
                    obs = await robot.travel(rng.randrange(len(obs.bitangents)))
                elif roll < 0.7:
                    await robot.place_marker("generic")
                elif roll < 0.75:
                    await robot.pick_marker("generic", rng.randrange(4))
                elif roll < 0.85 and obs.robots:
                    await robot.send([robot.id, robot.time])
                else:
                    await robot.wait(timeout=rng.choice([0.25, 0.5, 1.0, 3.0]))
            except ActionRefused:
                pass

    return strategy


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), robots=st.integers(1, 7), size=st.integers(1, 3))
def test_batched_release_equals_one_instant_at_a_time(seed: int, robots: int, size: int) -> None:
    world = lattice(size)
    # Per-pair travel-time lookahead (the default), straight-line distances (the bound of maps
    # too big for a matrix), the uniform shortest-edge lookahead, and none.
    fast, line, uniform, slow = Collect(), Collect(), Collect(), Collect()
    a = simulate(world, chatty(40, seed), robots, seed=seed, recorder=fast)
    s = simulate(world, chatty(40, seed), robots, seed=seed, recorder=line, lookahead="straight")
    u = simulate(world, chatty(40, seed), robots, seed=seed, recorder=uniform, lookahead=1.0)
    b = simulate(world, chatty(40, seed), robots, seed=seed, recorder=slow, lookahead=0.0)
    assert fast.by_robot == slow.by_robot == uniform.by_robot == line.by_robot
    assert a["cumulative_distance"] == b["cumulative_distance"] == u["cumulative_distance"]
    assert a["cumulative_distance"] == s["cumulative_distance"]
    assert a["messages"] == b["messages"] == u["messages"] == s["messages"]
    assert a["batches"] <= s["batches"] <= b["batches"]
    assert a["batches"] <= u["batches"] <= b["batches"]
    # chatty() catches refusals itself: anything that escapes it is a failure.
    assert a["strategy_failures"] == u["strategy_failures"] == b["strategy_failures"] == 0


def test_batching_actually_batches() -> None:
    # On a lattice with many robots spread out, batches hold several robots' events.
    world = lattice(3)
    a = simulate(world, chatty(60, 1), 12, seed=1)
    b = simulate(world, chatty(60, 1), 12, seed=1, lookahead=0.0)
    assert a["strategy_failures"] == b["strategy_failures"] == 0
    assert a["batches"] < b["batches"] * 0.8
    s = simulate(world, chatty(60, 1), 12, seed=1, lookahead="straight")
    u = simulate(world, chatty(60, 1), 12, seed=1, lookahead=1.0)
    assert s["batches"] < u["batches"]  # straight lines release more at once than the edge


def test_same_seed_same_recording() -> None:
    world = lattice(2)
    runs = []
    for _ in range(2):
        c = Collect()
        assert simulate(world, chatty(50, 3), 5, seed=3, recorder=c)["strategy_failures"] == 0
        runs.append(c.by_robot)
    assert runs[0] == runs[1]


def test_replies_carry_no_coordinates_or_vertex_ids() -> None:
    # Coordinates far from every small integer, many vertices: any leak would be visible.
    base = lattice(3, gap=2.5)
    world = Map(
        obstacles=tuple(
            tuple((x * 7.31 + 1000.5, y * 7.31 + 2000.25) for x, y in o) for o in base.obstacles
        )
    )
    coords = {c for o in world.obstacles for p in o for c in p}
    c = Collect()
    robots = 6
    assert simulate(world, chatty(60, 5), robots, seed=5, recorder=c)["strategy_failures"] == 0
    n_obstacles = len(world.obstacles)
    for key, entries in c.by_robot.items():
        if not key.endswith("/obs"):
            continue
        for _, payload in entries:
            reply = codec.decode(payload, m.Reply)
            obs = reply.result
            if not isinstance(obs, m.Observation):
                continue
            ranks = len(obs.bitangents)
            for b in obs.bitangents:
                assert 0 <= b.rank < ranks and b.angle not in coords
                assert b.colour is None or 0 <= b.colour <= n_obstacles
            assert all(0 <= r < robots for r in obs.robots)
            assert all(0 <= mk.owner < robots for mk in obs.markers)
            assert obs.arrival_rank is None or obs.arrival_rank < ranks
            assert obs.traveled not in coords
            assert obs.colour is None or 0 <= obs.colour <= n_obstacles
