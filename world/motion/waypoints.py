"""Pose-aware robots (the frontier baseline's body, docs/baselines.md): they know where they are,
as a robot running SLAM does, and drive straight segments between waypoints of their own choosing
(the grid paths of their occupancy maps), then sense.

* :class:`~circumnav.protocol.messages.Drive` gives waypoints in the *team frame*: the start
  point is the origin and the axes are the world's (a team that started together and shares a
  compass). Each segment is checked against the obstacles before the robot sets off: it drives
  the clear ones in order and stops at the last waypoint before the first segment that is not
  clear (a bumper, not a collision), and says so. ``dwell`` seconds are spent standing.
* The reply is a :class:`~circumnav.protocol.messages.Scan`: the robot's position and its view
  (:mod:`circumnav.world.geometry.view_polygon`), targets in sight, and odometry. An ``Observe``
  is a scan where the robot stands.
* Every stopping point is a place of the scheduler (:mod:`.places`); the lookahead is
  :class:`~circumnav.world.motion.places.ReachBound`: a body moves at most at ``speed``.
* Coverage counts the view of every point sensed from (the same visibility polygons).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import shapely

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import InfluenceBound
from circumnav.world.environment import Environment
from circumnav.world.geometry.view_polygon import ViewSensor
from circumnav.world.motion.base import Arrival, Refusal
from circumnav.world.motion.places import Places, ReachBound
from circumnav.world.robots import Pending, RobotState

#: Waypoints one drive may have at most.
MAX_WAYPOINTS = 1000


class WaypointMotion:
    """Straight drives between waypoints at ``speed``, and a scan at the end."""

    def __init__(
        self,
        env: Environment,
        sensor: ViewSensor,
        speed: float = 1.0,
        *,
        targets: Any = None,
    ):
        self.env = env
        self.sensor = sensor
        self.speed = speed
        self.places = Places(env)
        self.origin = env.position(env.start_vertex)
        self.targets = targets
        #: Per moving robot: the points of its drive (world frame) and whether it was cut short.
        self._legs: dict[int, tuple[list[tuple[float, float]], bool]] = {}
        #: Every scan point, in order: (virtual time, robot, place), for coverage over time.
        self.scans: list[tuple[float, int, int]] = []

    def handles(self, action: m.Action) -> bool:
        return isinstance(action, m.Drive)

    def depart(self, robot: RobotState, pending: Pending, action: m.Action, t: float) -> None:
        assert isinstance(action, m.Drive)
        xs, ys = action.xs, action.ys
        if len(xs) != len(ys) or len(xs) > MAX_WAYPOINTS:
            raise Refusal("bad_path", f"{len(xs)} x and {len(ys)} y waypoints")
        if not all(math.isfinite(v) for v in (*xs, *ys, action.dwell)):
            raise Refusal("bad_path", "waypoints must be finite")
        here = self.places.position(robot.vertex)
        ox, oy = self.origin
        points = [here]
        blocked = False
        free = self.sensor.free
        for x, y in zip(xs, ys, strict=True):
            nxt = (ox + x, oy + y)
            if nxt == points[-1]:
                continue
            if not free.covers(shapely.LineString([points[-1], nxt])):
                blocked = True
                break
            points.append(nxt)
        length = math.fsum(math.dist(a, b) for a, b in itertools.pairwise(points))
        pending.origin = robot.vertex
        pending.vertex = self.places.add(points[-1]) if len(points) > 1 else robot.vertex
        pending.length = length
        pending.due = t + length / self.speed + action.dwell
        self._legs[robot.id] = (points, blocked)

    def arrive(self, robot: RobotState, pending: Pending) -> Arrival:
        _points, _ = self._legs.get(robot.id, ([], False))
        robot.vertex = pending.vertex
        robot.distance += pending.length
        due = pending.due or 0.0
        robot.path.append((due, pending.vertex))
        # (departure, end of the drive, length); the dwell, if any, comes after.
        end = robot.local_time + pending.length / self.speed
        robot.moves.append((robot.local_time, end, pending.length))
        robot.arrival_rank = None
        return Arrival(pending.vertex, None, None)

    def sense(self, robot: RobotState, pending: Pending) -> m.Scan:
        """The scan a robot takes where it stands at the end of its action."""
        place = robot.vertex
        point = self.places.position(place)
        vertex = place if place < self.places.n_vertices else None
        region = self.places.views.get(place)
        if region is None:
            region = self.places.views[place] = self.sensor.region(point, vertex)
        rx, ry, solid = self.sensor.ring(region, point)
        t = pending.due or robot.local_time
        self.scans.append((t, robot.id, place))
        targets: tuple[m.TargetView, ...] = ()
        if self.targets is not None:
            targets = self.targets.sense(robot.id, point, t, 0.0)
        _, blocked = self._legs.pop(robot.id, ([], False))
        ox, oy = self.origin
        return m.Scan(
            x=point[0] - ox,
            y=point[1] - oy,
            ring_x=tuple(float(v) for v in rx),
            ring_y=tuple(float(v) for v in ry),
            solid=tuple(bool(v) for v in solid),
            blocked=blocked,
            traveled=pending.length,
            targets=targets,
        )

    def position(self, robot: RobotState, t: float) -> tuple[float, float]:
        p = robot.pending
        leg = self._legs.get(robot.id)
        if not robot.moving or p is None or leg is None or p.length <= 0:
            return self.places.position(robot.vertex)
        points, _ = leg
        d = min(p.length, max(0.0, (t - robot.local_time) * self.speed))
        for a, b in itertools.pairwise(points):
            seg = math.dist(a, b)
            if d <= seg:
                f = d / seg if seg > 0 else 1.0
                return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
            d -= seg
        return points[-1]

    def influence_bound(self) -> InfluenceBound:
        return ReachBound(self.places, self.speed, 0.0)
