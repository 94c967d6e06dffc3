"""Sec 3 on abstract worlds: the tree of Fig 3 / Table 1, backtracking, and completeness.

The worlds are graphs (:mod:`tests.helpers.graph_world`); the rules are the real oracle's. The
robots of Table 1 are r1..r6, so those runs use ids 1..6 (robot 0 finishes at once).
"""

from __future__ import annotations

import random

import pytest

from circumnav.agents.strategies.distinguishable import distinguishable
from tests.helpers.graph_world import (
    Exploration,
    GraphEnvironment,
    RunResult,
    explore,
    random_world,
)


def fig2_world() -> GraphEnvironment:
    """The visibility structure of Fig 2: obstacle ``i`` here is ``O_{i+1}`` (its colour is the
    oracle's seeded permutation, as in every run).

    From the start vertex of O1 the robots see O2 and O4; going round O1 they find O5, O7 (and
    O2 again, which only counts once). O2 and O4 reveal O3 then O6, O5 reveals O3, O7 reveals
    O6; O3 and O6 see each other.
    """
    edges = [
        ((0, 0), (1, 0)),  # O1-O2, seen from the start vertex
        ((0, 0), (3, 0)),  # O1-O4, seen from the start vertex
        ((0, 2), (4, 0)),  # O1-O5
        ((0, 3), (1, 3)),  # O1-O2 again: only the first occurrence counts
        ((0, 4), (6, 0)),  # O1-O7
        ((1, 1), (2, 0)),  # O2-O3
        ((1, 2), (5, 0)),  # O2-O6
        ((3, 1), (2, 1)),  # O4-O3
        ((3, 2), (5, 1)),  # O4-O6
        ((4, 2), (2, 2)),  # O5-O3
        ((6, 1), (5, 2)),  # O7-O6
        ((2, 3), (5, 3)),  # O3-O6
    ]
    return GraphEnvironment([6, 4, 5, 4, 4, 5, 4], edges)


def nodes(result: RunResult) -> list[tuple[str, tuple[int, ...]]]:
    """The tree's nodes in time order: (obstacle O_k, team r_i...)."""
    ordered = sorted(result.explorations, key=lambda e: (e.time, e.scout))
    return [(f"O{e.obstacle + 1}", e.team) for e in ordered]


def by_robot(explorations: list[Exploration]) -> dict[int, list[str]]:
    out: dict[int, list[str]] = {}
    for e in sorted(explorations, key=lambda e: e.time):
        for r in e.team:
            out.setdefault(r, []).append(f"O{e.obstacle + 1}")
    return out


def assert_sound(result: RunResult, world: GraphEnvironment) -> None:
    assert not result.hung, "a robot waited forever"
    assert not result.errors, result.errors
    assert result.metrics["strategy_failures"] == 0
    assert all(result.finished.values())
    assert result.explored() == world.reachable()
    assert result.metrics["complete"]


def test_table1_tree_without_backtracking() -> None:
    world = fig2_world()
    result = explore(world, range(1, 7), distinguishable)
    assert_sound(result, world)
    got = nodes(result)
    # n1..n5 of Table 1, exactly.
    assert got[:5] == [
        ("O1", (1, 2, 3, 4, 5, 6)),
        ("O2", (1, 5)),
        ("O4", (2, 6)),
        ("O5", (3,)),
        ("O7", (4,)),
    ]
    # n6..n13: once one robot per obstacle, the robots never meet again.
    assert sorted(got[5:]) == sorted(
        [
            ("O3", (1,)),  # n6
            ("O6", (5,)),  # n7
            ("O3", (2,)),  # n8
            ("O6", (6,)),  # n9
            ("O3", (3,)),  # n10
            ("O6", (4,)),  # n11 (O7 reveals only O6)
            ("O6", (3,)),  # n12
            ("O3", (4,)),  # n13
        ]
    )
    paths = by_robot(result.explorations)
    assert paths[1] == ["O1", "O2", "O3"]
    assert paths[5] == ["O1", "O2", "O6"]
    assert paths[2] == ["O1", "O4", "O3"]
    assert paths[6] == ["O1", "O4", "O6"]
    assert paths[3] == ["O1", "O5", "O3", "O6"]
    assert paths[4] == ["O1", "O7", "O6", "O3"]
    # "O3 and O6 are each visited by three different teams" -- four here, with n12 and n13.
    assert sum(o == "O3" for o, _ in got) == 4


def test_table1_backtracking_height_2_prunes_n12_n13() -> None:
    world = fig2_world()
    result = explore(world, range(1, 7), distinguishable, backtrack=2)
    assert_sound(result, world)
    got = nodes(result)
    assert got[:5] == [
        ("O1", (1, 2, 3, 4, 5, 6)),
        ("O2", (1, 5)),
        ("O4", (2, 6)),
        ("O5", (3,)),
        ("O7", (4,)),
    ]
    assert sorted(got[5:]) == sorted(
        [("O3", (1,)), ("O6", (5,)), ("O3", (2,)), ("O6", (6,)), ("O3", (3,)), ("O6", (4,))]
    )
    assert len(got) == 11  # n12 and n13 are not part of the tree


def test_backtracking_height_1_explores_each_obstacle_once() -> None:
    world = fig2_world()
    result = explore(world, range(1, 7), distinguishable, backtrack=1)
    assert_sound(result, world)
    got = nodes(result)
    assert sorted(o for o, _ in got) == ["O1", "O2", "O3", "O4", "O5", "O6", "O7"]
    # After gathering at the root, the 6 robots split 3 + 3 over O3 and O6.
    assert sorted(t for o, t in got if o in ("O3", "O6")) == [(1, 3, 5), (2, 4, 6)]


def test_single_robot_explores_every_obstacle_once() -> None:
    world = fig2_world()
    result = explore(world, 1, distinguishable)
    assert_sound(result, world)
    assert len(result.explorations) == 7
    assert not result.message_sizes  # nobody to talk to


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("robots", [1, 2, 3, 5, 8])
@pytest.mark.parametrize("backtrack", [0, 1, 3])
def test_random_worlds_complete(seed: int, robots: int, backtrack: int) -> None:
    rng = random.Random(seed)
    world = random_world(rng, rng.randint(2, 12))
    ids = sorted(rng.sample(range(0, 50), robots))  # ids need not be 1..n
    result = explore(world, ids, distinguishable, backtrack=backtrack, seed=seed)
    assert_sound(result, world)
    # Bounded messages: a shared stack grows with the obstacles, not with time.
    m = len(world.sizes)
    assert max(result.message_sizes, default=0) <= 64 + 48 * m  # ~39 bytes per obstacle seen


def test_deterministic() -> None:
    world = random_world(random.Random(7), 9)
    a = explore(world, 4, distinguishable, backtrack=1)
    b = explore(world, 4, distinguishable, backtrack=1)
    assert nodes(a) == nodes(b) and a.time == b.time and a.distance == b.distance


def test_colourless_world_falls_back_to_sec4() -> None:
    world = fig2_world()
    result = explore(world, 3, distinguishable, distinguishable=False)
    assert_sound(result, world)


def test_lost_scout_team_carries_on_with_wait_timeout() -> None:
    """A scout that never comes back: with a wait_timeout the team goes on without it."""
    world = fig2_world()

    async def vanishing(robot, config) -> None:  # type: ignore[no-untyped-def]
        await robot.finish()

    strategies = {1: vanishing, **dict.fromkeys(range(2, 5), distinguishable)}
    result = explore(world, range(1, 5), strategies, wait_timeout=50.0)
    assert not result.hung and not result.errors
    assert result.explored() == world.reachable()
