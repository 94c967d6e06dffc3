"""When commands are applied and events released: the virtual clock and the realtime clock.

Like simpy's core and its realtime subclass, the two clocks share the world's rules
(:class:`~circumnav.world.core.WorldCore`) and differ only in how they wait.

* :class:`VirtualClock` (the default) is a discrete-event scheduler with a barrier: time advances
  only when every live robot is blocked on a request. Commands are then applied in the fixed order
  (time, robot id, seq) and the next batch of events is released. Robot computation takes no
  virtual time, and the run is the same whatever the machine's speed or the process scheduling.
* :class:`RealtimeClock` paces virtual time to the wall clock times a scale factor, with no
  barrier: commands are applied when they arrive. It is for live demos and true asynchrony.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from circumnav.protocol import messages as m
from circumnav.world.core import WorldCore
from circumnav.world.lookahead import travel_times
from circumnav.world.robots import Phase


class Clock:
    """Base class: buffers nothing, releases nothing. Subclasses decide the timing."""

    #: True if the clock itself needs a wall-clock timer (see :meth:`wall_delay`).
    timed = False

    def __init__(self, core: WorldCore):
        self.core = core

    def submit(self, robot: int, seq: int, action: m.Action) -> None:
        """A new command from ``robot`` (exactly once per seq)."""
        raise NotImplementedError

    def step(self) -> list[m.Reply]:
        """Release whatever can be released now; return the replies to send."""
        raise NotImplementedError

    def wall_delay(self) -> float | None:
        """Seconds until :meth:`step` has something to do by itself; ``None``: only on input."""
        return None

    def now(self) -> float:
        """The current virtual time, as far as this clock can tell."""
        raise NotImplementedError

    def crash(self, robot: int) -> None:
        """Take ``robot`` out of the run (its process died or it was crashed on purpose)."""
        self.core.crash(robot, self.now())

    def stalled(self) -> bool:
        """The run cannot go on by itself: no event or timed world event will ever come, and
        every live robot waits without a timeout."""
        core = self.core
        if core.n_live == 0 or core.next_due() is not None or core.next_timed() is not None:
            return False
        for r in core.robots.values():
            if not r.live:
                continue
            p = r.pending
            if p is None or not isinstance(p.action, m.Wait) or p.due is not None:
                return False
        return True


class VirtualClock(Clock):
    """Discrete-event time with a barrier and conservative lookahead (see :mod:`.lookahead`)."""

    def __init__(self, core: WorldCore, lookahead: float | None = None):
        super().__init__(core)
        #: Shortest travel times between vertices: the per-pair lookahead (``None``: uniform).
        self.distances = travel_times(core.env, core.speed) if lookahead is None else None
        if lookahead is None:
            lookahead = core.env.min_edge_length() / core.speed
        # A lookahead of zero is always safe: only events tied at the earliest time go together.
        self.lookahead = max(0.0, lookahead)
        self._buffer: list[tuple[float, int, int, m.Action]] = []
        self._now = 0.0
        self.batches = 0
        # Robots whose next command the barrier waits for; kept as a set so that the barrier
        # test is O(1) on every message.
        self.computing: set[int] = {
            r.id for r in core.robots.values() if r.phase is Phase.COMPUTING
        }
        #: Called with the robot id just before each buffered command is applied (recording).
        self.on_apply: Callable[[int], None] | None = None

    def submit(self, robot: int, seq: int, action: m.Action) -> None:
        state = self.core.robots[robot]
        state.phase = Phase.BLOCKED
        self.computing.discard(robot)
        self._buffer.append((state.local_time, robot, seq, action))

    def crash(self, robot: int) -> None:
        self.computing.discard(robot)
        self._buffer = [c for c in self._buffer if c[1] != robot]
        super().crash(robot)

    def barrier_reached(self) -> bool:
        """True when no live robot is still computing its next command."""
        return not self.computing

    def step(self) -> list[m.Reply]:
        if not self.barrier_reached():
            return []
        core = self.core
        if self._buffer:
            self._buffer.sort(key=lambda c: (c[0], c[1], c[2]))
            for _, robot, seq, action in self._buffer:
                if core.robots[robot].live:
                    if self.on_apply is not None:
                        self.on_apply(robot)
                    core.apply(robot, seq, action)
            self._buffer.clear()
        # Timed world events (delayed messages, crashes) come before the robots' events due at
        # the same time or later; the batch then stops short of the next timed event.
        replies: list[m.Reply] = []
        while True:
            timed = core.next_timed()
            due = core.next_due()
            if timed is None or (due is not None and timed > due):
                break
            replies.extend(core.run_timed(timed))
        if self.distances is not None:
            batch = core.pop_batch_by_distance(self.distances, before=core.next_timed())
        else:
            batch = core.pop_batch(self.lookahead, before=core.next_timed())
        if batch:
            self.batches += 1
            released = core.release(batch)
            for reply in released:
                if not isinstance(reply.result, m.Finished):
                    self.computing.add(reply.robot)
            replies.extend(released)
        if not replies:
            return []
        self._now = max(self._now, max(r.time for r in replies))
        return replies

    def stalled(self) -> bool:
        """Every live robot waits for a message that nobody can send: the run cannot go on."""
        return (
            self.barrier_reached()
            and not self._buffer
            and self.core.next_due() is None
            and self.core.next_timed() is None
            and self.core.n_live > 0
        )

    def now(self) -> float:
        return self._now


class RealtimeClock(Clock):
    """Virtual time = wall seconds since start x ``scale``; commands apply on arrival."""

    timed = True

    def __init__(
        self, core: WorldCore, scale: float = 1.0, wall: Callable[[], float] = time.monotonic
    ):
        super().__init__(core)
        if not scale > 0:
            raise ValueError("the realtime scale must be positive")
        self.scale = scale
        self._wall = wall
        self._t0: float | None = None

    def start(self) -> None:
        """Start the clock at virtual time 0."""
        self._t0 = self._wall()

    def now(self) -> float:
        if self._t0 is None:
            return 0.0
        return (self._wall() - self._t0) * self.scale

    def submit(self, robot: int, seq: int, action: m.Action) -> None:
        if self._t0 is None:
            self.start()
        state = self.core.robots[robot]
        # The command happens now, never before the robot's previous reply. "Now" is taken on
        # the nanosecond grid the recording stores times on, so that a replay can apply the
        # command at exactly this time (circumnav.deploy.replay).
        now = round(self.now() * 1e9) / 1e9
        state.local_time = max(state.local_time, now)
        self.core.apply(robot, seq, action)

    def step(self) -> list[m.Reply]:
        core = self.core
        replies: list[m.Reply] = []
        while True:
            now = self.now()
            timed = core.next_timed()
            due = core.next_due()
            if timed is not None and timed <= now and (due is None or timed <= due):
                replies.extend(core.run_timed(timed))
                continue
            until = now if timed is None or timed > now else math.nextafter(timed, -math.inf)
            batch = core.pop_batch(0.0, until=until)
            if not batch:
                return replies
            replies.extend(core.release(batch))

    def wall_delay(self) -> float | None:
        times = [t for t in (self.core.next_due(), self.core.next_timed()) if t is not None]
        if not times:
            return None
        return max(0.0, (min(times) - self.now()) / self.scale)
