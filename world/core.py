"""The rules of the world: what each action does, when it completes, what a robot then senses.

:class:`WorldCore` holds the truth -- robots' real vertices, markers, inboxes -- and knows
nothing of transports, wall clocks or event heaps. A clock (:mod:`circumnav.world.clock`) decides
*when* commands are applied and events completed; this module decides *what* they mean (Sec 2,
3.2, 4.1). How robots move is the motion model's (:mod:`circumnav.world.motion`), who hears a
message the radio's (:mod:`circumnav.world.radio`).

An action is *applied* at the robot's own virtual time and becomes its pending action, due after
the path length divided by the speed (moves), at once (markers, messages, observing, finishing,
refusals), or when a message or a timeout arrives (waits). *Completing* it produces the robot's
reply. Observations are built at completion, after every arrival of the same batch has been
accounted for, so robots that meet at a vertex see each other symmetrically.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from circumnav.protocol import messages as m
from circumnav.world.environment import BOUNDARY, Environment
from circumnav.world.motion.base import MotionModel, Refusal
from circumnav.world.motion.point import PointMotion
from circumnav.world.radio.base import Radio
from circumnav.world.radio.rendezvous import RendezvousRadio
from circumnav.world.robots import Pending, Phase, RobotState
from circumnav.world.targets.ledger import TargetLedger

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


def _fitting(inbox: list[m.Delivered]) -> int:
    """How many of ``inbox`` one reply carries: at most ``MAX_MESSAGES_DATA`` bytes, at least 1."""
    total = 0
    for i, d in enumerate(inbox):
        total += len(d.data)
        if total > m.MAX_MESSAGES_DATA and i:
            return i
    return len(inbox)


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
        motion: MotionModel | None = None,
        radio: Radio | None = None,
        on_visit: Callable[[int], None] | None = None,
        targets: TargetLedger | None = None,
    ):
        if n_robots < 1:
            raise ValueError("a run needs at least one robot")
        if not speed > 0 or not math.isfinite(speed):
            raise ValueError("speed must be a positive number")
        self.env = env
        self.speed = speed
        self.distinguishable = distinguishable
        self.motion: MotionModel = motion if motion is not None else PointMotion(env, speed)
        self.radio: Radio = radio if radio is not None else RendezvousRadio()
        start = env.start_vertex
        self.robots: dict[int, RobotState] = {
            i: RobotState(id=i, vertex=start, path=[(0.0, start)]) for i in range(n_robots)
        }
        self.at_vertex: dict[int, set[int]] = {start: set(self.robots)}
        #: Robots neither finished nor crashed, and robots finished (kept as counts: O(1) checks).
        self.n_live = n_robots
        self.n_finished = 0
        self.markers: dict[int, list[m.MarkerView]] = {}
        self.counters = Counters()
        self._token = 0
        #: Called as ``on_wake(robot, pending)`` when a pending action's due time changes (a
        #: waiting robot got a message): the clock schedules it.
        self.on_wake: Callable[[int, Pending], None] | None = None
        #: Called as ``on_fault(robot, record, vtime)`` for every fault injected on purpose.
        self.on_fault: Callable[[int, dict[str, Any], float], None] | None = None
        self._on_visit = on_visit
        #: The run's targets, if it is a search (docs/baselines.md); ``None``: no targets.
        self.targets = targets
        # Obstacle identities ("colours", Sec 3) are a seeded permutation, so a strategy cannot
        # exploit the map file's obstacle order.
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0xC010]))
        self._colours = [int(c) for c in rng.permutation(env.n_obstacles)]
        self._views: dict[int, tuple[m.BitangentView, ...]] = {}
        n = env.n_obstacles
        self._walked: list[set[int]] = [set() for _ in range(n)]
        # An obstacle is circumnavigated when every boundary step along it has been walked:
        # for points its vertices; for discs the stations whose steps follow its grown
        # boundary (several obstacles may share a step where their grown versions overlap).
        steps = getattr(env, "obstacle_steps", None)
        self._steps_of = getattr(env, "step_obstacles", None)
        self._sizes = [
            len(steps(i)) if steps is not None else len(env.obstacle_vertices(i)) for i in range(n)
        ]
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
            targets=() if self.targets is None else self._targets_seen(robot, v),
        )

    def _targets_seen(self, robot: RobotState, v: int) -> tuple[m.TargetView, ...]:
        ledger = self.targets
        if ledger is None:
            return ()
        env = self.env
        x, y = env.position(v)
        nx, ny = env.position(env.next_vertex(v))
        t = robot.pending.due if robot.pending is not None else robot.local_time
        reference = math.atan2(ny - y, nx - x)  # the outgoing boundary edge, as for bitangents
        return ledger.sense(robot.id, (x, y), t or 0.0, reference, place=v)

    # ------------------------------------------------------------------ applying actions

    def apply(self, robot_id: int, seq: int, action: m.Action) -> Pending:
        """Apply ``action`` of ``robot_id`` at the robot's own virtual time.

        Returns the robot's new pending action; its ``due`` is when it completes (``None``: a
        wait that only a message can end). An illegal action is answered with a refusal, due at
        once, and changes nothing.
        """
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
        except Refusal as refusal:
            self.counters.refused += 1
            self.counters.refusals[refusal.code] = self.counters.refusals.get(refusal.code, 0) + 1
            log.info("robot %d seq %d refused: %s", robot_id, seq, refusal)
            pending.result = m.Refused(refusal.code, refusal.reason)
            pending.due = t
            pending.length = 0.0
        return pending

    def _apply(self, robot: RobotState, p: Pending, action: m.Action, t: float) -> None:
        v = robot.vertex
        if isinstance(action, m.Observe):
            return
        if self.motion.handles(action):
            self.motion.depart(robot, p, action, t)
            if not isinstance(p.result, m.Done):  # a declaration (disc steering) is no move
                self._leave(robot)
                robot.moving = True
            return
        if isinstance(action, m.PlaceMarker):
            self._place(robot, action.kind, v)
            p.result = m.Done()
        elif isinstance(action, m.PickMarker):
            self._pick(robot, action.kind, action.owner, v)
            p.result = m.Done()
        elif isinstance(action, m.Send):
            if len(action.data) > m.MAX_MESSAGE:
                raise Refusal(
                    "too_large", f"{len(action.data)} bytes of data; at most {m.MAX_MESSAGE}"
                )
            self._send(robot, action, t)
            p.result = m.Done()
        elif isinstance(action, m.Wait):
            if not robot.inbox:  # with messages waiting it completes now, with them
                p.due = None if action.timeout is None else t + action.timeout
                self._rest(robot, t, action.timeout)
        elif isinstance(action, m.Finish):
            robot.finish_time = t
            self._leave(robot)
            self._rest(robot, t, None)
            p.result = m.Finished()
        elif isinstance(action, m.Declare) and self.targets is not None:
            self.targets.declare(robot.id, action.targets, t, self._crashed)
            p.result = m.Done()
        else:
            raise Refusal("unknown_action", type(action).__name__)

    def _rest(self, robot: RobotState, t: float, timeout: float | None) -> None:
        # A body that stops for a while may make room (disc robots step off the boundary).
        rest = getattr(self.motion, "rest", None)
        if rest is not None:
            rest(robot, t, timeout)

    def wake(self, robot_id: int, t: float, result: m.Result | None = None) -> None:
        """Make ``robot_id``'s open-ended pending action (a disc move between control steps)
        due at ``t``, with ``result`` if it is already known; the clock schedules it."""
        p = self.robots[robot_id].pending
        if p is None or p.due is not None:
            return
        self._token += 1
        p.token = self._token
        p.due = t
        p.result = result
        if self.on_wake is not None:
            self.on_wake(robot_id, p)

    def _leave(self, robot: RobotState) -> None:
        here = self.at_vertex.get(robot.vertex)
        if here is not None:
            here.discard(robot.id)

    def _place(self, robot: RobotState, kind: str, v: int) -> None:
        if kind == "start":
            if robot.start_marker_at is not None:
                raise Refusal("marker_in_use", "the starting marker is already placed")
            robot.start_marker_at = v
        self.markers.setdefault(v, []).append(m.MarkerView(kind, robot.id))  # type: ignore[arg-type]

    def _pick(self, robot: RobotState, kind: str, owner: int, v: int) -> None:
        if kind == "start" and owner != robot.id:
            raise Refusal("not_yours", f"robot {robot.id} cannot pick robot {owner}'s start marker")
        here = self.markers.get(v, [])
        view = m.MarkerView(kind, owner)  # type: ignore[arg-type]
        if view not in here:
            raise Refusal("no_marker", f"no {kind} marker of robot {owner} here")
        here.remove(view)
        if not here:
            del self.markers[v]
        if kind == "start":
            robot.start_marker_at = None

    # ------------------------------------------------------------------ messages

    def _send(self, robot: RobotState, action: m.Send, t: float) -> None:
        self.counters.sent += 1
        radio = self.radio
        audience = list(radio.audience(robot, self, action.to))
        if action.to is not None:
            wanted = set(action.to)
            hearing = [r for r in audience if r in wanted]
            self.counters.dropped += len(wanted - set(hearing) - {robot.id})
            audience = hearing
        delivered = m.Delivered(robot.id, action.data)
        for rid in audience:
            radio.transmit(self, robot, rid, delivered, t)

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
            if self.on_wake is not None:
                self.on_wake(rid, p)

    def lose(self, rid: int, message: m.Delivered) -> None:
        """A message to ``rid`` never arrived (a radio fault): count it as dropped."""
        self.counters.dropped += 1

    def report_fault(self, robot: int, record: dict[str, Any], t: float) -> None:
        """Pass a fault injected on purpose to whoever records them."""
        if self.on_fault is not None:
            self.on_fault(robot, record, t)

    # ------------------------------------------------------------------ completing actions

    def complete(self, robot_ids: Iterable[int]) -> list[m.Reply]:
        """Complete the pending actions of ``robot_ids``; return their replies in that order."""
        ids = list(robot_ids)
        # Arrivals first, all of them, so that robots meeting at a vertex see each other.
        for rid in ids:
            robot = self.robots[rid]
            p = robot.pending
            assert p is not None
            if robot.moving and p.result is None:
                self._arrive(robot, p)
        return [self._reply(self.robots[rid]) for rid in ids]

    def _reply(self, robot: RobotState) -> m.Reply:
        p = robot.pending
        assert p is not None and p.due is not None
        result = p.result
        if result is None:
            if isinstance(p.action, m.Wait):
                inbox = self.radio.arrange(self, robot.id, robot.inbox, p.due)
                n = _fitting(inbox)
                result = m.Messages(tuple(inbox[:n]), timed_out=not inbox)
                robot.inbox = inbox[n:]  # the rest comes with the next wait, at this time
            else:
                sense = getattr(self.motion, "sense", None)  # bodies with a sensor of their own
                result = sense(robot, p) if sense is not None else self.observation(robot, p.length)
        robot.local_time = p.due
        robot.pending = None
        p.token = -1  # any entry left for it in a schedule is stale now
        if isinstance(result, m.Finished):
            robot.phase = Phase.FINISHED
            self.n_live -= 1
            self.n_finished += 1
        else:
            robot.phase = Phase.COMPUTING
        return m.Reply(robot.id, p.seq, p.due, result)

    def _arrive(self, robot: RobotState, p: Pending) -> None:
        robot.moving = False
        arrival = self.motion.arrive(robot, p)
        self.at_vertex.setdefault(arrival.vertex, set()).add(robot.id)
        if arrival.bitangent is not None:
            self.bitangents_traveled.add(arrival.bitangent)
        if arrival.edge_from is not None:
            self._walk(arrival.edge_from, p.due or 0.0)
        self._visit(arrival.vertex)

    def _walk(self, origin: int, t: float) -> None:
        if self._steps_of is None:
            self._walk_one(self.env.obstacle_of(origin), origin, t)
            return
        for obstacle in sorted(self._steps_of(origin)):
            self._walk_one(obstacle, origin, t)

    def _walk_one(self, obstacle: int, origin: int, t: float) -> None:
        if obstacle == BOUNDARY or self._sizes[obstacle] == 0:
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

    # ------------------------------------------------------------------ leaving the run

    def crash(self, robot_id: int, t: float | None = None) -> None:
        """Take a robot out of the run: it no longer acts, is seen or hears (its markers stay)."""
        robot = self.robots[robot_id]
        if not robot.live:
            return
        self._leave(robot)
        if robot.pending is not None:
            robot.pending.token = -1  # its scheduled completion is void
        robot.pending = None
        robot.moving = False
        robot.phase = Phase.CRASHED
        self.n_live -= 1
        robot.finish_time = t if t is not None else robot.local_time

    def _crashed(self) -> set[int]:
        return {r.id for r in self.robots.values() if r.phase is Phase.CRASHED}

    @property
    def mission_over(self) -> bool:
        """A search with ``stop_when_found`` whose team knows every target: the run ends."""
        return self.targets is not None and self.targets.mission_over_at is not None

    # ------------------------------------------------------------------ summaries

    @property
    def live_robots(self) -> list[int]:
        """Ids of robots that are neither finished nor crashed."""
        return [r.id for r in self.robots.values() if r.live]

    def obstacle_progress(self) -> tuple[int, int]:
        """(obstacles circumnavigated, obstacles)."""
        return len(self.circumnavigated_at), self.env.n_obstacles
