"""One control step of every moving disc: propose, resolve (non-penetration), settle, measure.

A body follows its path exactly while it is on it: contact legs at the robot's speed, free legs
too when nobody is within its attention. A steered body goes where its robot's velocity takes
it. A body pushed off a free leg and no longer steered comes back by pure pursuit at its speed
(the robot's declared preferred velocity). After the step a free leg hands over to the next one
when its end is reached; a body that touches the circle of the roll after its free leg joins
the roll there (:func:`.legs.capture_arc`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from circumnav.world.geometry.cspace.curves import Arc, Segment
from circumnav.world.motion.disc.bodies import Body
from circumnav.world.motion.disc.give_way import blockers, sidestep
from circumnav.world.motion.disc.legs import advance, capture_arc, project, pursuit_point
from circumnav.world.motion.disc.resolve import Proposal, resolve

Point = tuple[float, float]

#: A free leg's end is reached within this fraction of R; the body is put on it.
LAND = 1e-4
#: A body is back on its segment when this close to its line.
ON_LINE = 1e-9
#: Robots closing in on one station: within this many R of it, in turn.
APPROACH = 10.0
#: Arrivals at a station wait while someone within this many R of it walks off to a slot.
CLEAR = 2.0
#: Robots leaving a station in turn arrive at it at least this many R of walk apart.
SPACING = 4.0
#: Capture by the roll after a free leg: within this fraction of R outside its circle.
CAPTURE = 0.02
#: A mover with no progress along its legs for this long (virtual s) is stalled: the standing
#: robots in its way for the next :data:`STALLED_AHEAD` s of travel step aside, not only those
#: within its next diameter (its velocity obstacles stop it further out than that, so these
#: never came within reach of the shorter look-ahead and the mover waited for the jam rule).
STALL_SECONDS = 1.0
STALLED_AHEAD = 2.0


class Stepper:
    """Integrates the bodies of a :class:`~.motion.DiscMotion` one control step at a time."""

    def __init__(self, motion: Any):
        self.mo = motion
        self._stations: dict[int, Point] = {}

    def goal(self, body: Body) -> Point:
        """The point of its free leg a body steers for."""
        seg = body.legs[body.leg].curve
        assert isinstance(seg, Segment)
        return pursuit_point(seg, body.pos, self.mo.radius)

    # ------------------------------------------------------------------ one step

    def step(self, k: int, t: float) -> None:
        mo = self.mo
        bodies = mo.bodies
        movers = [
            b for b in bodies.values() if (b.moving or b.aside) and b.start_k <= k - 1 and b.legs
        ]
        # A crashed robot's body stops where it is; a finished one still walks to its slot.
        movers = [b for b in movers if mo._core is None or not mo.crashed(b.rid)]
        movers = self._queue(movers, t)
        first = sorted((b for b in movers if not b.current_free()), key=lambda b: b.rid)
        then = sorted((b for b in movers if b.current_free()), key=lambda b: b.rid)
        wishes = [self._propose(b) for b in first + then]
        proposals = [p for p in wishes if p is not None]
        moving = {p.rid for p in proposals}
        standing = {rid: b.pos for rid, b in bodies.items() if rid not in moving}
        settled = resolve(proposals, standing, mo.radius, mo.walls)
        moved: list[int] = []
        for b in movers:
            if b.rid in settled:
                f, end = settled[b.rid]
                if self._settle(b, f, end, t):
                    moved.append(b.rid)
            else:
                b.vx = b.vy = 0.0
            b.steer = None
        for b in bodies.values():
            if b.rid not in moving:
                b.vx = b.vy = 0.0
        moved += self._give_way(movers, settled, t)
        ids = sorted(bodies)
        pos = np.array([bodies[i].pos for i in ids], dtype=np.float64).reshape(-1, 2)
        mo.measure.pairs(ids, pos)
        if moved:
            # Only the bodies that may be nearer the walls than anything measured so far.
            beyond = mo.measure.untouched_beyond()
            near = []
            for i in moved:
                if mo.walls.clearance_floor(bodies[i].pos) >= beyond:
                    mo.measure.clear_of_walls(i)
                else:
                    near.append(i)
            if near:
                mp = np.array([bodies[i].pos for i in near], dtype=np.float64).reshape(-1, 2)
                mo.measure.walls(near, mo.walls.clearance(mp))

    def _queue(self, movers: list[Body], t: float) -> list[Body]:
        """Robots walking back to the same station leave in turn (Sec 6.3 item 3's line, left
        in order): in the order their moves began (then by id), each one going once it would
        reach the station :data:`SPACING` R behind every one that goes before it, so they
        arrive spaced out, one after another; the others stand and wait their turn (not a
        jam). A crowd converging on one point by velocity obstacles alone locks up; one at a
        time, 50 robots took over 250 virtual s to leave the start, and the first were back at
        the gathering (and timed out waiting for the last) before the last had left."""
        lines: dict[int, list[Body]] = {}
        for b in movers:
            if b.moving and b.leg < b.returning:
                lines.setdefault(b.origin, []).append(b)
        going: set[int] = set()
        gap = SPACING * self.mo.radius
        for line in lines.values():
            line.sort(key=lambda b: (b.depart_time, b.rid))
            ahead = -math.inf
            for b in line:
                left = self._left(b)
                if ahead > -math.inf and left < ahead + gap:
                    break  # it and everyone after it wait
                going.add(b.rid)
                ahead = max(ahead, left)
        arriving = self._arrivals(movers)
        out = []
        for b in movers:
            b.held = b.moving and b.leg < b.returning and b.rid not in going
            b.held = b.held or b.rid in arriving
            if b.held:
                b.progress_time = t
                b.steer = None
                continue
            out.append(b)
        return out

    @staticmethod
    def _left(b: Body) -> float:
        """How far ``b`` still has to walk back to its station (along its returning legs)."""
        leg = b.legs[b.leg]
        done = (
            b.s if b.on_path or not isinstance(leg.curve, Segment) else project(leg.curve, b.pos)[0]
        )
        return (
            leg.curve.length - done + sum(lg.curve.length for lg in b.legs[b.leg + 1 : b.returning])
        )

    def _arrivals(self, movers: list[Body]) -> set[int]:
        """Robots closing in on the same station arrive in turn: within :data:`APPROACH` R
        of it, spaced :data:`SPACING` R apart in their distance to it (boundary followers
        first), the others stand until their turn comes (the ids of those that stand). A
        crowd of 25 converging on one corner by velocity obstacles locked itself in a ring.
        """
        mo = self.mo
        zone = APPROACH * mo.radius
        near: dict[int, list[tuple[bool, float, int, Body]]] = {}
        for b in movers:
            if not b.moving or b.leg < b.returning or b.target < 0:
                continue
            st = self._stations.get(b.target)
            if st is None:
                st = self._stations[b.target] = mo._station(b.target)[0]
            d = math.hypot(b.x - st[0], b.y - st[1])
            if d < zone:
                near.setdefault(b.target, []).append((not b.current_free(), d, b.rid, b))
        held: set[int] = set()
        gap = SPACING * mo.radius
        for v, group in near.items():
            if self._leaving(v):
                # The station is kept clear until the last one has walked off.
                held.update(e[2] for e in group)
                continue
            # Boundary followers go first: travellers give way to them (item 4) and they
            # cannot step aside, so a traveller chosen before a follower waited behind it for
            # ever. Then nearest first, each one going once it is SPACING R further out
            # than every one that goes before it.
            ahead = -math.inf
            for _, d, rid, _b in sorted(group, key=lambda e: (not e[0], e[1], e[2])):
                if ahead > -math.inf and d < ahead + gap:
                    held.add(rid)
                else:
                    ahead = max(ahead, d)
        return held

    def _leaving(self, v: int) -> bool:
        """Someone who arrived at station ``v`` is still on it, walking off to a slot or
        looking for one: the next one coming would shut it in."""
        st = self._stations[v]
        near = CLEAR * self.mo.radius
        return any(
            (b.aside or b.wants_rest) and math.hypot(b.x - st[0], b.y - st[1]) < near
            for b in self.mo.bodies.values()
        )

    def _give_way(
        self, movers: list[Body], settled: dict[int, tuple[float, Point]], t: float
    ) -> list[int]:
        """Robots in a mover's way for the next stretch step aside (:mod:`.give_way`): those
        that stand (waiting, finished, or queueing for a station), and, in a boundary
        follower's way, travellers on a free leg that could not move this step (followers keep
        their speed and contact; the others give way, item 4)."""
        mo = self.mo
        alive = [b for b in mo.bodies.values() if mo._core is None or not mo.crashed(b.rid)]
        # A held body on a contact leg (closing in on a station) cannot be moved off it: it
        # would be put back on its curve at the next step.
        standing = [
            b for b in alive if (not b.moving and not b.aside) or (b.held and b.current_free())
        ]
        stalled = [
            b
            for b in alive
            if b.current_free() and not b.held and b.rid in settled and settled[b.rid][0] == 0.0
        ]
        if not standing and not stalled:
            return []
        ahead = 2.0 * mo.radius + mo.max_speed * mo.dt
        far = 2.0 * mo.radius + mo.max_speed * STALLED_AHEAD
        stepped: list[int] = []
        for m in sorted(movers, key=lambda b: b.rid):
            if not m.legs or m.held:
                continue
            way = self._way(m, far if t - m.progress_time > STALL_SECONDS else ahead)
            follower = m.moving and not m.current_free()
            idle = standing + stalled if follower else standing
            for b in blockers(m.pos, way, idle, mo.radius):
                if b.rid == m.rid or b.rid in stepped:
                    continue
                others = [o.pos for o in mo.bodies.values() if o.rid != b.rid]
                p = sidestep(b, m.pos, way, mo.max_speed * mo.dt, others, mo.radius, mo.walls)
                if p is not None:
                    self._step_aside(b, p, t)
                    stepped.append(b.rid)
        for b in standing + stalled:
            if b.rid not in stepped:
                b.give_dir = None  # it gave way in one go; the next mover starts afresh
        return stepped

    def _step_aside(self, b: Body, p: Point, t: float) -> None:
        if b.moving:
            # Off its free leg now: pure pursuit (wall-checked) brings it back.
            if b.legs and b.legs[b.leg].free:
                b.on_path = False
        else:
            # Its way back to the station retraces the step (checked clear of the walls),
            # then the walk it had come by. A step is kept only where the straight line back
            # from the new spot is not clear: a body that gave way a thousand times had a walk
            # back of a thousand legs.
            walk = b.walk[: b.reached]
            last = walk[-1] if walk else self._station_of(b)
            a = np.asarray([p], dtype=np.float64)
            z = np.asarray([last], dtype=np.float64)
            if float(self.mo.walls.segment_clearance(a, z)[0]) < self.mo.radius:
                walk.append(b.pos)
            b.walk, b.reached = walk, len(walk)
            b.slot = None  # it no longer stands at its slot
        b.x, b.y = p
        b.vx = b.vy = 0.0
        b.trace.append((t, b.x, b.y))

    def _station_of(self, b: Body) -> Point:
        v = self.mo._core.robots[b.rid].vertex if self.mo._core is not None else -1
        return self.mo._station(v)[0] if v >= 0 else b.pos

    def _way(self, b: Body, ahead: float) -> Point:
        """Where ``b`` means to be after ``ahead`` more distance along its legs."""
        if b.on_path:
            return advance(b.legs, b.leg, b.s, ahead)[2]
        g = self.goal(b)
        dx, dy = g[0] - b.x, g[1] - b.y
        d = math.hypot(dx, dy) or 1.0
        return (b.x + ahead * dx / d, b.y + ahead * dy / d)

    def _propose(self, b: Body) -> Proposal | None:
        mo = self.mo
        dt, vmax = mo.dt, mo.max_speed
        if b.steer is not None:
            sx, sy = b.steer
            x0, y0 = b.x, b.y
            return Proposal(
                b.rid,
                b.pos,
                lambda f: (x0 + f * sx * dt, y0 + f * sy * dt),
                math.hypot(sx, sy) * dt,
                True,
                (sx * dt, sy * dt),
            )
        if b.owes:
            return None  # asked for a velocity and did not answer in time: it stands
        leg = b.legs[b.leg]
        # A walk back to the station (from a slot, a sidestep or a move given up) is pursued
        # with the walls checked, as steered moves are: its points are where the body went,
        # not a path known to keep R from the walls (a retrace from off its segment came
        # 1.4% of R inside an obstacle).
        if self._rails(b):
            legs, i, s = b.legs, b.leg, b.s
            return Proposal(
                b.rid,
                b.pos,
                lambda f: advance(legs, i, s, f * vmax * dt)[2],
                vmax * dt,
                b.aside,
            )
        assert isinstance(leg.curve, Segment)
        g = pursuit_point(leg.curve, b.pos, mo.radius)
        dx, dy = g[0] - b.x, g[1] - b.y
        d = math.hypot(dx, dy)
        step = min(vmax * dt, d)
        ux, uy = (dx / d, dy / d) if d > 0 else (0.0, 0.0)
        x0, y0 = b.x, b.y
        return Proposal(
            b.rid,
            b.pos,
            lambda f: (x0 + f * step * ux, y0 + f * step * uy),
            step,
            True,
            (step * ux, step * uy),
        )

    # ------------------------------------------------------------------ settling

    def _settle(self, b: Body, f: float, end: Point, t: float) -> bool:
        """Put ``b`` at ``end`` (fraction ``f`` of its proposal); True if it moved."""
        mo = self.mo
        x0, y0 = b.x, b.y
        if self._rails(b) and b.steer is None:
            b.leg, b.s, p = advance(b.legs, b.leg, b.s, f * mo.max_speed * mo.dt)
            b.x, b.y = p
            dist = f * mo.max_speed * mo.dt
        else:
            b.x, b.y = end
            dist = math.hypot(end[0] - x0, end[1] - y0)
            self._rejoin(b)
        if b.aside:
            b.reached = b.leg + (1 if self._at_end(b) else 0)
            if self._at_end(b):
                b.aside = False
                b.legs = []
        b.vx, b.vy = (b.x - x0) / mo.dt, (b.y - y0) / mo.dt
        if b.legs:
            key = self._progress(b)
            if key > b.best + 1e-3 * mo.radius:
                b.best = key
                b.progress_time = t
        if dist > 1e-12:
            b.travelled += dist if b.moving else 0.0
            b.trace.append((t, b.x, b.y))
            return True
        return False

    @staticmethod
    def _rails(b: Body) -> bool:
        """``b`` moves exactly along its legs (no wall check): on its path, and not walking
        back to its station."""
        return b.on_path and not (b.moving and b.leg < b.returning)

    @staticmethod
    def _progress(b: Body) -> float:
        """How far along its legs a body is (legs done, plus progress on the current one):
        a jam is a long time without a new best."""
        leg = b.legs[b.leg]
        s = b.s if b.on_path or not isinstance(leg.curve, Segment) else project(leg.curve, b.pos)[0]
        return sum(lg.curve.length for lg in b.legs[: b.leg]) + s

    @staticmethod
    def _at_end(b: Body) -> bool:
        return b.on_path and b.leg == len(b.legs) - 1 and b.s >= b.legs[-1].curve.length

    def _rejoin(self, b: Body) -> None:
        """After a free move: back on the segment, at its end, or captured by the next roll."""
        leg = b.legs[b.leg]
        seg = leg.curve
        if not isinstance(seg, Segment):
            return
        last = b.leg == len(b.legs) - 1
        nxt = None if last else b.legs[b.leg + 1]
        to_end = math.hypot(seg.end[0] - b.x, seg.end[1] - b.y)
        near = LAND * self.mo.radius
        if nxt is not None and nxt.free:
            near = max(near, self.mo.max_speed * self.mo.dt)
        if to_end <= near and self._room_at(b, seg.end):
            if nxt is None or not nxt.free:
                b.x, b.y = seg.end
            if last:
                b.s, b.on_path = seg.length, True
            else:
                b.leg += 1
                b.s, b.on_path = 0.0, nxt is None or not nxt.free
                if nxt is not None and nxt.free:
                    self._on_line(b)
            return
        if nxt is not None and isinstance(nxt.curve, Arc):
            s = capture_arc(nxt.curve, b.pos, CAPTURE * self.mo.radius)
            if s is not None and self._room_at(b, nxt.curve.point_at(s)):
                b.leg += 1
                b.s = s
                b.x, b.y = nxt.curve.point_at(s)
                b.on_path = True
                return
        self._on_line(b)

    def _room_at(self, b: Body, p: Point) -> bool:
        """``b`` may be put at ``p`` (a snap onto its path) without overlapping anyone: the
        snap is not checked by :func:`.resolve`, so it is checked here."""
        limit = 2.0 * self.mo.radius * (1.0 - 1e-9)
        return all(
            math.hypot(o.x - p[0], o.y - p[1]) >= limit
            for o in self.mo.bodies.values()
            if o.rid != b.rid
        )

    @staticmethod
    def _on_line(b: Body) -> None:
        seg = b.legs[b.leg].curve
        assert isinstance(seg, Segment)
        s, _ = project(seg, b.pos)
        # On the segment itself, not only on its line: a body pushed back past the start of
        # its segment was put on it at the start and jumped there at the next step (0.47 R).
        foot = seg.point_at(s)
        if math.hypot(b.x - foot[0], b.y - foot[1]) <= ON_LINE:
            b.s, b.on_path = s, True
        else:
            b.on_path = False
