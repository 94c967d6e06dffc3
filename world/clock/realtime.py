"""The realtime clock: virtual time is wall seconds since the start times a scale factor.

There is no barrier: a command is applied when it arrives, at the wall clock's "now", and events
are released as the wall clock reaches them. It is for live demos and true asynchrony; a run is
not reproducible from its seed, but it replays from its recording
(:mod:`circumnav.deploy.replay`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from circumnav.world.clock.base import Clock
from circumnav.world.clock.lookahead import TIES_ONLY
from circumnav.world.clock.scheduler import Scheduler
from circumnav.world.core import WorldCore


class RealtimeClock(Clock):
    """Waits for the wall clock; each instant is released when the wall clock reaches it."""

    def __init__(
        self,
        core: WorldCore,
        scheduler: Scheduler,
        scale: float = 1.0,
        wall: Callable[[], float] = time.monotonic,
    ):
        # Events are released as their instant comes, so only ties go together.
        super().__init__(core, scheduler, TIES_ONLY)
        if not scale > 0 or not math.isfinite(scale):
            raise ValueError("the realtime scale must be a positive number")
        self.scale = scale
        self._wall = wall
        self._t0: float | None = None

    def start(self) -> None:
        """Start the clock at virtual time 0 (the first command starts it too)."""
        if self._t0 is None:
            self._t0 = self._wall()

    def now(self) -> float:
        if self._t0 is None:
            return 0.0
        return (self._wall() - self._t0) * self.scale

    def _ready(self) -> bool:
        return True

    def _horizon(self) -> float | None:
        return self.now()

    def _stamp(self, robot: int) -> None:
        self.start()
        state = self.core.robots[robot]
        # The command happens now, never before the robot's previous reply. "Now" is taken on
        # the nanosecond grid the recording stores times on, so that a replay can apply the
        # command at exactly this time (circumnav.deploy.replay).
        now = round(self.now() * 1e9) / 1e9
        state.local_time = max(state.local_time, now)
        if self.on_deadline is not None:
            self.on_deadline()  # the command will schedule an event: the waiter must look again

    @property
    def records_chains(self) -> bool:
        return True

    def _chain_buffered(self) -> None:
        # As for a command (_stamp): the steps will schedule events, maybe before the deadline
        # the waiter sleeps to (a chained scout stood at a vertex until the next status tick).
        if self.on_deadline is not None:
            self.on_deadline()

    def wall_delay(self) -> float | None:
        t = self.scheduler.next_time()
        if t is None:
            return None
        return max(0.0, (t - self.now()) / self.scale)
