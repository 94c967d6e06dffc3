"""The rules of the world: what each action does, when it completes, what a robot then senses.

:class:`WorldCore` holds the truth -- robots' real vertices, markers, the pending events -- and
knows nothing of transports or wall clocks. A clock (:mod:`circumnav.world.clock`) decides *when*
commands are applied and events released; this module decides *what* they mean (Sec 2, 3.2, 4.1).

An action is *applied* at the robot's own virtual time and creates one pending event: its
completion, due after the path length divided by the speed (moves), at once (markers, messages,
observing, finishing, refusals), or when a message or a timeout arrives (waits). *Releasing* an
event produces the robot's reply. Observations are built when released, after every arrival of the
same instant has been accounted for, so robots that meet at a vertex see each other symmetrically.
"""

from __future__ import annotations

import heapq
import logging
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from circumnav.protocol import messages as m
from circumnav.world.environment import BOUNDARY, Environment
from circumnav.world.faults import FaultPlan, RadioFaults
from circumnav.world.lookahead import releasable
from circumnav.world.radio import Radio, RendezvousRadio
from circumnav.world.robots import Pending, Phase, RobotState

log = logging.getLogger(__name__)


@dataclass
class Counters:
    """Running totals the metrics are made of."""

    actions: int = 0
    refused: int = 0
    sent: int = 0
    delivered: int = 0
    dropped: int = 0
    refusals: dict[str, int] = field(default_factory=dict)


def _is_current(p: Pending | None, entry: tuple[float, int, int, int]) -> bool:
    """An event heap entry still stands for its robot's pending action (not superseded)."""
    return p is not None and p.token == entry[3]


