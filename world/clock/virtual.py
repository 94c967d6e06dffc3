"""The virtual clock: discrete-event time with a barrier (the default; reproducible).

Time advances only when every live robot is blocked on a request; commands are then applied in
the fixed order (time, robot id, seq) and the next batch of events is released. Robot
computation takes no virtual time, so the run is the same whatever the machine's speed or the
process scheduling -- trio's mock clock, which jumps to the next deadline when every task is
blocked, is the same idea.
"""

from __future__ import annotations

from typing import Any

from circumnav.protocol import messages as m
from circumnav.world.clock.base import Clock
from circumnav.world.clock.lookahead import InfluenceBound
from circumnav.world.clock.scheduler import Scheduler
from circumnav.world.core import WorldCore
from circumnav.world.robots import Phase


class VirtualClock(Clock):
    """Waits for the barrier: no live robot may still be computing its next command."""

    def __init__(self, core: WorldCore, scheduler: Scheduler, bound: InfluenceBound):
        super().__init__(core, scheduler, bound)
        self._now = 0.0
        # Robots whose next command the barrier waits for; a set, so that the barrier test is
        # O(1) on every message.
        self.computing: set[int] = {
            r.id for r in core.robots.values() if r.phase is Phase.COMPUTING
        }

    def _ready(self) -> bool:
        return not self.computing

    def _horizon(self) -> float | None:
        return None

    def _stamp(self, robot: int) -> None:
        self.core.robots[robot].phase = Phase.BLOCKED
        self.computing.discard(robot)

    def _released(self, replies: list[m.Reply]) -> None:
        computing = self.computing
        for reply in replies:
            if not isinstance(reply.result, m.Finished):
                computing.add(reply.robot)

    def step(self) -> list[m.Reply]:
        replies = super().step()
        if replies:
            self._now = max(self._now, max(r.time for r in replies))
        return replies

    def crash(self, robot: int) -> None:
        self.computing.discard(robot)
        super().crash(robot)

    def now(self) -> float:
        return self._now

    def awaited(self) -> list[int]:
        return sorted(self.computing)

    def metrics(self) -> dict[str, Any]:
        return {"batches": self.batches}
