"""A bad message from another robot never crashes a strategy."""

from __future__ import annotations

import random
from typing import Any

import pytest

from circumnav.agents.robot import Robot
from circumnav.agents.strategies import share
from circumnav.agents.strategies.distinguishable import distinguishable
from circumnav.agents.strategies.indistinguishable import indistinguishable
from circumnav.agents.strategies.registry import StrategyConfig
from tests.helpers.graph_world import explore, random_world

JUNK: list[Any] = [
    None,
    "hello",
    {"a": 1},
    [share.EXPLORED, 0, 0, [[1, 2, 3], [], [], []], []],
    [share.EXPLORED, 0, 0, [[0, 0, -1, -1, 0, 0, 1, -1, 0], [1], [], []], [1, 5, 5]],
    [share.GO, 0, [[], [], [], []], [], [1]],
    [share.NODE, 0, 3, [0, 99, 2, 1]],  # ranks that do not exist
    [share.NODE, 0, -1, []],
    [share.ABANDON, "x"],
    [share.ARRIVE, 0, "stack"],
    list(range(200)),
]


async def heckler(robot: Robot, config: StrategyConfig) -> None:
    """Id 0, so it would be everybody's scout: it shouts junk instead, then leaves."""
    for data in JUNK:
        await robot.send(data)
    await robot.send_raw(b"\xc1\xff not msgpack")
    await robot.finish()


@pytest.mark.parametrize("strategy", [distinguishable, indistinguishable])
@pytest.mark.parametrize("seed", range(4))
def test_junk_from_a_team_mate(strategy: Any, seed: int) -> None:
    world = random_world(random.Random(seed), 6)
    strategies = {0: heckler, **dict.fromkeys(range(1, 4), strategy)}
    result = explore(
        world, 4, strategies, wait_timeout=500.0, distinguishable=strategy is distinguishable
    )
    assert not result.hung and not result.errors, result.errors
    assert result.metrics["strategy_failures"] == 0
    assert result.explored() == world.reachable()
