"""Disc robots moving in continuous time, integrated in control steps (Sec 5.1, 6.3).

:class:`DiscMotion` is the :class:`~circumnav.world.motion.base.MotionModel` of discs of radius R
over a :class:`~circumnav.world.geometry.cspace.environment.DiscEnvironment`. A move is a list of
legs (:mod:`.legs`): contact curves followed at the robot's speed, free segments where the robot
steers. Every control step ``dt`` a world event (the *tick*) integrates every moving body over
the step just ended, enforces non-penetration (:mod:`.resolve`), measures (:mod:`.measure`) and
then, for each robot in a move:

* the move is complete: the robot's reply (the observation at the new vertex) is due now;
* it is on a free leg and another robot is within its declared attention: it is sent a
  :class:`~circumnav.protocol.messages.Steer` and answers with a
  :class:`~circumnav.protocol.messages.Velocity` for the next step;
* otherwise it keeps its declared preferred velocity, and nothing is sent.

So motion starts and ends on the grid of control-step times, and the robots that steer in one
step are released together (the clock's ``TIES_ONLY`` bound). A robot that stops for a while
(waits, finishes) walks off the boundary to a slot (:mod:`.field`); a move starting there first
walks back to the station.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import TIES_ONLY, InfluenceBound
from circumnav.world.geometry.cspace.curves import Arc
from circumnav.world.motion.base import Arrival, Refusal
from circumnav.world.motion.disc.bodies import Body
from circumnav.world.motion.disc.field import TEAM_SIGHT_VISITS, Lanes, NoRoom, SlotField
from circumnav.world.motion.disc.frames import Frames
from circumnav.world.motion.disc.legs import path_legs, traversed, walk_legs
from circumnav.world.motion.disc.measure import Measure
from circumnav.world.motion.disc.sensing import Nearby, build_steer
from circumnav.world.motion.disc.stepper import Stepper
from circumnav.world.motion.disc.walls import Walls
from circumnav.world.robots import Pending, Phase, RobotState

Point = tuple[float, float]

#: A move that makes no progress for this long (virtual s) is given up: refused as "blocked".
JAM_SECONDS = 120.0
#: ... and after this long, if it is off its free leg and the line to the point it steers
#: for crosses a wall (it was pushed round the wrong side of an obstacle: pursuit drives it
#: into the wall, and it would only wait for the rule above).
WALLED_SECONDS = 10.0
#: A walk to a slot blocked this long (virtual s) is planned again round the others.
REPLAN_SECONDS = 1.0
#: ... at most this many times for one rest; then it stands where it got to.
MAX_REPLANS = 10
#: A robot that finds no slot for this long (virtual s) stays where it stands.
REST_SEARCH_SECONDS = 30.0
#: Centre distance of neighbours in the start formation, in R: above 4 R two neighbours leave a
#: lane for a third disc, so robots further out can walk through to the station.
START_PITCH = 5.0
#: Waits shorter than this do not send the robot to a slot (acknowledgement windows).
REST_MIN_WAIT = 1.0


class DiscMotion:
    """Disc bodies of radius ``env.radius`` at ``max_speed``, stepped every ``control_step``."""

    def __init__(
        self,
        env: Any,
        *,
        robots: int,
        max_speed: float,
        control_step: float,
        seed: int,
    ):
        self.env = env
        self.radius = float(env.radius)
        self.max_speed = max_speed
        self.dt = control_step
        self.walls = Walls(env.layout)
        self.field = SlotField(env.layout, self.radius, self.radius, robots)
        self.frames = Frames(seed, robots)
        self.measure = Measure(self.radius)
        self.bodies: dict[int, Body] = {}
        self.steps = 0
        self.steer_requests = 0
        self.jams = 0
        self.replans = 0
        self._core: Any = None
        self._scheduler: Any = None
        self._ticking = False
        self._stepper = Stepper(self)
        self.nearby = Nearby(self.walls)
        self._place_start(robots)

    # ------------------------------------------------------------------ set-up

    def _station(self, v: int) -> tuple[Point, Point]:
        """Station ``v``'s centre and the outward direction there."""
        p = self.env.position(v)
        q = self.env.layout.points[self.env.touched_vertex(v)]
        dx, dy = p[0] - float(q[0]), p[1] - float(q[1])
        n = math.hypot(dx, dy) or 1.0
        return p, (dx / n, dy / n)

    def _place_start(self, robots: int) -> None:
        start = self.env.start_vertex
        station, normal = self._station(start)
        try:
            slots = self._formation(station, normal, robots)
        except NoRoom as e:
            from circumnav.protocol.errors import UserError

            raise UserError(
                f"the start has no room for {robots} discs of radius {self.radius:g} ({e})"
            ) from None
        for rid, (slot, walk) in enumerate(slots):
            body = Body(rid, slot[0], slot[1], slot=slot, walk=walk, reached=len(walk))
            body.trace.append((0.0, slot[0], slot[1]))  # where its trajectory begins
            self.bodies[rid] = body

    def _formation(
        self, station: Point, normal: Point, robots: int
    ) -> list[tuple[Point, list[Point]]]:
        """The start formation in sight of the station and of each other, else in sight of
        the station, else anywhere (a narrow start may not fit the team in sight)."""
        for sight in (2, 1):
            try:
                return self.field.start_formation(
                    station, normal, robots, START_PITCH * self.radius, sight
                )
            except NoRoom:
                continue
        return self.field.start_formation(station, normal, robots, START_PITCH * self.radius, 0)

    def bind(self, core: Any, scheduler: Any) -> None:
        """Attach the world's rules (for waking robots) and the event heap (for ticks)."""
        self._core = core
        self._scheduler = scheduler

    def _taken(self, rid: int, soft: bool = False) -> list[Point]:
        """Where the others stand (their slots if they have one); with ``soft``, only those
        that would not step aside for a robot walking to its slot (see :meth:`_soft`)."""
        out = []
        for b in self.bodies.values():
            if b.rid == rid or (soft and self._soft(b)):
                continue
            out.append(b.slot if b.slot is not None and (b.aside or not b.moving) else b.pos)
        return out

    @staticmethod
    def _soft(b: Body) -> bool:
        """``b`` steps aside for a robot walking to its slot: it stands without a slot, or
        waits its turn on a free leg (give_way.py)."""
        if b.moving:
            return b.held and b.current_free()
        return not b.aside and b.slot is None

    def _lanes(self, rid: int) -> Lanes:
        """The ways out of everyone else who stands at a slot (its walk back to its station)
        or queues to leave (the rest of its walk back): a new slot keeps off them."""
        pts: list[list[Point]] = []
        for b in self.bodies.values():
            if b.rid == rid:
                continue
            if b.slot is not None and not b.moving:
                station = self._station(self._core.robots[b.rid].vertex)[0]
                pts.append([station, *b.walk[: max(b.reached, len(b.walk) if b.aside else 0)]])
            elif b.moving and b.leg < b.returning:
                pts.append([b.pos, *(lg.curve.end for lg in b.legs[b.leg : b.returning])])
        a = [p for line in pts for p in line[:-1]]
        z = [p for line in pts for p in line[1:]]
        return (
            np.asarray(a, dtype=np.float64).reshape(-1, 2),
            np.asarray(z, dtype=np.float64).reshape(-1, 2),
        )

    def _team_at(self, rid: int, vertex: int, station: Point) -> np.ndarray:
        """The station and where the others waiting at ``vertex`` stand (or will): a slot
        must see them all, or the line-of-sight radio would not carry the team's messages
        (slots round a corner left the whole team waiting for reports it never heard)."""
        pts = [station]
        for b in self.bodies.values():
            if b.rid == rid or b.moving or self._core.robots[b.rid].vertex != vertex:
                continue
            pts.append(b.slot if b.slot is not None else b.pos)
        return np.asarray(pts, dtype=np.float64)

    # ------------------------------------------------------------------ MotionModel

    def handles(self, action: m.Action) -> bool:
        return isinstance(action, (m.FollowBoundary, m.TravelBitangent, m.Steering, m.Velocity))

    def depart(self, robot: RobotState, pending: Pending, action: m.Action, t: float) -> None:
        body = self.bodies[robot.id]
        if isinstance(action, m.Steering):
            body.attention = float(action.attention)
            pending.result = m.Done()
            return
        if isinstance(action, m.Velocity):
            self._velocity(body, pending, action)
            return
        if isinstance(action, m.FollowBoundary) and (action.count > 1 or action.until_marker):
            # A disc's move is steered in between (Steer, Velocity: commands of their own), so
            # it follows the boundary one vertex per action (world/chains.py is for points).
            raise Refusal("unsupported", "a disc follows the boundary one vertex per action")
        self._start_move(robot, body, pending, action, t)

    def _velocity(self, body: Body, pending: Pending, action: m.Velocity) -> None:
        if not body.owes:
            raise Refusal("not_steering", "no velocity was asked for")
        v = self.frames.to_world(body.rid, (action.vx, action.vy))
        speed = math.hypot(v[0], v[1])
        if speed > self.max_speed:  # the body cannot go faster, whatever it is told
            v = (v[0] * self.max_speed / speed, v[1] * self.max_speed / speed)
        body.steer = v
        body.owes = False
        pending.vertex = body.target
        pending.due = None

    def _start_move(
        self, robot: RobotState, body: Body, pending: Pending, action: m.Action, t: float
    ) -> None:
        env = self.env
        v = robot.vertex
        if isinstance(action, m.TravelBitangent):
            bts = env.bitangents_at(v)
            if action.rank >= len(bts):
                raise Refusal("no_bitangent", f"rank {action.rank} of {len(bts)} at this vertex")
            target = bts[action.rank].target
            path = env.bitangent_path(v, action.rank)
            body.bitangent = True
        else:
            target = env.next_vertex(v)
            path = env.boundary_path(v)
            body.bitangent = False
        station, _ = self._station(v)
        back = [*list(reversed(body.walk[: body.reached])), station]
        legs = walk_legs(body.pos, back) if body.pos != station else []
        body.returning = len(legs)
        legs += path_legs(path, bitangent=body.bitangent)
        body.legs, body.leg, body.s, body.on_path = legs, 0, 0.0, True
        body.moving, body.aside, body.wants_rest, body.held = True, False, False, False
        body.slot, body.walk, body.reached = None, [], 0
        body.origin, body.target = v, target
        body.depart_time = t
        body.travelled = 0.0
        body.nominal = sum(leg.curve.length for leg in legs)
        body.progress_time = t
        body.best = -1.0
        body.steer, body.owes = None, False
        body.give_dir = None
        pending.origin = v
        pending.vertex = target
        pending.bitangent_target = body.bitangent
        pending.due = None
        k = self._grid(t)
        body.start_k = k
        if not legs:
            body.legs = []
        on_grid = abs(k * self.dt - t) <= 1e-9 * max(1.0, t)
        if on_grid and legs and self._wants_steer(body, k):
            pending.result = self._steer(body)
            pending.due = t
        self._ensure_tick(k)

    def arrive(self, robot: RobotState, pending: Pending) -> Arrival:
        body = self.bodies[robot.id]
        body.moving = False
        body.legs = []
        body.vx = body.vy = 0.0
        robot.vertex = body.target
        robot.distance += body.travelled
        pending.length = body.travelled
        due = pending.due or 0.0
        robot.path.append((due, body.target))
        robot.moves.append((body.depart_time, due, body.travelled))
        if body.bitangent:
            robot.arrival_rank = self.env.rank_back(body.origin, body.target)
            a, b = sorted((body.origin, body.target))
            return Arrival(body.target, None, (a, b))
        robot.arrival_rank = None
        return Arrival(body.target, body.origin, None)

    def rest(self, robot: RobotState, t: float, timeout: float | None) -> None:
        """``robot`` stops for a while at its vertex: its body walks to a slot off the
        boundary (Sec 6.3 item 3), unless it stands at one already."""
        if timeout is not None and timeout < REST_MIN_WAIT:
            return
        body = self.bodies[robot.id]
        if body.moving or body.aside or body.slot is not None:
            return
        body.wants_rest, body.rest_since = True, t
        self._ensure_tick(self._grid(t))
        self._try_rest(body, robot.vertex, t)

    def _try_rest(self, body: Body, vertex: int, t: float) -> None:
        station, normal = self._station(vertex)
        # The walk may pass those who step aside for it (a crowd waiting for its turn round
        # the station left the robot that had just arrived standing on it, for good).
        taken = self._taken(body.rid, soft=True)
        soft = [b.pos for b in self.bodies.values() if b.rid != body.rid and self._soft(b)]
        lanes = self._lanes(body.rid)
        tries: list[dict[str, Any]] = [
            # In sight of the whole team if that can be had nearby, else of the station.
            {"see": self._team_at(body.rid, vertex, station), "budget": TEAM_SIGHT_VISITS},
            {"see": np.asarray([station], dtype=np.float64)},
            {"relaxed": True},
        ]
        for extra in tries:
            try:
                slot, walk = self.field.find_slot(
                    station, normal, taken, lanes=lanes, through=soft, **extra
                )
                break
            except NoRoom:
                continue
        else:
            return  # it stands in the way for now; the tick tries again every second
        body.wants_rest = False
        body.give_dir = None
        body.slot, body.walk, body.reached = slot, walk, 0
        body.legs = walk_legs(body.pos, walk)
        body.leg, body.s, body.on_path = 0, 0.0, True
        body.aside = bool(body.legs)
        body.replans = 0
        body.start_k = self._grid(t)
        body.progress_time = t
        body.best = -1.0
        if body.aside:
            self._ensure_tick(body.start_k)

    def _replan(self, body: Body, t: float) -> None:
        """A walk to a slot that is blocked (someone stands or follows the boundary in its way)
        is planned again from where the body is, round every other body: a robot making room
        must not itself block the way."""
        others = [b.pos for b in self.bodies.values() if b.rid != body.rid]
        station, normal = self._station(self._core.robots[body.rid].vertex)
        try:
            slot, walk = self.field.find_slot(
                station,
                normal,
                self._taken(body.rid),
                start=body.pos,
                avoid=others,
                lanes=self._lanes(body.rid),
                see=np.asarray([station], dtype=np.float64),
            )
        except NoRoom:
            body.progress_time = t  # try again later
            return
        self.replans += 1
        body.slot, body.walk = slot, walk
        body.legs = walk_legs(body.pos, walk)
        body.leg, body.s, body.on_path, body.reached = 0, 0.0, True, 0
        body.progress_time, body.best = t, -1.0
        body.aside = bool(body.legs)

    def position(self, robot: RobotState, t: float) -> tuple[float, float]:
        return self.bodies[robot.id].pos

    def influence_bound(self) -> InfluenceBound:
        return TIES_ONLY

    # ------------------------------------------------------------------ ticking

    def _grid(self, t: float) -> int:
        return math.ceil(t / self.dt - 1e-9)

    def _ensure_tick(self, k: int) -> None:
        if not self._ticking and self._scheduler is not None:
            self._ticking = True
            self._scheduler.at(max(k, 0) * self.dt + self.dt * 0.0, self._tick)

    def _tick(self, t: float) -> list[m.Reply]:
        k = round(t / self.dt)
        self.steps += 1
        self._stepper.step(k, t)
        self.nearby.moved()
        self._events(k, t)
        if any(b.moving or b.aside or b.wants_rest for b in self.bodies.values()):
            self._scheduler.at((k + 1) * self.dt, self._tick)
        else:
            self._ticking = False
        return []

    def _events(self, k: int, t: float) -> None:
        core = self._core
        # Everyone who may be asked whether it steers, at once (see Nearby).
        self.nearby.prepare(
            [
                b
                for b in self.bodies.values()
                if b.moving
                and b.start_k <= k
                and b.current_free()
                and b.attention > 0.0
                and not b.held
            ],
            self.bodies,
        )
        for rid in sorted(self.bodies):
            body = self.bodies[rid]
            if body.wants_rest and k % 10 == 0:
                robot = core.robots[rid]
                p = robot.pending
                waiting = p is not None and isinstance(p.action, m.Wait)
                if body.moving or not (waiting or robot.phase is Phase.FINISHED):
                    body.wants_rest = False
                elif t - body.rest_since > REST_SEARCH_SECONDS:
                    # No slot for this long: it stays where it stands, and the control steps
                    # stop (a run whose robots all wait must be seen to stall, not tick on).
                    body.wants_rest = False
                else:
                    self._try_rest(body, robot.vertex, t)
            if body.aside and t - body.progress_time > REPLAN_SECONDS:
                body.replans += 1
                if body.replans > MAX_REPLANS:
                    self.jams += 1  # it stands where it got to
                    body.aside, body.legs = False, []
                else:
                    self._replan(body, t)
            if not body.moving or body.start_k > k:
                continue
            robot = core.robots[rid]
            if self.crashed(rid):
                body.moving = body.aside = False
                continue
            p = robot.pending
            if p is None or p.due is not None:
                continue  # still computing (realtime clock): it stands this step
            if self._done(body):
                core.wake(rid, t)
            elif t - body.progress_time > JAM_SECONDS or (
                t - body.progress_time > WALLED_SECONDS and self._walled(body)
            ):
                self.jams += 1
                import logging

                near = [
                    (o.rid, round(o.x, 2), round(o.y, 2), o.moving, o.aside, o.slot is not None)
                    for o in self.bodies.values()
                    if o.rid != rid and math.hypot(o.x - body.x, o.y - body.y) < 1.0
                ]
                logging.getLogger(__name__).warning(
                    "jam %d at %s leg %d/%d %s free=%s near %s",
                    rid,
                    body.pos,
                    body.leg,
                    len(body.legs),
                    type(body.legs[body.leg].curve).__name__,
                    body.legs[body.leg].free,
                    near,
                )
                self._give_up(body)
                robot.moving = False
                core.wake(rid, t, m.Refused("blocked", "no progress for a long time"))
            elif self._wants_steer(body, k):
                core.wake(rid, t, self._steer(body))

    def _walled(self, body: Body) -> bool:
        """Off its free leg, with a wall across the line to the point it steers for."""
        if body.on_path or not body.current_free():
            return False
        goal = self._stepper.goal(body)
        a = np.asarray([body.pos], dtype=np.float64)
        b = np.asarray([goal], dtype=np.float64)
        return not bool(self.walls.sight(a, b)[0])

    def _give_up(self, body: Body) -> None:
        """A jammed move is given up where the body stands; its robot is still at the move's
        origin, so its next move first retraces the way it came (never a straight line back
        to the station, which may cross an obstacle)."""
        way = traversed(body.legs, body.leg, body.s, body.pos)
        station, _ = self._station(body.origin)
        at = [
            i for i, p in enumerate(way) if math.hypot(p[0] - station[0], p[1] - station[1]) < 1e-9
        ]
        if at:  # from where it last left the station (not the walk from its slot before)
            way = way[at[-1] + 1 :]
        if len(way) >= 2:
            # Off its path round the wrong side of an obstacle, the straight line back to the
            # path goes through it: retrace through free space instead.
            try:
                back = self.field.detour(body.pos, way[-2])
            except NoRoom:
                back = [way[-2]]
            way = [*way[:-2], *reversed(back), body.pos]
        body.walk, body.reached = way, len(way)
        body.moving = False
        body.legs = []

    def crashed(self, rid: int) -> bool:
        """Robot ``rid`` crashed: its body stops where it is."""
        return bool(self._core.robots[rid].phase is Phase.CRASHED)

    def _done(self, body: Body) -> bool:
        if not body.legs:
            return True
        return (
            body.on_path
            and body.leg == len(body.legs) - 1
            and (body.s >= body.legs[-1].curve.length)
        )

    # ------------------------------------------------------------------ steering

    def _wants_steer(self, body: Body, k: int) -> bool:
        if not body.current_free() or body.attention <= 0.0 or body.held:
            return False
        return bool(self.nearby.of(body, self.bodies))

    def _steer(self, body: Body) -> m.Steer:
        self.steer_requests += 1
        near = self.nearby.of(body, self.bodies)
        others = [self.bodies[i] for i in near]
        keeps = [not o.current_free() for o in others]
        leg = body.legs[body.leg]
        goal = self._stepper.goal(body)
        dest = None
        if body.bitangent and leg.free and body.leg == self._last_free(body):
            q = self.env.layout.points[self.env.touched_vertex(body.target)]
            dest = (float(q[0]), float(q[1]))
        reach = 2.0 * self.radius + self.max_speed * 1.0 + self.radius
        contact = self._contact_vertices(body)
        pts = self.walls.layout.points
        reflex = [
            ((float(pts[v][0]), float(pts[v][1])), self.walls.obstacle_label(v))
            for v in self.walls.reflex_near(body.pos, reach)
            if (float(pts[v][0]), float(pts[v][1])) not in contact
        ]
        body.owes = True
        return build_steer(body, goal, dest, others, keeps, self.radius, reflex, self.frames)

    def _contact_vertices(self, body: Body) -> set[tuple[float, float]]:
        """The corners the free leg leaves from and ends at (the rolls before and after it,
        the vertex the move ends touching): the robot is meant to touch them, so they are no
        obstacles to steer round there (the oracle still keeps the body out of the walls)."""
        out: set[tuple[float, float]] = set()
        for i in (body.leg - 1, body.leg + 1):
            curve = body.legs[i].curve if 0 <= i < len(body.legs) else None
            if isinstance(curve, Arc):
                c = curve.centre
                out.add((float(c[0]), float(c[1])))
        if body.leg == len(body.legs) - 1 and body.target >= 0:
            q = self.env.layout.points[self.env.touched_vertex(body.target)]
            out.add((float(q[0]), float(q[1])))
        return out

    @staticmethod
    def _last_free(body: Body) -> int:
        free = [i for i, leg in enumerate(body.legs) if leg.free]
        return free[-1] if free else -1

    # ------------------------------------------------------------------ metrics

    def metrics(self) -> dict[str, Any]:
        """The disc measures for ``metrics.json``."""
        out: dict[str, Any] = dict(self.measure.as_dict())
        out["control_steps"] = self.steps
        out["steer_requests"] = self.steer_requests
        out["jams"] = self.jams
        out["slot_replans"] = self.replans
        return out
