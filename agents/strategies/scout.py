"""The scout's circumnavigation of the current obstacle (Sec 3.2, Sec 4.3, Algorithm 1 line 3).

The scout places its unique starting marker at the vertex where the team stands, follows the
boundary counter-clockwise recording the bitangents at every vertex, and stops when it sees its
marker again -- the only way a robot without positions can tell it has gone all the way round.
It then picks the marker up. The vertex count of the obstacle falls out of the walk: it is the
number of steps taken.
"""

from __future__ import annotations

import logging
from collections.abc import Awaitable, Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from circumnav.protocol.messages import BitangentView, MarkerView

if TYPE_CHECKING:  # options.py (read by the launcher) imports DEFAULT_LIMIT from here
    from circumnav.agents.robot import Robot

log = logging.getLogger(__name__)

# A scout that has walked this many vertices without meeting its marker assumes it was taken.
DEFAULT_LIMIT = 100_000

Alarm = Callable[[Iterable[MarkerView]], bool]
# Fault tolerance: asked when the alarm fires, may wait; false means "a false alarm after all".
Confirm = Callable[[list[MarkerView]], Awaitable[bool]]


@dataclass
class Circuit:
    """What the scout saw: ``views[i]`` are the bitangents at the vertex ``i`` steps from start.

    ``alarmed`` tells whether ``alarm`` fired at some vertex (Sec 4.3, case 2); ``complete`` is
    false only if the marker was never found again within the step limit.
    """

    size: int
    views: list[tuple[BitangentView, ...]] = field(default_factory=list)
    alarmed: bool = False
    complete: bool = True


async def circumnavigate(
    robot: Robot,
    alarm: Alarm | None = None,
    limit: int = DEFAULT_LIMIT,
    confirm: Confirm | None = None,
) -> Circuit:
    """Walk once around the current obstacle as its scout; the robot ends where it started.

    ``alarm`` is asked about the other robots' markers at every vertex after the first (the
    caller checks the first vertex itself, before placing the marker, so that it can give up
    without walking at all).
    """
    # Imported here: options.py (read by the launcher) imports this module, not the robot's.
    from circumnav.agents.strategies.walk import follow

    obs = robot.observation or await robot.observe()
    views = [obs.bitangents]
    await robot.place_marker("start")
    mine = MarkerView("start", robot.id)
    alarmed = False
    steps = 0
    while True:
        if robot.body is None:
            # Up to the next vertex with a marker in one action: those passed have none, so
            # nothing below would have been asked there but to note their bitangents.
            obs = await robot.follow_boundary(limit - steps, until_marker=True)
            views.extend(obs.passed)
            steps += len(obs.passed)
        else:
            # A disc blocked on its circuit backs off and tries again (walk.follow).
            obs = await follow(robot, 1) or obs
        steps += 1
        if not alarmed and alarm is not None:
            others = [m for m in obs.markers if m != mine]
            if alarm(others) and (confirm is None or await confirm(others)):
                alarmed = True
        if mine in obs.markers:
            break
        views.append(obs.bitangents)
        if steps >= limit:
            log.warning("robot %d: starting marker not found after %d vertices", robot.id, steps)
            return Circuit(steps, views, alarmed, complete=False)
    await robot.pick_marker("start")
    return Circuit(steps, views, alarmed)
