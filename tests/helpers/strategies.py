"""Strategies for tests: small, observable, importable by agent processes as
``tests.helpers.strategies:NAME`` (the agent processes start in the repository's root)."""

from __future__ import annotations

from circumnav.agents.robot import Robot
from circumnav.agents.strategies import StrategyConfig


async def walk_steps(robot: Robot, config: StrategyConfig) -> None:
    """Follow the boundary ``params["steps"]`` times (default 1), then finish: the number of
    actions in the metrics shows which parameters reached the robots."""
    await robot.observe()
    for _ in range(int(config.params.get("steps", 1))):
        await robot.follow_boundary()
