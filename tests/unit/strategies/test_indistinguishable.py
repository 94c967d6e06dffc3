"""Sec 4 / Algorithm 1 on abstract worlds: completeness, depth first, markers and meetings.

The worlds are graphs (:mod:`tests.helpers.graph_world`); the rules are the real oracle's, with
obstacles indistinguishable (no colours sensed).
"""

from __future__ import annotations

import random

import pytest

from circumnav.agents.strategies.indistinguishable import indistinguishable
from tests.helpers.graph_world import GraphEnvironment, RunResult, explore, random_world


def assert_sound(result: RunResult, world: GraphEnvironment) -> None:
    assert not result.hung, "a robot waited forever"
    assert not result.errors, result.errors
    assert result.metrics["strategy_failures"] == 0
    assert all(result.finished.values())
    assert result.explored() == world.reachable()
    assert result.metrics["complete"]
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


def fig4_like() -> GraphEnvironment:
    """A root with a self-bitangent (non-convex, like O1 in Fig 4) and a small cycle."""
    edges = [
        ((0, 0), (0, 3)),  # self-bitangent
        ((0, 1), (1, 0)),
        ((0, 2), (2, 0)),
        ((1, 2), (2, 1)),
        ((2, 2), (3, 0)),
        ((3, 1), (1, 1)),
    ]
    return GraphEnvironment([5, 3, 4, 3], edges)


def test_single_robot_depth_first() -> None:
    world = fig4_like()
    result = explore(world, 1, indistinguishable, distinguishable=False)
    assert_sound(result, world)
    assert_depth_first(result)
    # Each obstacle is case 1 exactly once: the generic marker stops every later visit.
    assert sorted(o for _, o, _ in result.generic) == [0, 1, 2, 3]


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("robots", [1, 2, 4, 7])
def test_random_worlds_complete(seed: int, robots: int) -> None:
    rng = random.Random(1000 + seed)
    world = random_world(rng, rng.randint(2, 10))
    ids = sorted(rng.sample(range(0, 40), robots))
    result = explore(world, ids, indistinguishable, distinguishable=False, seed=seed)
    assert_sound(result, world)
    assert_depth_first(result)
    # N_c lists the bitangents of one obstacle: bounded by the map, not by time.
    most = max(len(world.bitangents_at(v)) for v in range(world.n_vertices))
    assert max(result.message_sizes, default=0) <= 16 + 6 * most * max(world.sizes)


def test_two_teams_meeting_at_one_obstacle_lower_id_wins() -> None:
    """Two bitangents from the root reach obstacle 1 at once, one per robot."""
    edges = [((0, 0), (1, 0)), ((0, 0), (1, 2))]
    world = GraphEnvironment([3, 4], edges)
    result = explore(world, range(1, 3), indistinguishable, distinguishable=False)
    assert_sound(result, world)
    # Obstacle 1 is claimed once (by the lower id); the other robot abandons it (case 2).
    assert [(o, r) for _, o, r in result.generic if o == 1] == [(1, 1)]


def test_deterministic() -> None:
    world = random_world(random.Random(3), 8)
    a = explore(world, 3, indistinguishable, distinguishable=False)
    b = explore(world, 3, indistinguishable, distinguishable=False)
    assert a.time == b.time and a.distance == b.distance and a.travels == b.travels
