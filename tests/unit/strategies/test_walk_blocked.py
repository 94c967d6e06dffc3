"""walk.execute when a disc's boundary walk is blocked part-way: the position it reports is
where the steps that were made took it, so the way on is planned from the right vertex.

A fake robot (no oracle needed: this is the bookkeeping of one route) refuses its n-th
boundary step as ``blocked`` every time it is tried."""

from __future__ import annotations

import asyncio

import pytest

from circumnav.agents.robot import ActionRefused
from circumnav.agents.strategies.route import ROOT, Follow
from circumnav.agents.strategies.walk import BLOCKED_RETRIES, Blocked, Position, execute


class _Robot:
    id = 0
    observation = None
    body = object()  # a disc: only discs are blocked (a point's walk is one chained action)

    def __init__(self, blocked_step: int):
        self.blocked_step = blocked_step
        self.steps = 0
        self.refusals = 0

    async def follow_boundary(self) -> object:
        if self.steps == self.blocked_step:
            self.refusals += 1
            raise ActionRefused("blocked", "no progress for a long time")
        self.steps += 1
        return object()


@pytest.mark.parametrize(
    "start,count,to,blocked,expect",
    [
        (2, 3, 1, 1, 3),  # size 4, wraps past 0: blocked after one step, at 3
        (2, 3, 1, 2, 0),  # ... after two steps, at 0 (wrapped)
        (0, 3, 3, 2, 2),  # no wrap: after two steps, at 2
        (1, 2, 3, 0, 1),  # blocked at once: where it was
    ],
)
def test_offset_after_a_blocked_walk(start, count, to, blocked, expect) -> None:
    robot = _Robot(blocked)
    pos = Position(ROOT, start)
    with pytest.raises(Blocked) as info:
        asyncio.run(execute(robot, [Follow(count, to)], pos))  # type: ignore[arg-type]
    assert info.value.done == blocked
    assert robot.refusals == 1 + BLOCKED_RETRIES
    assert pos.offset == expect


def test_other_refusals_are_not_retried() -> None:
    class Lost(_Robot):
        async def follow_boundary(self) -> object:
            self.refusals += 1
            raise ActionRefused("crashed", "gone")

    robot = Lost(0)
    with pytest.raises(ActionRefused):
        asyncio.run(execute(robot, [Follow(2, 2)], Position(ROOT, 0)))  # type: ignore[arg-type]
    assert robot.refusals == 1
