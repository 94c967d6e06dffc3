"""Strategies for tests: small, observable, importable by agent processes as
``tests.helpers.strategies:NAME`` (the agent processes start in the repository's root)."""

from __future__ import annotations

import asyncio
from typing import Any

from circumnav.agents.robot import Robot
from circumnav.agents.strategies import StrategyConfig


async def walk_steps(robot: Robot, config: StrategyConfig) -> None:
    """Follow the boundary ``params["steps"]`` times (default 1), then finish: the number of
    actions in the metrics shows which parameters reached the robots."""
    await robot.observe()
    for _ in range(int(config.params.get("steps", 1))):
        await robot.follow_boundary()


class _Late:
    """A link whose every request leaves ``pause`` wall seconds late."""

    def __init__(self, inner: Any, pause: float):
        self._inner = inner
        self._pause = pause

    async def request(self, action: Any) -> Any:
        await asyncio.sleep(self._pause)
        return await self._inner.request(action)


async def slow_distinguishable(robot: Robot, config: StrategyConfig) -> None:
    """The distinguishable strategy, each action ``params["pause"]`` wall seconds late (default
    0.02): under the virtual clock the run is the same run, only longer in wall time -- long
    enough for a test to do things while it goes on."""
    from circumnav.agents.strategies import get_strategy

    robot._link = _Late(robot._link, float(config.params.get("pause", 0.02)))
    await get_strategy("distinguishable")(robot, config)
