"""A load generator for the runtime benchmark: robots that just keep moving.

Each robot alternates boundary steps and bitangent travels chosen by a seeded generator, for a
fixed number of actions, then finishes. It exercises exactly the oracle's hot path (moves,
observations, the barrier) with no strategy logic in the way.
"""

from __future__ import annotations

import os
import random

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
