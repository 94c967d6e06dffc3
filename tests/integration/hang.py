"""A strategy for tests: the robot looks once, then computes for ever (a hung agent).

Its process stays alive, so liveliness does not take it out: only the oracle's watchdog can end
such a run (``world/service/watchdog.py``).
"""

from __future__ import annotations

import asyncio

from circumnav.agents.robot import Robot
from circumnav.agents.strategies import StrategyConfig


async def hang(robot: Robot, config: StrategyConfig) -> None:
    """Observe, then never send another command."""
    await robot.observe()
    if robot.id == 0:
        await asyncio.Event().wait()
    await robot.wait(None)