class WorldCore:
    """The oracle's model of the run: the environment plus every robot's true state."""

    def __init__(
        self,
        env: Environment,
        n_robots: int,
        *,
        distinguishable: bool,
        speed: float = 1.0,
        seed: int = 0,
        radio: Radio | None = None,
        on_visit: Callable[[int], None] | None = None,
        faults: FaultPlan | None = None,
    ):
        if n_robots < 1:
            raise ValueError("a run needs at least one robot")
        if not speed > 0 or not math.isfinite(speed):
            raise ValueError("speed must be a positive number")
        self.env = env
        self.speed = speed
        self.distinguishable = distinguishable
        start = env.start_vertex
        self.robots: dict[int, RobotState] = {
            i: RobotState(id=i, vertex=start, path=[(0.0, start)]) for i in range(n_robots)
        }
        self.at_vertex: dict[int, set[int]] = {start: set(self.robots)}
        #: Robots neither finished nor crashed, and robots finished (kept as counts: O(1) checks).
        self.n_live = n_robots
        self.n_finished = 0
        self.markers: dict[int, list[m.MarkerView]] = {}
        self.radio: Radio = radio if radio is not None else RendezvousRadio(self.at_vertex)
        self.counters = Counters()
        self._events: list[tuple[float, int, int, int]] = []
        self._token = 0
        #: Faults: the radio's, and timed world events (delayed deliveries, crashes at time T),
        #: kept apart from the robots' own events: (time, order, kind, data).
        self.radio_faults = (
            RadioFaults(faults, seed) if faults is not None and faults.radio_active else None
        )
        self._timed: list[tuple[float, int, str, Any]] = []
        self._timed_order = 0
        for rid, at in faults.crashes if faults is not None else ():
            if rid in self.robots:
                self._schedule(at, "crash", rid)
        #: (robot, virtual time) of every crash carried out from the fault plan.
        self.crashed_on_schedule: list[tuple[int, float]] = []
        #: Called as ``on_fault(robot, record, vtime)`` for every fault the world injects.
        self.on_fault: Callable[[int, dict[str, Any], float], None] | None = None
        self._on_visit = on_visit
        # Obstacle identities ("colours", Sec 3) are a seeded permutation, so a strategy cannot
        # exploit the map file's obstacle order.
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0xC010]))
        self._colours = [int(c) for c in rng.permutation(env.n_obstacles)]
        self._views: dict[int, tuple[m.BitangentView, ...]] = {}
        n = env.n_obstacles
        self._walked: list[set[int]] = [set() for _ in range(n)]
        self._sizes = [len(env.obstacle_vertices(i)) for i in range(n)]
        self.circumnavigated_at: dict[int, float] = {}
        self.bitangents_traveled: set[tuple[int, int]] = set()
        self.visited: set[int] = set()
        self._visit(start)

    # ------------------------------------------------------------------ sensing

    def colour(self, obstacle: int) -> int:
        """The identity a distinguishable-obstacle sensor reports for ``obstacle``."""
        return len(self._colours) if obstacle == BOUNDARY else self._colours[obstacle]

    def _bitangent_views(self, v: int) -> tuple[m.BitangentView, ...]:
        views = self._views.get(v)
        if views is None:
            env = self.env
            views = tuple(
                m.BitangentView(
                    b.rank,
                    b.angle,
                    self.colour(env.obstacle_of(b.target)) if self.distinguishable else None,
                )
                for b in env.bitangents_at(v)
            )
            self._views[v] = views
        return views

    def observation(self, robot: RobotState, traveled: float = 0.0) -> m.Observation:
        """What ``robot`` senses where it stands: local, abstract, no coordinates (Sec 2)."""
        v = robot.vertex
        here = self.at_vertex.get(v)
        if here:
            ordered = sorted(here)  # C speed: everyone may stand at the start vertex
            if robot.id in here:
                ordered.remove(robot.id)
            others: tuple[int, ...] = tuple(ordered)
        else:
            others = ()
        return m.Observation(
            bitangents=self._bitangent_views(v),
            markers=tuple(self.markers.get(v, ())),
            robots=others,
            colour=self.colour(self.env.obstacle_of(v)) if self.distinguishable else None,
            arrival_rank=robot.arrival_rank,
            traveled=traveled,
            convex=self.env.is_convex(v),
        )

    # ------------------------------------------------------------------ applying actions

    def apply(self, robot_id: int, seq: int, action: m.Action) -> None:
        """Apply ``action`` of ``robot_id`` at the robot's own virtual time; schedule its reply."""
        robot = self.robots[robot_id]
        t = robot.local_time
        self.counters.actions += 1
        robot.actions += 1
        self._token += 1
        pending = Pending(seq=seq, action=action, due=t, vertex=robot.vertex, token=self._token)
        robot.pending = pending
        robot.phase = Phase.BLOCKED
        try:
            self._apply(robot, pending, action, t)
        except _Refusal as refusal:
            self.counters.refused += 1
            self.counters.refusals[refusal.code] = self.counters.refusals.get(refusal.code, 0) + 1
            log.info("robot %d seq %d refused: %s", robot_id, seq, refusal)
            pending.result = m.Refused(refusal.code, refusal.reason)
            pending.due = t
            pending.length = 0.0
        if pending.due is not None:
            heapq.heappush(self._events, (pending.due, robot_id, seq, pending.token))

    def _apply(self, robot: RobotState, p: Pending, action: m.Action, t: float) -> None:
        v = robot.vertex
        if isinstance(action, (m.Observe,)):
            return
        if isinstance(action, m.FollowBoundary):
            self._depart(robot, p, self.env.next_vertex(v), self.env.edge_length(v), t)
            return
        if isinstance(action, m.TravelBitangent):
            bts = self.env.bitangents_at(v)
            if action.rank >= len(bts):
                raise _Refusal("no_bitangent", f"rank {action.rank} of {len(bts)} at this vertex")
            b = bts[action.rank]
            self._depart(robot, p, b.target, b.length, t)
            p.bitangent_target = True
            return
        if isinstance(action, m.PlaceMarker):
            self._place(robot, action.kind, v)
            p.result = m.Done()
            return
        if isinstance(action, m.PickMarker):
            self._pick(robot, action.kind, action.owner, v)
            p.result = m.Done()
            return
        if isinstance(action, m.Send):
            self._send(robot, action, t)
            p.result = m.Done()
            return
        if isinstance(action, m.Wait):
            if robot.inbox:
                return  # completes now with what is already waiting
            p.due = None if action.timeout is None else t + action.timeout
            return
        if isinstance(action, m.Finish):
            robot.finish_time = t
            self._leave(robot)
            p.result = m.Finished()
            return
        raise _Refusal("unknown_action", type(action).__name__)

    def _depart(self, robot: RobotState, p: Pending, target: int, length: float, t: float) -> None:
        p.origin = robot.vertex
        p.vertex = target
        p.length = length
        p.due = t + length / self.speed
        self._leave(robot)
        robot.moving = True

    def _leave(self, robot: RobotState) -> None:
        here = self.at_vertex.get(robot.vertex)
        if here is not None:
            here.discard(robot.id)

    def _place(self, robot: RobotState, kind: str, v: int) -> None:
        if kind == "start":
            if robot.start_marker_at is not None:
                raise _Refusal("marker_in_use", "the starting marker is already placed")
            robot.start_marker_at = v
        self.markers.setdefault(v, []).append(m.MarkerView(kind, robot.id))  # type: ignore[arg-type]

    def _pick(self, robot: RobotState, kind: str, owner: int, v: int) -> None:
        if kind == "start" and owner != robot.id:
            raise _Refusal(
                "not_yours", f"robot {robot.id} cannot pick robot {owner}'s start marker"
            )
        here = self.markers.get(v, [])
        view = m.MarkerView(kind, owner)  # type: ignore[arg-type]
        if view not in here:
            raise _Refusal("no_marker", f"no {kind} marker of robot {owner} here")
        here.remove(view)
        if not here:
            del self.markers[v]
        if kind == "start":
            robot.start_marker_at = None

    def _send(self, robot: RobotState, action: m.Send, t: float) -> None:
        self.counters.sent += 1
        audience = list(self.radio.audience(robot, self.robots))
        if action.to is not None:
            wanted = set(action.to)
            hearing = [r for r in audience if r in wanted]
            self.counters.dropped += len(wanted - set(hearing) - {robot.id})
            audience = hearing
        delivered = m.Delivered(robot.id, action.data)
        faults = self.radio_faults
        for rid in audience:
            if faults is None:
                self.deliver(rid, delivered, t)
                continue
            copies = faults.fates()
            if not copies:
                self.counters.dropped += 1
                self._fault(robot.id, {"fault": "radio-loss", "sender": robot.id, "to": rid}, t)
            for i, delay in enumerate(copies):
                if i:
                    self._fault(
                        robot.id, {"fault": "radio-duplicate", "sender": robot.id, "to": rid}, t
                    )
                if delay > 0:
                    self._fault(
                        robot.id,
                        {"fault": "radio-delay", "sender": robot.id, "to": rid, "delay": delay},
                        t,
                    )
                    self._schedule(t + delay, "deliver", (rid, delivered, robot.vertex))
                else:
                    faults.counts.delivered += 1
                    self.deliver(rid, delivered, t)

    def deliver(self, rid: int, message: m.Delivered, t: float) -> None:
        """Put ``message`` into robot ``rid``'s inbox at time ``t``; wake it if it is waiting."""
        target = self.robots[rid]
        target.inbox.append(message)
        self.counters.delivered += 1
        p = target.pending
        if p is not None and isinstance(p.action, m.Wait) and (p.due is None or p.due > t):
            self._token += 1
            p.token = self._token
            p.due = max(t, target.local_time)
            heapq.heappush(self._events, (p.due, rid, p.seq, p.token))

    # ------------------------------------------------------------------ releasing events

    def next_due(self) -> float | None:
        """Virtual time of the earliest live event, or ``None`` if nothing is scheduled."""
        events = self._events
        while events:
            entry = events[0]
            if _is_current(self.robots[entry[1]].pending, entry):
                return entry[0]
            heapq.heappop(events)
        return None

    def pop_batch_by_distance(self, dist: Any, before: float | None = None) -> list[int]:
        """Pop every event that no earlier event can influence in time (see :mod:`.lookahead`);
        with ``before``, only events due strictly before that time (a timed world event)."""
        robots = self.robots
        # The whole heap is examined anyway, so it is filtered and sorted in one go (C speed)
        # instead of popped and pushed back entry by entry; stale entries are dropped here.
        live = [e for e in self._events if _is_current(robots[e[1]].pending, e)]
        valid = sorted(e for e in live if before is None or e[0] < before)
        kept = [e for e in live if before is not None and e[0] >= before]
        chosen: list[int] = []
        if valid:
            times = np.array([e[0] for e in valid], dtype=np.float64)
            verts = np.array([robots[e[1]].pending.vertex for e in valid], dtype=np.int64)  # type: ignore[union-attr]
            ok = releasable(times, verts, dist)
            for entry, free in zip(valid, ok.tolist(), strict=True):
                if free:
                    chosen.append(entry[1])
                else:
                    kept.append(entry)
        heapq.heapify(kept)
        self._events = kept
        return chosen

    def pop_batch(
        self, lookahead: float, until: float | None = None, before: float | None = None
    ) -> list[int]:
        """Pop the events that can be released together without changing the outcome.

        The earliest event at time ``t0`` is always taken. Events up to ``t0 + lookahead``
        (exclusive) are taken too, but at each vertex only those tied at the earliest time there.
        With ``lookahead`` the shortest travel time, no robot released here can reach another
        released event's vertex before that event happens, so their replies are independent --
        conservative parallel discrete-event simulation. ``until`` (realtime mode) caps the time
        (inclusive), ``before`` too (exclusive: a timed world event is due then).
        """
        if before is not None:
            cap = math.nextafter(before, -math.inf)
            until = cap if until is None else min(until, cap)
        t0 = self.next_due()
        if t0 is None or (until is not None and t0 > until):
            return []
        end = t0 + lookahead
        chosen: list[int] = []
        deferred: list[tuple[float, int, int, int]] = []
        first_at: dict[int, float] = {}
        events = self._events
        while events:
            due, rid, seq, token = events[0]
            if not (due < end or due == t0) or (until is not None and due > until):
                break
            entry = heapq.heappop(events)
            p = self.robots[rid].pending
            if p is None or not _is_current(p, entry):  # (p is None also narrows the type)
                continue
            first = first_at.setdefault(p.vertex, due)
            if due == first:
                chosen.append(rid)
            else:
                deferred.append((due, rid, seq, token))
        for entry in deferred:
            heapq.heappush(events, entry)
        return chosen

    def release(self, robot_ids: Iterable[int]) -> list[m.Reply]:
        """Complete the pending events of ``robot_ids``; return their replies in the same order."""
        ids = list(robot_ids)
        # Arrivals first, all of them, so that robots meeting at a vertex see each other.
        for rid in ids:
            robot = self.robots[rid]
            p = robot.pending
            assert p is not None
            if robot.moving and p.result is None:
                self._arrive(robot, p)
        replies = []
        for rid in ids:
            robot = self.robots[rid]
            p = robot.pending
            assert p is not None and p.due is not None
            result = p.result
            if result is None:
                if isinstance(p.action, m.Wait):
                    inbox = robot.inbox
                    if self.radio_faults is not None and len(inbox) > 1:
                        shuffled = self.radio_faults.reorder(inbox)
                        if shuffled is not inbox:
                            self._fault(rid, {"fault": "radio-reorder", "robot": rid}, p.due)
                            inbox = shuffled
                    result = m.Messages(tuple(inbox), timed_out=not inbox)
                    robot.inbox.clear()
                else:
                    result = self.observation(robot, traveled=p.length)
            robot.local_time = p.due
            robot.pending = None
            if isinstance(result, m.Finished):
                robot.phase = Phase.FINISHED
                self.n_live -= 1
                self.n_finished += 1
            else:
                robot.phase = Phase.COMPUTING
            replies.append(m.Reply(rid, p.seq, p.due, result))
        return replies

    def _arrive(self, robot: RobotState, p: Pending) -> None:
        env = self.env
        robot.moving = False
        robot.vertex = p.vertex
        robot.distance += p.length
        due = p.due or 0.0
        robot.path.append((due, p.vertex))
        robot.moves.append((due - p.length / self.speed, due, p.length))
        self.at_vertex.setdefault(p.vertex, set()).add(robot.id)
        if p.bitangent_target:
            robot.arrival_rank = env.rank_back(p.origin, p.vertex)
            a, b = sorted((p.origin, p.vertex))
            self.bitangents_traveled.add((a, b))
        else:
            robot.arrival_rank = None
            self._walk(p.origin, p.due or 0.0)
        self._visit(p.vertex)

    def _walk(self, origin: int, t: float) -> None:
        obstacle = self.env.obstacle_of(origin)
        if obstacle == BOUNDARY:
            return
        walked = self._walked[obstacle]
        if len(walked) < self._sizes[obstacle]:
            walked.add(origin)
            if len(walked) == self._sizes[obstacle]:
                self.circumnavigated_at[obstacle] = t

    def _visit(self, v: int) -> None:
        if v not in self.visited:
            self.visited.add(v)
            if self._on_visit is not None:
                self._on_visit(v)

    # ------------------------------------------------------------------ faults

    def _fault(self, robot: int, record: dict[str, Any], t: float) -> None:
        if self.on_fault is not None:
            self.on_fault(robot, record, t)

    def _schedule(self, t: float, kind: str, data: Any) -> None:
        self._timed_order += 1
        heapq.heappush(self._timed, (t, self._timed_order, kind, data))

    def next_timed(self) -> float | None:
        """Virtual time of the earliest timed world event (a delayed message, a crash)."""
        return self._timed[0][0] if self._timed else None

    def run_timed(self, t: float) -> list[m.Reply]:
        """Carry out every timed world event due at or before ``t``, in order.

        A delayed message reaches its addressee only if it still stands at the rendezvous
        vertex where the message was sent (point robots hear only there); otherwise it is lost.
        A crash takes the robot out and answers its pending command with a refusal, so that its
        process learns it is out of the run; those replies are returned.
        """
        replies: list[m.Reply] = []
        while self._timed and self._timed[0][0] <= t:
            due, _order, kind, data = heapq.heappop(self._timed)
            if kind == "deliver":
                rid, message, vertex = data
                target = self.robots[rid]
                if target.present and target.vertex == vertex:
                    if self.radio_faults is not None:
                        self.radio_faults.counts.delivered += 1
                    self.deliver(rid, message, due)
                else:
                    self.counters.dropped += 1
                    if self.radio_faults is not None:
                        self.radio_faults.counts.late += 1
                    self._fault(
                        message.sender,
                        {"fault": "radio-late", "sender": message.sender, "to": rid},
                        due,
                    )
            elif kind == "crash":
                robot = self.robots[data]
                if not robot.live:
                    continue
                pending = robot.pending
                when = max(due, robot.local_time)
                self._fault(data, {"fault": "crash", "robot": data, "at": due}, when)
                self.crashed_on_schedule.append((data, when))
                self.crash(data, when)
                robot.local_time = when
                if pending is not None:
                    replies.append(
                        m.Reply(
                            data,
                            pending.seq,
                            when,
                            m.Refused("crashed", f"robot {data} crashed at {due:g}"),
                        )
                    )
        return replies

    def crash(self, robot_id: int, t: float | None = None) -> None:
        """Take a robot out of the run: it no longer acts, is seen or hears (its markers stay)."""
        robot = self.robots[robot_id]
        if not robot.live:
            return
        self._leave(robot)
        robot.pending = None
        robot.moving = False
        robot.phase = Phase.CRASHED
        self.n_live -= 1
        robot.finish_time = t if t is not None else robot.local_time

    # ------------------------------------------------------------------ summaries

    @property
    def live_robots(self) -> list[int]:
        """Ids of robots that are neither finished nor crashed."""
        return [r.id for r in self.robots.values() if r.live]

    def obstacle_progress(self) -> tuple[int, int]:
        """(obstacles circumnavigated, obstacles)."""
        return len(self.circumnavigated_at), self.env.n_obstacles


class _Refusal(Exception):
    def __init__(self, code: str, reason: str):
        self.code = code
        self.reason = reason
        super().__init__(f"{code}: {reason}")
