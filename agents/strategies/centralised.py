"""The centralised reference (docs/baselines.md): each robot walks the tour a planner that knew
the whole map made for it, through the same actions as the paper's robots.

The plan (:mod:`circumnav.world.planning`) is made by the launcher from the map and handed to the
agents in ``StrategyConfig.params["plan"]``: one list of steps per robot, ``-1`` for a boundary
step and a rank for a bitangent. The robots need no sensing to follow it and never talk; a robot
with an empty tour finishes at once.
"""

from __future__ import annotations

from circumnav.agents.robot import Robot
from circumnav.agents.strategies.registry import StrategyConfig, register_strategy

FOLLOW = -1


@register_strategy("centralised")
async def centralised(robot: Robot, config: StrategyConfig) -> None:
    """Walk this robot's planned tour, then finish."""
    plan = config.params.get("plan")
    if not isinstance(plan, list) or robot.id >= len(plan):
        raise ValueError("the centralised strategy needs its plan (circumnav run makes it)")
    await robot.observe()
    for step in plan[robot.id]:
        if step == FOLLOW:
            await robot.follow_boundary()
        else:
            await robot.travel(int(step))
    await robot.finish()
