"""Sec 4 / Algorithm 1 on abstract worlds: completeness, depth first, markers and meetings."""

from __future__ import annotations

import random

import pytest
from graph_world import GraphWorld, RunResult, random_world, run_world

from circumnav.agents.strategies.indistinguishable import indistinguishable


def assert_sound(result: RunResult, world: GraphWorld) -> None:
    assert not result.hung, "a robot waited forever"
    assert not result.errors, result.errors
    assert all(result.finished.values())
    assert result.explored() == world.reachable()
    # Sec 4.3 case 1 leaves one generic marker per exploration: every obstacle gets one.
    assert {o for _, o, _ in result.generic} == world.reachable()


def assert_depth_first(result: RunResult) -> None:
    """Fig 4: each tree edge is travelled at most twice, down and back up.

    A physical bitangent can be two tree edges (one from each end), so counted per direction
    (vertex, rank) a robot travels it at most twice.
    """
    for robot, counts in result.travels.items():
        worst = max(counts.values(), default=0)
        assert worst <= 2, (robot, {k: v for k, v in counts.items() if v > 2})


def fig4_like() -> GraphWorld:
    """A root with a self-bitangent (non-convex, like O1 in Fig 4) and a small cycle."""
    edges = [
        ((0, 0), (0, 3)),  # self-bitangent
        ((0, 1), (1, 0)),
        ((0, 2), (2, 0)),
        ((1, 2), (2, 1)),
        ((2, 2), (3, 0)),
        ((3, 1), (1, 1)),
    ]
    return GraphWorld([5, 3, 4, 3], edges, distinguishable=False)


async def test_single_robot_depth_first() -> None:
    world = fig4_like()
    result = await run_world(world, 1, indistinguishable)
    assert_sound(result, world)
    assert_depth_first(result)
    # Each obstacle is case 1 exactly once: the generic marker stops every later visit.
    assert sorted(o for _, o, _ in result.generic) == [0, 1, 2, 3]


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("robots", [1, 2, 4, 7])
async def test_random_worlds_complete(seed: int, robots: int) -> None:
    rng = random.Random(1000 + seed)
    world = random_world(rng, rng.randint(2, 10), distinguishable=False)
    ids = sorted(rng.sample(range(0, 40), robots))
    result = await run_world(world, ids, indistinguishable)
    assert_sound(result, world)
    assert_depth_first(result)
    # N_c lists the bitangents of one obstacle: bounded by the map, not by time.
    most = max(len(v) for v in world.at.values())
    assert max(result.message_sizes, default=0) <= 16 + 6 * most * max(world.sizes)


async def test_two_teams_meeting_at_one_obstacle_lower_id_wins() -> None:
    """Two bitangents from the root reach obstacle 1 at once, one per robot."""
    edges = [((0, 0), (1, 0)), ((0, 0), (1, 2))]
    world = GraphWorld([3, 4], edges, distinguishable=False)
    result = await run_world(world, 2, indistinguishable)
    assert_sound(result, world)
    # Obstacle 1 is claimed once (by the lower id); the other robot abandons it (case 2).
    assert [(o, r) for _, o, r in result.generic if o == 1] == [(1, 1)]


async def test_deterministic() -> None:
    world = random_world(random.Random(3), 8, distinguishable=False)
    a = await run_world(world, 3, indistinguishable)
    b = await run_world(world, 3, indistinguishable)
    assert a.time == b.time and a.distance == b.distance and a.travels == b.travels
