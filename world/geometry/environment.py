"""The geometric :class:`~circumnav.world.environment.Environment` of a map, for point robots.

Everything the oracle asks is precomputed once in :func:`build_environment`, so every query is
a list or dict look-up.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from circumnav.world.environment import BOUNDARY, Bitangent
from circumnav.world.geometry.bitangents import (
    KIND_BITANGENT,
    KIND_CORNER,
    BitangentSet,
    find_bitangents,
)
from circumnav.world.geometry.layout import VertexLayout, build_layout
from circumnav.world.maps.model import Map

_TWO_PI = 2.0 * math.pi


class GeometricEnvironment:
    """Point-robot environment: boundary walking and the bitangent sensor of a :class:`Map`.

    Vertex ids follow :mod:`circumnav.world.environment`: obstacle 0's vertices in ccw order,
    then obstacle 1's, ..., the boundary's last. Obstacles are walked counter-clockwise; the
    boundary is walked so that the free space (its inside) stays on the robot's left, which for
    the ccw-normalised boundary is also ccw order.
    """

    def __init__(self, m: Map):
        self.map = m
        self.layout: VertexLayout = build_layout(m.obstacles, m.boundary)
        self.bitangent_set: BitangentSet = find_bitangents(self.layout)
        lay = self.layout
        self._points: list[tuple[float, float]] = [(float(x), float(y)) for x, y in lay.points]
        self._next: list[int] = [int(v) for v in lay.nxt]
        self._owner: list[int] = [int(o) for o in lay.owner]
        pts = lay.points
        edge = pts[lay.nxt] - pts
        self._edge_length: list[float] = [float(x) for x in np.hypot(edge[:, 0], edge[:, 1])]
        # Convex as seen from free space: reflex obstacle corners, convex boundary corners.
        free_convex = np.where(lay.owner == BOUNDARY, lay.turn > 0, lay.turn < 0)
        self._convex: list[bool] = [bool(c) for c in free_convex]
        self._polygons: dict[int, tuple[int, ...]] = {
            k: tuple(lay.polygon_vertices(k)) for k in range(lay.n_obstacles)
        }
        if lay.has_boundary:
            self._polygons[BOUNDARY] = tuple(lay.polygon_vertices(BOUNDARY))
        self._perimeter = {
            k: math.fsum(self._edge_length[v] for v in vs) for k, vs in self._polygons.items()
        }
        self._bitangents, self._rank = self._sensor_lists()
        obstacle, vertex = m.start
        base = lay.offsets[lay.n_obstacles if obstacle == BOUNDARY else obstacle]
        self._start = base + vertex

    def _sensor_lists(self) -> tuple[list[tuple[Bitangent, ...]], dict[tuple[int, int], int]]:
        bs = self.bitangent_set
        n = self.layout.n_vertices
        pts = self.layout.points
        src = np.concatenate([bs.u, bs.w])
        dst = np.concatenate([bs.w, bs.u])
        corner = np.concatenate([bs.corner, bs.corner])
        d = pts[dst] - pts[src]
        out = pts[self.layout.nxt[src]] - pts[src]
        cross = out[:, 0] * d[:, 1] - out[:, 1] * d[:, 0]
        dot = out[:, 0] * d[:, 0] + out[:, 1] * d[:, 1]
        angle = np.mod(np.arctan2(cross, dot), _TWO_PI)
        angle = np.where(angle >= _TWO_PI, 0.0, angle)
        length = np.hypot(d[:, 0], d[:, 1])
        order = np.lexsort((angle, src))
        per_vertex: list[list[Bitangent]] = [[] for _ in range(n)]
        rank: dict[tuple[int, int], int] = {}
        for i in order:
            s, t = int(src[i]), int(dst[i])
            r = len(per_vertex[s])
            per_vertex[s].append(
                Bitangent(
                    source=s,
                    target=t,
                    length=float(length[i]),
                    angle=float(angle[i]),
                    rank=r,
                    kind=KIND_CORNER if corner[i] else KIND_BITANGENT,
                )
            )
            rank[(s, t)] = r
        return [tuple(b) for b in per_vertex], rank

    # --- the Environment protocol -------------------------------------------------------------

    @property
    def n_vertices(self) -> int:
        return self.layout.n_vertices

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles, not counting the outer boundary."""
        return self.layout.n_obstacles

    @property
    def start_vertex(self) -> int:
        return self._start

    def position(self, v: int) -> tuple[float, float]:
        return self._points[v]

    def obstacle_of(self, v: int) -> int:
        """Obstacle index of vertex ``v``, or :data:`BOUNDARY`."""
        return self._owner[v]

    def next_vertex(self, v: int) -> int:
        """The next vertex walking ccw (obstacle on the left; on the boundary free space on the
        left)."""
        return self._next[v]

    def edge_length(self, v: int) -> float:
        """Length of the edge from ``v`` to :meth:`next_vertex` ``(v)``."""
        return self._edge_length[v]

    def bitangents_at(self, v: int) -> Sequence[Bitangent]:
        """Bitangents (and Sec 5.1 corner segments) at ``v`` sorted by angle ccw from the
        outgoing edge; element ``i`` has ``rank == i``."""
        return self._bitangents[v]

    def rank_back(self, source: int, target: int) -> int:
        """Rank, at ``target``, of the bitangent that leads back to ``source``.

        Raises :class:`KeyError` if ``source -> target`` is not a bitangent.
        """
        return self._rank[(target, source)]

    def is_convex(self, v: int) -> bool:
        """True if the free space sees a convex corner at ``v`` (interior angle below pi
        measured in free space, Sec 5.1): a convex corner of the outer boundary, or a reflex
        vertex of an obstacle. Straight (180 degree) vertices are not convex."""
        return self._convex[v]

    def obstacle_vertices(self, obstacle: int) -> Sequence[int]:
        """Vertex ids of an obstacle (or :data:`BOUNDARY`) in walking order."""
        return self._polygons[obstacle]

    def perimeter(self, obstacle: int) -> float:
        return self._perimeter[obstacle]

    def min_edge_length(self) -> float:
        """Shortest boundary edge or bitangent: the virtual clock's lookahead for point robots."""
        shortest = min(self._edge_length)
        for lst in self._bitangents:
            for b in lst:
                shortest = min(shortest, b.length)
        return shortest

    # --- extras for the command line, bounds and pictures -------------------------------------

    def bitangent_pairs(self) -> list[tuple[int, int, str]]:
        """Every undirected bitangent once, as ``(u, w, kind)``."""
        bs = self.bitangent_set
        return [
            (int(u), int(w), KIND_CORNER if c else KIND_BITANGENT)
            for u, w, c in zip(bs.u, bs.w, bs.corner, strict=False)
        ]

    def obstacle_graph(self) -> dict[tuple[int, int], float]:
        """Shortest bitangent (or corner segment) between each pair of distinct obstacles that
        are joined by one, keyed ``(i, j)`` with ``i < j`` (the boundary is ``-1``)."""
        graph: dict[tuple[int, int], float] = {}
        for u, w, _ in self.bitangent_pairs():
            i, j = self._owner[u], self._owner[w]
            if i == j:
                continue
            key = (min(i, j), max(i, j))
            length = math.dist(self._points[u], self._points[w])
            if length < graph.get(key, math.inf):
                graph[key] = length
        return graph

    def nodes(self) -> list[int]:
        """Obstacle indices, plus :data:`BOUNDARY` when the map has a boundary."""
        return sorted(self._polygons)


def build_environment(m: Map) -> GeometricEnvironment:
    """Precompute the environment of a (validated) map."""
    return GeometricEnvironment(m)
