"""The line-of-sight radio (Sec 5.1): "a robot can communicate with any other if there is a
clear line of sight between them".

**Who hears.** A message spoken by robot ``s`` at its time ``t`` reaches every live robot ``r``
(moving or not; finished and crashed robots have left the world) such that

* the segment between their positions at ``t`` (the motion model's, :meth:`position`; a moving
  point robot is interpolated along its move) is clear of obstacles, exactly, as
  :mod:`circumnav.world.geometry.sight` defines it: grazing a vertex or running along an edge
  does not block, entering an obstacle or leaving the outer boundary does;
* and, with a communication range ``D``, the two are at most ``D`` apart (closed; floats).

Robots at the sender's own vertex always hear it, so the rendezvous radio's audience is a part
of this one.

**Relays (Theorem 3's proof).** Other robots' bodies do not block a line: a robot whose disc the
segment passes through (:mod:`.relays`) relays the message along the segment, in the same
instant, and so does the next one, as many as the segment passes through; the chain runs only
along that segment (it never carries a message round an obstacle, nor past the range, since every
hop is a piece of the segment). Relaying is the radio's, like a robot's firmware: the relaying
robot's strategy sees nothing of it, and hears the message itself only if its own line to the
sender is clear. Point robots have no body and never relay. Each message carried to an addressee
counts its relay hops (:attr:`LineOfSightRadio.relays`; :attr:`~LineOfSightRadio.relayed` counts
the messages that needed at least one); a message that radio faults delay is delivered by the
fault decorator when it arrives and counts none.

**Lookahead.** The radio reaches across the map at once, so without a range the clock may
release only events tied at the earliest time (``TIES_ONLY``). With a range ``D`` and ``n``
robots, influence from an event at ``(t_x, p_x)`` reaches a robot at ``p`` no sooner than
``(|p - p_x| - (n - 1) D) / v`` (``v`` the top speed): every robot the event affects is affected
first by a message from an affected robot at most ``D`` away, or by what an affected robot left
at its own place (a marker, its presence); those first contacts form a tree over at most ``n``
robots, so an affected robot is at most ``(n - 1) D`` plus the distance moved since ``t_x`` from
``p_x``, and a radio delay only makes contacts later. That bound
(:func:`~circumnav.world.clock.lookahead.reach_bound`) needs the places of the scheduler's events
as points: it is used for point robots (places are vertices), and discs get ``TIES_ONLY``.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import (
    TIES_ONLY,
    InfluenceBound,
    PairwiseBound,
    reach_bound,
)
from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.sight import NO_EDGE, LineOfSight
from circumnav.world.radio.base import RadioWorld
from circumnav.world.radio.relays import occluders
from circumnav.world.robots import RobotState

#: Where a robot is at a virtual time (the motion model's :meth:`position`).
Position = Callable[[RobotState, float], tuple[float, float]]


class LineOfSightRadio:
    """Robots with a clear line of sight hear each other (see the module doc).

    ``layout``: the map's obstacles (the real ones, not grown); ``position``: the motion model's
    positions; ``robot_radius``: the bodies' radius (0: points, which neither occlude nor relay);
    ``comm_range``: the longest line a message travels (``None``: unbounded). For the lookahead
    with a range: ``n_robots``, the top ``speed``, and ``places``, the position of each place of
    the scheduler's events (point robots: the environment's vertices), or ``None``.
    """

    name = "line-of-sight"

    def __init__(
        self,
        layout: VertexLayout,
        position: Position,
        *,
        robot_radius: float = 0.0,
        comm_range: float | None = None,
        n_robots: int = 1,
        speed: float = 1.0,
        places: NDArray[np.float64] | None = None,
    ):
        if comm_range is not None and not comm_range > 0:
            raise ValueError("comm_range must be a positive number or None")
        self.sight = LineOfSight(layout)
        self._position = position
        self.robot_radius = float(robot_radius)
        self.comm_range = comm_range
        self._n_robots = n_robots
        self._speed = speed
        self._places = places
        #: Relay hops of every message carried to an addressee, and the messages that had any.
        self.relays = 0
        self.relayed = 0
        # Relay counts of the latest audience, by addressee, for its transmissions.
        self._hops: tuple[int, float, dict[int, int]] = (-1, -1.0, {})
        # Clear lines between vertices, for point robots standing at them (the map is static).
        self._seen: dict[int, bool] = {}

    # ------------------------------------------------------------------ geometry of robots

    def _on_edge(self, robot: RobotState) -> int:
        """The boundary edge a point robot walks along, if it is walking one (see
        :mod:`~circumnav.world.geometry.sight`: its float position is off the line)."""
        p = robot.pending
        if self.robot_radius > 0 or not robot.moving or p is None:
            return NO_EDGE
        return p.origin if isinstance(p.action, m.FollowBoundary) else NO_EDGE

    def _clear(
        self,
        a: tuple[float, float],
        on_a: int,
        pts: NDArray[np.float64],
        on: NDArray[np.int64],
        keys: list[int] | None = None,
    ) -> NDArray[np.bool_]:
        """Which of ``pts`` have a clear line to ``a`` within range. ``keys[i]``: the cache key
        of the vertex pair of ``a`` and ``pts[i]`` (``-1``: not both at vertices)."""
        src = np.broadcast_to(np.asarray(a, dtype=np.float64), pts.shape)
        ok = np.ones(pts.shape[0], dtype=np.bool_)
        if self.comm_range is not None:
            d = pts - src
            ok = np.einsum("ij,ij->i", d, d) <= self.comm_range * self.comm_range
        idx = np.flatnonzero(ok)
        if keys is not None and idx.size:
            seen = self._seen
            todo = []
            for i in idx.tolist():
                known = seen.get(keys[i]) if keys[i] >= 0 else None
                if known is None:
                    todo.append(i)
                else:
                    ok[i] = known
            idx = np.array(todo, dtype=np.int64)
        if idx.size:
            # Team mates travel together: test each distinct point once.
            rows = np.column_stack((pts[idx], on[idx].astype(np.float64)))
            uniq, back = np.unique(rows, axis=0, return_inverse=True)
            end = np.ascontiguousarray(uniq[:, :2])
            on_src = np.full(end.shape[0], on_a, dtype=np.int64)
            start = np.ascontiguousarray(np.broadcast_to(src[0], end.shape))
            blocked = self.sight.blocked(start, end, on_src, uniq[:, 2].astype(np.int64))
            ok[idx] = ~blocked[back.ravel()]
            if keys is not None:
                for i, clear in zip(idx.tolist(), ok[idx].tolist(), strict=True):
                    if keys[i] >= 0:
                        self._seen[keys[i]] = clear
        return ok

    def _pair_keys(self, sender: RobotState, others: list[RobotState]) -> list[int] | None:
        """Cache keys of (sender's vertex, other's vertex) for point robots standing at
        vertices, whose positions are exactly their vertices' (``None``: no cache)."""
        if self._places is None or self.robot_radius > 0 or sender.moving:
            return None
        n = int(self._places.shape[0])
        u = sender.vertex * n
        return [-1 if r.moving else u + r.vertex for r in others]

    # ------------------------------------------------------------------ the Radio protocol

    def audience(
        self, sender: RobotState, world: RadioWorld, among: Collection[int] | None = None
    ) -> Iterable[int]:
        """Live robots with a clear line to the sender within range, in id order (only the
        addressees ``among``, when given: nobody else's line is worth testing)."""
        t = sender.local_time
        robots = world.robots
        if among is None:
            others = [r for r in robots.values() if r.live and r.id != sender.id]
        else:
            wanted = sorted({i for i in among if i in robots and i != sender.id})
            others = [robots[i] for i in wanted if robots[i].live]
        if not others:
            self._hops = (sender.id, t, {})
            return []
        pts = np.array([self._position(r, t) for r in others], dtype=np.float64)
        on = np.array([self._on_edge(r) for r in others], dtype=np.int64)
        a = self._position(sender, t)
        ok = self._clear(a, self._on_edge(sender), pts, on, self._pair_keys(sender, others))
        hear = np.flatnonzero(ok)
        ids = [others[i].id for i in hear.tolist()]
        hops: dict[int, int] = {}
        if self.robot_radius > 0 and ids:
            hops = self._relays(sender, world, a, pts[hear], ids, t)
        self._hops = (sender.id, t, hops)
        return sorted(ids)

    def _relays(
        self,
        sender: RobotState,
        world: RadioWorld,
        a: tuple[float, float],
        ends: NDArray[np.float64],
        ids: list[int],
        t: float,
    ) -> dict[int, int]:
        """Relay hops on the line from ``a`` to each of ``ids`` (at ``ends``): the live bodies
        it passes through."""
        bodies = [r for r in world.robots.values() if r.live]
        centres = np.array([self._position(r, t) for r in bodies], dtype=np.float64)
        index = {r.id: i for i, r in enumerate(bodies)}
        counts = occluders(
            np.asarray(a, dtype=np.float64),
            ends,
            centres,
            self.robot_radius,
            np.array([index[i] for i in ids], dtype=np.int64),
            index.get(sender.id, -1),
        )
        return {rid: int(k) for rid, k in zip(ids, counts.tolist(), strict=True) if k}

    def place(self, sender: RobotState) -> tuple[float, float]:
        """The sender's position when it speaks."""
        return self._position(sender, sender.local_time)

    def hears(self, world: RadioWorld, place: Any, rid: int, t: float) -> bool:
        """``rid`` is live and has a clear line, within range, to ``place`` at ``t``."""
        target = world.robots[rid]
        if not target.live:
            return False
        pts = np.array([self._position(target, t)], dtype=np.float64)
        on = np.array([self._on_edge(target)], dtype=np.int64)
        return bool(self._clear(place, NO_EDGE, pts, on)[0])

    def transmit(
        self, world: RadioWorld, sender: RobotState, rid: int, message: m.Delivered, t: float
    ) -> None:
        """At once, through the relays the latest :meth:`audience` found on the line."""
        who, when, hops = self._hops
        k = hops.get(rid, 0) if (who, when) == (sender.id, t) else 0
        if k:
            self.relays += k
            self.relayed += 1
        world.deliver(rid, message, t)

    def arrange(
        self, world: RadioWorld, rid: int, inbox: list[m.Delivered], t: float
    ) -> list[m.Delivered]:
        """In the order the messages arrived."""
        return inbox

    def influence_bound(self, motion: InfluenceBound) -> InfluenceBound:
        """Ties only; with a range and point places, the range bound (see the module doc)."""
        if self.comm_range is None or self._places is None:
            return TIES_ONLY
        if not isinstance(motion, PairwiseBound):
            return TIES_ONLY
        reach = (self._n_robots - 1) * self.comm_range
        bound = reach_bound(self._places, reach, self._speed)
        if not isinstance(bound, PairwiseBound):
            return TIES_ONLY
        return PairwiseBound(np.minimum(bound.dist, motion.dist))

    def metrics(self) -> dict[str, Any]:
        """The radio's share of ``metrics.json``."""
        return {
            "kind": self.name,
            "comm_range": self.comm_range,
            "robot_radius": self.robot_radius,
            "relayed": self.relayed,
            "relays": self.relays,
        }
