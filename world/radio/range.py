"""A radio with a range (the frontier baseline's, docs/baselines.md): a message reaches every
robot still in the run within ``comm_range`` of the sender at that instant, moving or not,
whatever stands between them -- a plain radio link, as Burgard et al.'s coordinated exploration
assumes, not the paper's rendezvous (Sec 2) or line of sight (Sec 5.1).

Positions come from the motion model. Without a range the radio reaches across the map, so the
clock may release only events tied at the earliest time; with one, the lookahead is
:class:`~circumnav.world.motion.places.ReachBound` with that reach.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Iterable
from typing import Any

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import TIES_ONLY, InfluenceBound
from circumnav.world.motion.places import ReachBound
from circumnav.world.radio.base import RadioWorld
from circumnav.world.robots import RobotState

Position = Callable[[RobotState, float], tuple[float, float]]


class RangeRadio:
    """Robots within ``comm_range`` of the sender hear it (``None``: every robot)."""

    name = "range"

    def __init__(self, position: Position, comm_range: float | None = None):
        if comm_range is not None and not (comm_range > 0 and math.isfinite(comm_range)):
            raise ValueError("comm_range must be a positive number or None")
        self._position = position
        self.comm_range = comm_range

    def _near(self, a: RobotState, b: RobotState, t: float) -> bool:
        if self.comm_range is None:
            return True
        ax, ay = self._position(a, t)
        bx, by = self._position(b, t)
        return math.hypot(ax - bx, ay - by) <= self.comm_range

    def audience(
        self, sender: RobotState, world: RadioWorld, among: Collection[int] | None = None
    ) -> Iterable[int]:
        """Live robots within range of the sender now, in id order (only ``among``, the
        addressees, when given)."""
        t = sender.local_time
        robots = world.robots
        ids = sorted(robots) if among is None else sorted(r for r in among if r in robots)
        return [
            rid
            for rid in ids
            if rid != sender.id and robots[rid].live and self._near(sender, robots[rid], t)
        ]

    def place(self, sender: RobotState) -> Any:
        """Where the sender is as it speaks."""
        return self._position(sender, sender.local_time)

    def hears(self, world: RadioWorld, place: Any, rid: int, t: float) -> bool:
        """``rid`` is still in the run and, where it is at time ``t``, within range of
        ``place``."""
        target = world.robots[rid]
        if not target.live:
            return False
        if self.comm_range is None:
            return True
        x, y = self._position(target, t)
        return math.hypot(x - place[0], y - place[1]) <= self.comm_range

    def transmit(
        self, world: RadioWorld, sender: RobotState, rid: int, message: m.Delivered, t: float
    ) -> None:
        """At once: radio waves are fast."""
        world.deliver(rid, message, t)

    def arrange(
        self, world: RadioWorld, rid: int, inbox: list[m.Delivered], t: float
    ) -> list[m.Delivered]:
        """In the order the messages arrived."""
        return inbox

    def influence_bound(self, motion: InfluenceBound) -> InfluenceBound:
        """The motion model's reach bound, widened by the range (no range: ties only)."""
        if self.comm_range is None or not isinstance(motion, ReachBound):
            return TIES_ONLY
        return ReachBound(motion.places, motion.speed, motion.reach + self.comm_range)
