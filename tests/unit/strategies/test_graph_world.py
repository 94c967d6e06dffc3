"""The graph environment keeps the Environment contract, and explore() reads runs truthfully."""

from __future__ import annotations

import random

import pytest

from circumnav.agents.robot import Robot
from circumnav.agents.strategies.circumnavigate import circumnavigate
from circumnav.agents.strategies.registry import StrategyConfig
from tests.helpers.graph_world import Exploration, GraphEnvironment, explore, random_world


@pytest.mark.parametrize("seed", range(5))
def test_environment_contract(seed: int) -> None:
    env = random_world(random.Random(seed), 8)
    assert sum(len(env.obstacle_vertices(o)) for o in range(env.n_obstacles)) == env.n_vertices
    for v in range(env.n_vertices):
        o, i = env.label(v)
        assert env.vertex((o, i)) == v and env.obstacle_of(v) == o
        assert env.label(env.next_vertex(v)) == (o, (i + 1) % env.sizes[o])
        bs = env.bitangents_at(v)
        assert [b.rank for b in bs] == list(range(len(bs)))
        assert [b.angle for b in bs] == sorted(b.angle for b in bs)
        for b in bs:
            back = env.bitangents_at(b.target)[env.rank_back(v, b.target)]
            assert back.target == v and back.length == b.length
    # The order given is the angular order at both ends.
    for a, b, _ in env.edges:
        assert any(t.target == env.vertex(b) for t in env.bitangents_at(env.vertex(a)))


def test_lone_circumnavigation_is_read_back_exactly() -> None:
    world = GraphEnvironment([5, 3], [((0, 2), (1, 0))], edge_length=1.5)
    result = explore(world, 3, circumnavigate)
    # Robot 0 scouts obstacle 0 alone (the others finish at once): 5 edges of 1.5.
    assert result.explorations == [Exploration(7.5, 0, 0, (0,))]
    assert result.distance == {0: 7.5, 1: 0.0, 2: 0.0}
    assert result.time == 7.5
    assert result.travels == {0: {}, 1: {}, 2: {}}
    assert result.message_sizes == [] and result.generic == []
    assert not result.metrics["complete"]  # obstacle 1 is never visited


async def _there_and_back(robot: Robot, config: StrategyConfig) -> None:
    if robot.id == 0:
        await robot.send(["hello", 1, 2, 3], to=[1])  # robot 1 is still here: it hears it
        await robot.follow_boundary()
        obs = await robot.travel(1)  # from (0, 1): the second bitangent there
        await robot.place_marker("generic")
        await robot.travel(obs.arrival_rank or 0)
    else:
        await robot.wait(timeout=1.0)
    await robot.finish()


def test_travels_markers_and_messages_are_read_back() -> None:
    edges = [((0, 1), (1, 0), 4.0), ((0, 1), (1, 2), 3.0)]
    world = GraphEnvironment([3, 3], edges)
    result = explore(world, 2, _there_and_back)
    assert result.travels[0] == {((0, 1), 1): 1, ((1, 2), 0): 1}
    assert result.distance[0] == 1.0 + 3.0 + 3.0
    assert result.generic == [(4.0, 1, 0)]
    assert len(result.message_sizes) == 1 and result.messages_delivered == 1
    assert result.metrics["bitangents_traveled"] == 1


async def _scout_or_stroll(robot: Robot, config: StrategyConfig) -> None:
    if robot.id == 0:
        await circumnavigate(robot, config)
    else:
        await robot.observe()
        await robot.travel(0)  # the self-bitangent, 10 long: still on it when 0 is done
        await robot.finish()


def test_first_visit_figures_count_moves_still_under_way() -> None:
    """Fig 14's figures: obstacle 0 (the only one) is done at t = 7.5, when robot 0 has walked
    its 7.5 and robot 1 is 7.5 of the way along a 10-long bitangent."""
    world = GraphEnvironment([5], [((0, 0), (0, 2), 10.0)], edge_length=1.5)
    m = explore(world, 2, _scout_or_stroll).metrics
    assert m["complete"]
    assert m["time_all_obstacles_circumnavigated"] == 7.5
    assert m["distance_all_obstacles_circumnavigated"] == 15.0
    assert m["cumulative_distance"] == 17.5 and m["execution_time"] == 10.0
