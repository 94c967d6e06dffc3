"""Strategies for benchmarks and long-running tests.

:func:`walk`, the runtime benchmark's load: robots that just keep moving. Each robot alternates
boundary steps and bitangent travels chosen by a seeded generator, for a fixed number of
actions, then finishes. It exercises exactly the oracle's hot path (moves, observations, the
barrier) with no strategy logic in the way.

:func:`slow_distinguishable`: the paper's distinguishable strategy, only later in wall time.
"""

from __future__ import annotations

import asyncio
import dataclasses
import os
import random
from typing import Any

from circumnav.agents.robot import Robot
from circumnav.agents.strategies import StrategyConfig

STEPS = int(os.environ.get("CIRCUMNAV_BENCH_STEPS", "100"))


async def walk(robot: Robot, config: StrategyConfig) -> None:
    """Move STEPS times: 2/3 boundary steps, 1/3 random bitangents."""
    rng = random.Random(robot.id)
    obs = await robot.observe()
    for _ in range(STEPS):
        if obs.bitangents and rng.random() < 0.34:
            obs = await robot.travel(rng.randrange(len(obs.bitangents)))
        else:
            obs = await robot.follow_boundary()
    await robot.finish()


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
    enough for a test to do things while it goes on. The other parameters go to the strategy
    (which refuses ones it does not know, so ``pause`` is taken out)."""
    from circumnav.agents.strategies import get_strategy

    params = dict(config.params)
    robot._link = _Late(robot._link, float(params.pop("pause", 0.02)))
    await get_strategy("distinguishable")(robot, dataclasses.replace(config, params=params))
