"""One event heap for the whole world, with one deterministic key (simpy's core is the model).

Two kinds of entries share the heap:

* **robot events** -- the completion of a robot's pending action (an arrival, the end of a wait,
  the answer to a zero-duration action), keyed ``(time, 1, robot, seq, token)``;
* **world events** -- things the world does by itself at a virtual time (a delayed radio message
  arriving, a robot crashing on schedule), keyed ``(time, 0, order)`` and carried out by a
  callback that returns the replies it produces.

At equal times world events come first (priority 0), so a robot due at the instant it crashes
crashes. A robot event whose pending action has since been replaced (a wait woken early by a
message) or cleared (a crash) is stale: its token no longer matches, and it is dropped when met.

Batch selection asks an :class:`~circumnav.world.clock.lookahead.InfluenceBound` which of the
robot events due before the next world event may be released together.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import InfluenceBound
from circumnav.world.robots import Pending

#: A world event's action: called with its due time, returns the replies it produces.
WorldAction = Callable[[float], list[m.Reply]]

_WORLD = 0
_ROBOT = 1


def _current(entry: tuple[Any, ...]) -> bool:
    """A robot entry still stands for its robot's pending action; world entries always do."""
    return entry[1] == _WORLD or entry[5].token == entry[4]


class Scheduler:
    """The pending events of a run, in ``(time, priority, ...)`` order."""

    def __init__(self) -> None:
        self._heap: list[tuple[Any, ...]] = []
        self._order = 0

    # ------------------------------------------------------------------ adding

    def robot_event(self, robot: int, pending: Pending) -> None:
        """Schedule the completion of ``robot``'s ``pending`` action at ``pending.due``."""
        assert pending.due is not None
        heapq.heappush(
            self._heap, (pending.due, _ROBOT, robot, pending.seq, pending.token, pending)
        )

    def at(self, t: float, action: WorldAction) -> None:
        """Schedule a world event: ``action(t)`` runs at virtual time ``t``."""
        self._order += 1
        heapq.heappush(self._heap, (t, _WORLD, self._order, 0, 0, action))

    # ------------------------------------------------------------------ looking

    def _clean(self) -> tuple[Any, ...] | None:
        heap = self._heap
        while heap:
            if _current(heap[0]):
                return heap[0]
            heapq.heappop(heap)
        return None

    def next_time(self) -> float | None:
        """Virtual time of the earliest live event of either kind (``None``: nothing pending)."""
        top = self._clean()
        return None if top is None else float(top[0])

    def empty(self) -> bool:
        """Nothing is pending: no robot event and no world event will ever come."""
        return self._clean() is None

    # ------------------------------------------------------------------ taking

    def run_world_events(self, until: float | None = None) -> list[m.Reply]:
        """Carry out the world events due before the earliest robot event (and at or before
        ``until``), in order; return their replies. Events they schedule are honoured."""
        replies: list[m.Reply] = []
        while True:
            top = self._clean()
            if top is None or top[1] != _WORLD or (until is not None and top[0] > until):
                return replies
            heapq.heappop(self._heap)
            replies.extend(top[5](top[0]))

    def pop_batch(self, bound: InfluenceBound, until: float | None = None) -> list[int]:
        """Pop the robot events that no earlier event can influence in time, in time order.

        Only robot events before the next world event are candidates (a world event may change
        what they see), and with ``until`` only those due at or before it. The earliest robot
        event is always taken if it is a candidate.
        """
        top = self._clean()
        if top is None or top[1] == _WORLD or (until is not None and top[0] > until):
            return []
        horizon = bound.horizon(float(top[0]))
        if math.isinf(horizon):
            candidates, rest = self._scan_all(until)
        else:
            candidates, rest = self._scan_window(horizon, until)
        chosen: list[int] = []
        if candidates:
            times = np.array([e[0] for e in candidates], dtype=np.float64)
            places = np.array([e[5].vertex for e in candidates], dtype=np.int64)
            ok = bound.releasable(times, places).tolist()
            for entry, free in zip(candidates, ok, strict=True):
                if free:
                    chosen.append(entry[2])
                else:
                    rest.append(entry)
        if math.isinf(horizon):
            heapq.heapify(rest)
            self._heap = rest
        else:
            for entry in rest:
                heapq.heappush(self._heap, entry)
        return chosen

    def _scan_all(self, until: float | None) -> tuple[list[Any], list[Any]]:
        """Every live robot event before the first world event: (sorted candidates, the rest).

        The whole heap is filtered and sorted in one go (C speed) rather than popped entry by
        entry; stale entries are dropped here. The caller rebuilds the heap from the rest.
        """
        live: list[Any] = []
        before = math.inf  # the first world event's time
        for e in self._heap:
            if e[1] == _WORLD:
                live.append(e)
                before = min(before, e[0])
            elif e[5].token == e[4]:  # _current, inline: this runs over every pending event
                live.append(e)
        cap = math.inf if until is None else until
        candidates: list[Any] = []
        rest: list[Any] = []
        for e in live:
            if e[1] == _ROBOT and e[0] < before and e[0] <= cap:
                candidates.append(e)
            else:
                rest.append(e)
        candidates.sort()
        return candidates, rest

    def _scan_window(self, horizon: float, until: float | None) -> tuple[list[Any], list[Any]]:
        """Robot events popped in heap order while they lie in ``[t0, horizon)`` (or tie with
        ``t0``), before any world event and not after ``until``; the caller pushes back the
        rest."""
        heap = self._heap
        t0 = heap[0][0]
        out: list[Any] = []
        while heap:
            e = heap[0]
            due = e[0]
            if e[1] == _WORLD or not (due < horizon or due == t0):
                break
            if until is not None and due > until:
                break
            heapq.heappop(heap)
            if _current(e):
                out.append(e)
        return out, []
