"""A centralised plan: each robot's tour as the steps it will send, and what it should cost.

``steps[r]`` is robot ``r``'s whole program: :data:`~.graph.FOLLOW` (follow the boundary to the
next vertex) or a bitangent rank -- the same actions, observed the same way, as the paper's
robots use. The plan is made once, by the launcher, from the map (docs/baselines.md), and is the
one thing the agents of a centralised run are handed.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from circumnav.world.environment import Environment
from circumnav.world.metrics import reachable_obstacles
from circumnav.world.planning.graph import FOLLOW, MoveGraph, move_graph, steps_along
from circumnav.world.planning.tours import (
    exact_route,
    greedy_insertion,
    improve,
    obstacle_costs,
)


@dataclass(frozen=True)
class Plan:
    """Every robot's steps, the obstacles each circumnavigates, and the predicted lengths."""

    robots: int
    steps: list[list[int]]
    obstacles: list[list[int]]
    lengths: list[float]
    search: dict[str, Any] = field(default_factory=dict)

    @property
    def makespan(self) -> float:
        """The predicted execution time at speed 1 (the longest tour)."""
        return max(self.lengths, default=0.0)

    @property
    def distance(self) -> float:
        """The predicted cumulative distance."""
        return math.fsum(self.lengths)

    def write(self, path: Path) -> Path:
        """Write the plan as JSON."""
        path.write_text(json.dumps(asdict(self), separators=(",", ":")) + "\n")
        return path

    @classmethod
    def read(cls, path: Path) -> Plan:
        """Read a plan written by :meth:`write`; ``ValueError`` on anything else."""
        try:
            data = json.loads(path.read_text())
            plan = cls(**data)
        except (OSError, json.JSONDecodeError, TypeError) as exc:
            raise ValueError(f"{path}: not a plan ({exc})") from None
        if not (
            isinstance(plan.steps, list)
            and len(plan.steps) == plan.robots
            and all(isinstance(s, list) and all(type(x) is int for x in s) for s in plan.steps)
        ):
            raise ValueError(f"{path}: not a plan (bad steps)")
        return plan


def make_plan(
    env: Environment,
    robots: int,
    *,
    time_limit: float | None = None,
    graph: MoveGraph | None = None,
) -> Plan:
    """Plan the circumnavigation of every obstacle reachable from the start by ``robots`` (and
    of the outer boundary, when there is one: the lower bound counts its perimeter too)."""
    started = time.perf_counter()
    graph = graph if graph is not None else move_graph(env)
    obstacles = sorted(reachable_obstacles(env))
    costs = obstacle_costs(env, graph, obstacles)
    greedy = greedy_insertion(costs, robots)
    improved, info = improve(costs, [list(r) for r in greedy], time_limit)
    # The search's costs leave out the walk from an obstacle's entry to its exit: keep the
    # improved routes only if their exact makespan (then total) is no worse than the greedy's.
    best = min(
        (_exact(env, graph, obstacles, rs) for rs in (greedy, improved)),
        key=lambda ex: (max((e.length for e in ex), default=0.0), sum(e.length for e in ex)),
    )
    steps = [_steps(env, graph, e) for e in best]
    tours = [list(e.obstacles) for e in best]
    lengths = [e.length for e in best]
    search = {**info, "seconds": round(time.perf_counter() - started, 3), "time_limit": time_limit}
    return Plan(robots, steps, tours, lengths, search)


def _exact(
    env: Environment, graph: MoveGraph, obstacles: list[int], routes: list[list[int]]
) -> list[Any]:
    return [exact_route(env, graph, [obstacles[i] for i in r]) for r in routes]


def _steps(env: Environment, graph: MoveGraph, route: Any) -> list[int]:
    out: list[int] = []
    here = env.start_vertex
    for o, a, b in zip(route.obstacles, route.entries, route.exits, strict=True):
        out += steps_along(env, graph.path(here, a))
        verts = list(env.obstacle_vertices(o))
        out += [FOLLOW] * len(verts)  # once round, back at a
        i = verts.index(a)
        while verts[i] != b:
            out.append(FOLLOW)
            i = (i + 1) % len(verts)
        here = b
    return out


def time_lower_bound(env: Environment, robots: int, distance_bound: float) -> float:
    """No run of ``robots`` robots at speed 1 ends sooner: the distance bound shared evenly, or
    the farthest boundary edge reached by a shortest path and walked, whichever is larger."""
    graph = move_graph(env)
    s = env.start_vertex
    farthest = 0.0
    for o in reachable_obstacles(env):
        for v in env.obstacle_vertices(o):
            farthest = max(farthest, float(graph.dist[s, v]) + env.edge_length(v))
    return max(distance_bound / robots, farthest)
