"""Splitting the obstacles among the robots: a min-makespan routing over obstacles.

Every reachable obstacle must be circumnavigated once. A robot that reaches obstacle ``o`` at
vertex ``a`` walks once round it (its perimeter) and on, counter-clockwise, to the vertex ``b``
it leaves from (point robots walk boundaries one way only), then takes a shortest path of moves
to the next obstacle. The search works on the obstacle-level costs

    cost(route) = d(start, o_1) + sum(perimeter(o_i)) + sum(d(o_i, o_i+1))

with ``d`` the shortest path between any vertex of one and any vertex of the other; the exact
length of a fixed route, with the best entry and exit vertices, is a dynamic programme over the
vertices (:func:`exact_route`). The robots all start at the start vertex at time 0 and move at
one speed, so a route's length is its time and the makespan is the longest route.

Search: greedy insertion (farthest obstacle first, into the position that least raises the
makespan, then the total), then 2-opt within routes and relocation of obstacles between routes
while either lowers the makespan (or, at an equal makespan, the total), until no move helps, a
round limit, or the optional wall-time limit.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from circumnav.world.environment import Environment
from circumnav.world.planning.graph import MoveGraph

#: Improvement rounds at most (each round tries every 2-opt and relocation move once).
MAX_ROUNDS = 50
#: Relocations at most per round.
MAX_MOVES = 10_000


@dataclass(frozen=True)
class ObstacleCosts:
    """The obstacle-level costs of one map: perimeters, ``d(start, o)``, ``d(o, o')``."""

    obstacles: tuple[int, ...]
    perimeter: NDArray[np.float64]
    from_start: NDArray[np.float64]
    between: NDArray[np.float64]

    def route(self, route: list[int]) -> float:
        """Approximate length of a route (indices into :attr:`obstacles`)."""
        if not route:
            return 0.0
        total = self.from_start[route[0]] + self.perimeter[route].sum()
        for a, b in itertools.pairwise(route):
            total += self.between[a, b]
        return float(total)


def obstacle_costs(env: Environment, graph: MoveGraph, obstacles: list[int]) -> ObstacleCosts:
    """The costs between ``obstacles`` (indices of the environment's obstacles)."""
    verts = [np.asarray(env.obstacle_vertices(o), dtype=np.int64) for o in obstacles]
    s = env.start_vertex
    n = len(obstacles)
    between = np.zeros((n, n))
    for i in range(n):
        block = graph.dist[verts[i]]
        for j in range(n):
            if i != j:
                between[i, j] = block[:, verts[j]].min()
    return ObstacleCosts(
        obstacles=tuple(obstacles),
        perimeter=np.array([env.perimeter(o) for o in obstacles], dtype=np.float64),
        from_start=np.array([graph.dist[s, v].min() for v in verts], dtype=np.float64),
        between=between,
    )


def _makespan(costs: ObstacleCosts, routes: list[list[int]]) -> tuple[float, float]:
    lengths = [costs.route(r) for r in routes]
    return max(lengths, default=0.0), sum(lengths)


def greedy_insertion(costs: ObstacleCosts, robots: int) -> list[list[int]]:
    """Obstacles farthest from the start first, each where it raises the makespan least."""
    routes: list[list[int]] = [[] for _ in range(robots)]
    lengths = [0.0] * robots
    order = sorted(range(len(costs.obstacles)), key=lambda i: (-costs.from_start[i], i))
    for o in order:
        best: tuple[float, float, int, int] | None = None
        for k, route in enumerate(routes):
            others = max((lengths[j] for j in range(robots) if j != k), default=0.0)
            for pos in range(len(route) + 1):
                new = costs.route([*route[:pos], o, *route[pos:]])
                key = (max(others, new), new - lengths[k], k, pos)
                if best is None or key < best:
                    best = key
        assert best is not None
        _, _, k, pos = best
        routes[k].insert(pos, o)
        lengths[k] = costs.route(routes[k])
    return routes


def _two_opt(costs: ObstacleCosts, route: list[int]) -> bool:
    """Reverse the best segment of ``route`` if that shortens it (in place)."""
    base = costs.route(route)
    best, where = base - 1e-9, None
    for i in range(len(route) - 1):
        for j in range(i + 2, len(route) + 1):
            cand = route[:i] + route[i:j][::-1] + route[j:]
            c = costs.route(cand)
            if c < best:
                best, where = c, (i, j)
    if where is None:
        return False
    i, j = where
    route[i:j] = route[i:j][::-1]
    return True


def _link(costs: ObstacleCosts, a: int | None, b: int | None) -> float:
    """The cost of going from obstacle ``a`` (``None``: the start) to ``b`` (``None``: the end)."""
    if b is None:
        return 0.0
    return float(costs.from_start[b] if a is None else costs.between[a, b])


def _removal(costs: ObstacleCosts, route: list[int], i: int) -> float:
    """How much shorter ``route`` gets without its ``i``-th obstacle."""
    prev = route[i - 1] if i > 0 else None
    nxt = route[i + 1] if i + 1 < len(route) else None
    o = route[i]
    return (
        _link(costs, prev, o) + costs.perimeter[o] + _link(costs, o, nxt) - _link(costs, prev, nxt)
    )


def _insertion(costs: ObstacleCosts, route: list[int], pos: int, o: int) -> float:
    """How much longer ``route`` gets with ``o`` inserted before position ``pos``."""
    prev = route[pos - 1] if pos > 0 else None
    nxt = route[pos] if pos < len(route) else None
    return (
        _link(costs, prev, o) + costs.perimeter[o] + _link(costs, o, nxt) - _link(costs, prev, nxt)
    )


def _relocate(costs: ObstacleCosts, routes: list[list[int]]) -> bool:
    """Apply the best move of one obstacle to another route or place that lowers the makespan,
    or the total without raising the makespan (in place); False when none does."""
    lengths = [costs.route(r) for r in routes]
    span, total = max(lengths, default=0.0), sum(lengths)
    order = sorted(range(len(routes)), key=lambda r: -lengths[r])
    eps = 1e-9
    best = (span, total - eps)
    move: tuple[int, int, int, int] | None = None
    for k, route in enumerate(routes):
        for i, o in enumerate(route):
            cut = lengths[k] - _removal(costs, route, i)
            rest = route[:i] + route[i + 1 :]
            for j, other in enumerate(routes):
                target = rest if j == k else other
                base = cut if j == k else lengths[j]
                top = next((lengths[r] for r in order if r != k and r != j), 0.0)
                for pos in range(len(target) + 1):
                    grown = base + _insertion(costs, target, pos, o)
                    new_span = max(top, grown, cut if j != k else grown)
                    new_total = total - lengths[k] + cut + (grown - base)
                    if j == k:
                        new_total = total - lengths[k] + grown
                    if new_span < best[0] - eps or (
                        new_span <= best[0] + eps and new_total < best[1]
                    ):
                        best, move = (new_span, new_total), (k, i, j, pos)
    if move is None:
        return False
    k, i, j, pos = move
    o = routes[k].pop(i)
    routes[j].insert(pos, o)
    return True


def improve(
    costs: ObstacleCosts, routes: list[list[int]], time_limit: float | None = None
) -> tuple[list[list[int]], dict[str, object]]:
    """2-opt and relocation until nothing helps, :data:`MAX_ROUNDS`, or ``time_limit`` wall
    seconds; returns the routes and what happened (rounds, whether the limit stopped it)."""
    started = time.perf_counter()
    rounds = 0
    stopped = False
    while rounds < MAX_ROUNDS:
        if time_limit is not None and time.perf_counter() - started > time_limit:
            stopped = True
            break
        rounds += 1
        changed = any([_two_opt(costs, r) for r in routes])
        moves = 0
        while moves < MAX_MOVES and _relocate(costs, routes):
            moves += 1
            if time_limit is not None and time.perf_counter() - started > time_limit:
                break
        if not changed and not moves:
            break
    return routes, {"rounds": rounds, "time_limited": stopped}


@dataclass(frozen=True)
class ExactRoute:
    """A route's vertices: where each obstacle is entered and left, and the exact length."""

    obstacles: tuple[int, ...]
    entries: tuple[int, ...]
    exits: tuple[int, ...]
    length: float


def exact_route(env: Environment, graph: MoveGraph, obstacles: list[int]) -> ExactRoute:
    """The best entry and exit vertex of each obstacle of a fixed route (dynamic programme)."""
    if not obstacles:
        return ExactRoute((), (), (), 0.0)
    s = env.start_vertex
    f = {a: float(graph.dist[s, a]) for a in env.obstacle_vertices(obstacles[0])}
    back: list[
        tuple[dict[int, int], dict[int, int]]
    ] = []  # per obstacle: exit->entry, entry->prev exit
    prev_choice: dict[int, int] = {}
    for k, o in enumerate(obstacles):
        verts = list(env.obstacle_vertices(o))
        offset = _ccw_offsets(env, verts)
        perim = env.perimeter(o)
        g: dict[int, float] = {}
        g_from: dict[int, int] = {}
        for b_i, b in enumerate(verts):
            best, arg = np.inf, -1
            for a_i, a in enumerate(verts):
                c = f[a] + perim + (offset[b_i] - offset[a_i]) % perim
                if c < best:
                    best, arg = c, a
            g[b], g_from[b] = best, arg
        back.append((g_from, prev_choice))
        if k + 1 == len(obstacles):
            # The last obstacle: stop where its loop closes (no walk on to an exit).
            a_last = min(verts, key=lambda a: f[a])
            entries, exits = _unwind(back, a_last, a_last)
            return ExactRoute(tuple(obstacles), entries, exits, f[a_last] + perim)
        nxt = list(env.obstacle_vertices(obstacles[k + 1]))
        f_new: dict[int, float] = {}
        prev_choice = {}
        for a2 in nxt:
            best, arg = np.inf, -1
            for b in verts:
                c = g[b] + float(graph.dist[b, a2])
                if c < best:
                    best, arg = c, b
            f_new[a2], prev_choice[a2] = best, arg
        f = f_new
    raise AssertionError("unreachable")


def _ccw_offsets(env: Environment, verts: list[int]) -> list[float]:
    """Distance walked counter-clockwise from ``verts[0]`` to each vertex of the obstacle."""
    out = [0.0]
    for v in verts[:-1]:
        out.append(out[-1] + env.edge_length(v))
    return out


def _unwind(
    back: list[tuple[dict[int, int], dict[int, int]]], last_entry: int, last_exit: int
) -> tuple[tuple[int, ...], tuple[int, ...]]:
    entries = [last_entry]
    exits = [last_exit]
    a = last_entry
    for k in range(len(back) - 1, 0, -1):
        _, prev_choice = back[k]
        b = prev_choice[a]  # the exit of obstacle k-1 that led to entry a
        g_from, _ = back[k - 1]
        a = g_from[b]
        exits.append(b)
        entries.append(a)
    return tuple(entries[::-1]), tuple(exits[::-1])
