"""What both clocks share: buffering commands, applying them, releasing batches of events.

Like simpy's core and its realtime subclass, the two clocks differ only in how they wait:

* :class:`~circumnav.world.clock.virtual.VirtualClock` waits for a barrier -- every live robot
  blocked on a request -- and then lets time jump to the next events;
* :class:`~circumnav.world.clock.realtime.RealtimeClock` waits for the wall clock, and never
  for a robot.

Everything else is here: commands are buffered, applied in the fixed order (time, robot, seq),
world events run, and the events the declared :class:`InfluenceBound` allows are released
together.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from circumnav.protocol import messages as m
from circumnav.world import chains
from circumnav.world.clock.lookahead import InfluenceBound
from circumnav.world.clock.scheduler import Scheduler
from circumnav.world.core import WorldCore
from circumnav.world.robots import Phase


class Clock:
    """Drives a :class:`WorldCore` through a :class:`Scheduler`; subclasses decide the waiting."""

    def __init__(self, core: WorldCore, scheduler: Scheduler, bound: InfluenceBound):
        self.core = core
        self.scheduler = scheduler
        self.bound = bound
        self.batches = 0
        #: Boundary-chain steps buffered here (actions without a command or reply of their own).
        self.chained = 0
        self._buffer: list[tuple[float, int, int, m.Action]] = []
        #: Called with the robot id just before each buffered command is applied (recording).
        self.on_apply: Callable[[int], None] | None = None
        #: Called when the clock has a new wall-clock deadline (see :meth:`wall_delay`).
        self.on_deadline: Callable[[], None] | None = None
        #: The replies of the latest :meth:`step` that are not to be sent (by ``id``): a robot's
        #: boundary chain went on instead (see :meth:`_chained`).
        self.silent: set[int] = set()
        core.on_wake = self._schedule

    # ------------------------------------------------------------------ waiting (subclasses)

    def _ready(self) -> bool:
        """May events be released now?"""
        raise NotImplementedError

    def _horizon(self) -> float | None:
        """Release nothing due after this virtual time (``None``: no limit)."""
        raise NotImplementedError

    def _stamp(self, robot: int) -> None:
        """Fix the virtual time a command of ``robot`` that just arrived happens at."""

    def now(self) -> float:
        """The current virtual time, as far as this clock can tell."""
        raise NotImplementedError

    def start(self) -> None:
        """The run starts (the robots may act from now on)."""

    def wall_delay(self) -> float | None:
        """Wall seconds until :meth:`step` has something to do by itself; ``None``: only when a
        command arrives."""
        return None

    @property
    def records_chains(self) -> bool:
        """The recording must say when each step of a boundary chain was released (it cannot
        be recomputed: the realtime clock's); the virtual clock's are."""
        return False

    def awaited(self) -> list[int]:
        """Robots whose next command the clock is waiting for (their replies may be re-sent)."""
        return []

    def metrics(self) -> dict[str, Any]:
        """The clock's own measures for ``metrics.json``."""
        return {}

    # ------------------------------------------------------------------ input

    def submit(self, robot: int, seq: int, action: m.Action) -> None:
        """A new command from ``robot`` (exactly once per seq)."""
        self._stamp(robot)
        state = self.core.robots[robot]
        chains.start(state, seq, action)
        self._buffer.append((state.local_time, robot, seq, action))

    def crash(self, robot: int) -> None:
        """Take ``robot`` out of the run (its process died, or it was declared lost)."""
        self._buffer = [c for c in self._buffer if c[1] != robot]
        self.core.crash(robot, self.now())

    # ------------------------------------------------------------------ output

    def step(self) -> list[m.Reply]:
        """Release whatever can be released now; return the replies, in order. Those in
        :attr:`silent` are not sent (boundary chains); the others are."""
        replies: list[m.Reply] = []
        self.silent.clear()
        while self._ready():
            self._apply_buffered()
            horizon = self._horizon()
            ran = self.scheduler.run_world_events(until=horizon)
            batch = self.scheduler.pop_batch(self.bound, until=horizon)
            if not ran and not batch:
                break
            replies.extend(ran)
            if batch:
                self.batches += 1
                released = self.core.complete(batch)
                if self._chained(released):
                    self._released([r for r in released if id(r) not in self.silent])
                else:
                    self._released(released)
                replies.extend(released)
        return replies

    def _chained(self, replies: list[m.Reply]) -> bool:
        """Go on with the boundary chains of ``replies``' robots (true if any went on): each such
        reply, in place, becomes the chain's end (what it passed) or goes into :attr:`silent`,
        and the next step is buffered at its arrival's time, as if the robot had sent it at
        once (no wall-clock stamp: a replay of the recording applies it at the same time)."""
        robots = self.core.robots
        went_on = False
        for i, reply in enumerate(replies):
            robot = robots[reply.robot]
            if robot.chain is None:
                continue
            answer = chains.advance(robot, reply)
            if answer is not None:
                replies[i] = answer
                continue
            went_on = True
            self.silent.add(id(reply))
            robot.phase = Phase.BLOCKED
            self._buffer.append((robot.local_time, robot.id, reply.seq, chains.STEP))
            self.chained += 1
        if went_on:
            self._chain_buffered()
        return went_on

    def _chain_buffered(self) -> None:
        """Hook: boundary-chain steps were buffered (they will schedule events)."""

    def _released(self, replies: list[m.Reply]) -> None:
        """Hook: the robots of ``replies`` have their answers."""

    def _apply_buffered(self) -> None:
        buffer = self._buffer
        if not buffer:
            return
        buffer.sort(key=lambda c: (c[0], c[1], c[2]))
        core = self.core
        for _, robot, seq, action in buffer:
            if core.robots[robot].live:
                if self.on_apply is not None:
                    self.on_apply(robot)
                self._schedule(robot, core.apply(robot, seq, action))
        buffer.clear()

    def _schedule(self, robot: int, pending: Any) -> None:
        if pending.due is not None:
            self.scheduler.robot_event(robot, pending)

    def stalled(self) -> bool:
        """The run cannot go on by itself: nothing is buffered or scheduled and every live robot
        waits, without a timeout, for a message nobody can send."""
        core = self.core
        if core.n_live == 0 or self._buffer or not self.scheduler.empty():
            return False
        for r in core.robots.values():
            if r.live:
                p = r.pending
                if p is None or not isinstance(p.action, m.Wait) or p.due is not None:
                    return False
        return True
