"""Sensed area as the robots visit vertices (Theorem 2: all vertices seen => everything seen).

Coverage is ``area seen / free area``. The free area is inside the boundary, or, for a map
without one, inside the frame (bounding box grown by 10% on each side), minus the obstacles.
"""

from __future__ import annotations

import shapely
from circumnav.world.geometry.environment import GeometricEnvironment
from circumnav.world.geometry.visibility import VisibilityIndex, free_region
from shapely.geometry import Polygon


class CoverageTracker:
    """Union of the visibility polygons of visited vertices, updated lazily.

    :meth:`visit` is O(1) for a vertex seen before; the first visit computes (once, cached) the
    vertex's visibility polygon. :meth:`coverage` unions the polygons visited since the last
    call into the running union, so calling it a few times per second stays cheap.
    """

    def __init__(self, env: GeometricEnvironment, sensor_range: float | None = None):
        self.env = env
        self.sensor_range = sensor_range
        self._index = VisibilityIndex(env.layout)
        self.free = free_region(env.layout)
        self.free_area = float(self.free.area)
        self._cache: dict[int, Polygon] = {}
        self._visited: set[int] = set()
        self._pending: list[Polygon] = []
        self._union: Polygon | None = None

    def visibility(self, vertex: int) -> Polygon:
        """The (cached) visibility polygon of a vertex."""
        poly = self._cache.get(vertex)
        if poly is None:
            poly = self._index.polygon(
                self.env.position(vertex), vertex=vertex, sensor_range=self.sensor_range
            )
            self._cache[vertex] = poly
        return poly

    def visit(self, vertex: int) -> None:
        """Record that a robot stood at ``vertex``."""
        if vertex in self._visited:
            return
        self._visited.add(vertex)
        self._pending.append(self.visibility(vertex))

    @property
    def visited(self) -> frozenset[int]:
        return frozenset(self._visited)

    def seen(self) -> Polygon:
        """The region sensed so far."""
        if self._pending:
            parts = self._pending if self._union is None else [self._union, *self._pending]
            self._union = shapely.unary_union(parts)
            self._pending = []
        return self._union if self._union is not None else Polygon()

    def coverage(self) -> float:
        """Fraction of the free area sensed so far, in ``[0, 1]``."""
        if self.free_area <= 0:
            return 1.0
        return min(1.0, float(self.seen().area) / self.free_area)
