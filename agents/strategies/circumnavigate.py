"""The trivial strategy that proves the runtime: circumnavigate the start obstacle once.

The lowest-id robot present places its starting marker, follows the boundary until it finds the
marker again, picks it up and finishes; the other robots finish at once. This is Sec 3.2's
obstacle exploration for a single obstacle, with no assignment.
"""

from __future__ import annotations

from circumnav.agents.robot import Robot
from circumnav.agents.strategies.registry import StrategyConfig, register_strategy
from circumnav.protocol.messages import MarkerView


@register_strategy("circumnavigate")
async def circumnavigate(robot: Robot, config: StrategyConfig) -> None:
    """Scout the start obstacle once (lowest id), then finish."""
    obs = await robot.observe()
    if any(r < robot.id for r in obs.robots):
        await robot.finish()
        return
    await robot.place_marker("start")
    mine = MarkerView("start", robot.id)
    while True:
        obs = await robot.follow_boundary()
        if mine in obs.markers:
            break
    await robot.pick_marker("start")
    await robot.finish()
