"""Point robots (Sec 2): they hop from vertex to vertex along boundary edges and bitangents at a
constant speed, and influence only the vertex they stand at."""

from __future__ import annotations

from circumnav.protocol import messages as m
from circumnav.world.clock.lookahead import InfluenceBound, point_bound
from circumnav.world.environment import Environment
from circumnav.world.motion.base import Arrival, Refusal
from circumnav.world.robots import Pending, RobotState


class PointMotion:
    """Boundary steps (counter-clockwise) and bitangents, at ``speed`` map units per second."""

    def __init__(self, env: Environment, speed: float = 1.0):
        self.env = env
        self.speed = speed

    def handles(self, action: m.Action) -> bool:
        return isinstance(action, (m.FollowBoundary, m.TravelBitangent))

    def depart(self, robot: RobotState, pending: Pending, action: m.Action, t: float) -> None:
        env = self.env
        v = robot.vertex
        if isinstance(action, m.TravelBitangent):
            bts = env.bitangents_at(v)
            if action.rank >= len(bts):
                raise Refusal("no_bitangent", f"rank {action.rank} of {len(bts)} at this vertex")
            b = bts[action.rank]
            target, length = b.target, b.length
            pending.bitangent_target = True
        else:
            target, length = env.next_vertex(v), env.edge_length(v)
        pending.origin = v
        pending.vertex = target
        pending.length = length
        pending.due = t + length / self.speed

    def arrive(self, robot: RobotState, pending: Pending) -> Arrival:
        robot.vertex = pending.vertex
        robot.distance += pending.length
        due = pending.due or 0.0
        robot.path.append((due, pending.vertex))
        robot.moves.append((due - pending.length / self.speed, due, pending.length))
        if pending.bitangent_target:
            robot.arrival_rank = self.env.rank_back(pending.origin, pending.vertex)
            a, b = sorted((pending.origin, pending.vertex))
            return Arrival(pending.vertex, None, (a, b))
        robot.arrival_rank = None
        return Arrival(pending.vertex, pending.origin, None)

    def position(self, robot: RobotState, t: float) -> tuple[float, float]:
        p = robot.pending
        x, y = self.env.position(robot.vertex)
        if not robot.moving or p is None or p.due is None or p.length <= 0:
            return x, y
        start = p.due - p.length / self.speed
        f = min(1.0, max(0.0, (t - start) / (p.due - start)))
        tx, ty = self.env.position(p.vertex)
        if f >= 1.0:  # exactly the vertex (x + (tx - x) may miss it by a rounding error)
            return tx, ty
        return x + f * (tx - x), y + f * (ty - y)

    def influence_bound(self) -> InfluenceBound:
        return point_bound(self.env, self.speed)
