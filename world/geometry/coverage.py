"""Sensed area as the robots visit vertices (Theorem 2: all vertices seen => everything seen).

Coverage is ``area seen / free area``. The free area is inside the boundary, or, for a map
without one, inside the frame (bounding box grown by 10% on each side), minus the obstacles.
"""

from __future__ import annotations

import time

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from circumnav.world.geometry.environment import GeometricEnvironment
from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.visibility import VisibilityIndex, free_region


def everything_seen(visited: int, vertices: int, sensor_range: float | None) -> bool:
    """Theorem 2's condition: every vertex visited, with an unbounded sensor (so coverage is 1;
    see :attr:`CoverageTracker.everything_seen`)."""
    return sensor_range is None and visited == vertices


class CoverageTracker:
    """What is still unseen, shrunk lazily as robots visit vertices.

    :meth:`visit` only notes the vertex (O(1)): it runs inside the oracle's hot path. The work --
    each new vertex's visibility polygon (computed once, cached) cut out of the unseen region --
    happens in :meth:`update`, which a caller can give a time budget so that progress reports
    never stall the run; :meth:`coverage` finishes all pending work and is exact.

    Keeping the *unseen* region rather than the union of what was seen is what makes this
    cheap: with an unbounded sensor the first few vertices already see most of the free space,
    the unseen region becomes small pieces, and each later visibility polygon is cut only out
    of the pieces it meets (an R-tree query).
    """

    def __init__(
        self,
        env: GeometricEnvironment | VertexLayout,
        sensor_range: float | None = None,
        *,
        theorem2: bool = True,
    ):
        # Only the vertex layout is needed, so that a worker process can track coverage
        # without building the bitangents (see circumnav.world.coverage_worker).
        layout = env if isinstance(env, VertexLayout) else env.layout
        self.layout = layout
        self.sensor_range = sensor_range
        #: Use Theorem 2 (see :attr:`everything_seen`); tests switch it off to check the geometry.
        self.theorem2 = theorem2
        self._index = VisibilityIndex(layout)
        self.free = free_region(layout)
        self.free_area = float(self.free.area)
        self._cache: dict[int, Polygon] = {}
        self._visited: set[int] = set()
        self._pending: list[int] = []
        # The unseen region as separate polygons: a visibility polygon is cut only out of the
        # pieces it meets (found with an R-tree), instead of out of one multipolygon whose
        # thousands of scattered slivers every difference would walk through.
        self._pieces: NDArray[np.object_] = _parts(np.array([self.free], dtype=object))
        self._unseen_area = float(shapely.area(self._pieces).sum())

    def visibility(self, vertex: int) -> Polygon:
        """The (cached) visibility polygon of a vertex."""
        poly = self._cache.get(vertex)
        if poly is None:
            x, y = self.layout.points[vertex]
            poly = self._index.polygon(
                (float(x), float(y)), vertex=vertex, sensor_range=self.sensor_range
            )
            self._cache[vertex] = poly
        return poly

    def visit(self, vertex: int) -> None:
        """Record that a robot stood at ``vertex`` (cheap: the geometry waits for update())."""
        if vertex in self._visited:
            return
        self._visited.add(vertex)
        self._pending.append(vertex)

    @property
    def visited(self) -> frozenset[int]:
        return frozenset(self._visited)

    @property
    def pending(self) -> int:
        """Visited vertices not yet accounted for."""
        return len(self._pending)

    @property
    def everything_seen(self) -> bool:
        """True when Theorem 2 applies: every vertex visited with an unbounded sensor.

        Then every point of free space is visible from some visited vertex (Lemma 2 inside the
        obstacles' convex hull; outside it, from a vertex of the hull), so coverage is exactly 1
        and no visibility polygon needs computing.
        """
        return self.theorem2 and everything_seen(
            len(self._visited), self.layout.n_vertices, self.sensor_range
        )

    def update(self, budget: float | None = None) -> None:
        """Account for pending visits, for at most ``budget`` seconds (``None``: all of them)."""
        if self._pending and self.everything_seen:
            self._pending.clear()
            self._pieces = np.array([], dtype=object)
            self._unseen_area = 0.0
            return
        deadline = None if budget is None else time.perf_counter() + budget
        while self._pending:
            if deadline is not None and time.perf_counter() > deadline:
                return
            vertex = self._pending.pop()
            if self._unseen_area <= 0.0:
                continue
            self._cut(self.visibility(vertex))

    def _cut(self, seen: BaseGeometry) -> None:
        """Remove ``seen`` from the unseen pieces it intersects."""
        pieces = self._pieces
        hit = shapely.STRtree(pieces).query(seen, predicate="intersects")
        if hit.size == 0:
            return
        touched = pieces[hit]
        try:
            rest = shapely.difference(touched, seen)
        except shapely.errors.GEOSException:
            rest = np.array([_subtract(p, seen) for p in touched], dtype=object)
        keep = np.ones(pieces.size, dtype=bool)
        keep[hit] = False
        self._pieces = np.concatenate([pieces[keep], _parts(rest)])
        self._unseen_area = float(shapely.area(self._pieces).sum())

    def unseen(self) -> BaseGeometry:
        """The free region nobody has sensed yet (exact: finishes pending work)."""
        self.update()
        if self._pieces.size == 0:
            return Polygon()
        return shapely.MultiPolygon(list(self._pieces))

    def seen(self) -> BaseGeometry:
        """The region sensed so far."""
        return self.free.difference(self.unseen())

    def coverage(self, budget: float | None = None) -> float:
        """Fraction of the free area sensed so far, in ``[0, 1]``.

        With a ``budget`` the answer may lag behind the latest visits (it is a lower bound);
        without one it is exact.
        """
        if self.free_area <= 0:
            return 1.0
        self.update(budget)
        return max(0.0, min(1.0, 1.0 - self._unseen_area / self.free_area))


def _parts(geoms: NDArray[np.object_]) -> NDArray[np.object_]:
    """The polygons of ``geoms`` with positive area (lines and points left by GEOS dropped)."""
    parts = shapely.get_parts(geoms)
    if parts.size == 0:
        return parts
    parts = parts[shapely.get_type_id(parts) == shapely.GeometryType.POLYGON]
    return parts[shapely.area(parts) > 0.0]


def _subtract(unseen: BaseGeometry, seen: BaseGeometry) -> BaseGeometry:
    """``unseen - seen``, robust to GEOS's objections to nearly degenerate geometry.

    Visibility polygons touch themselves at vertices and, on lattice maps, carry zero-width
    spikes; clipping or differencing them occasionally makes GEOS raise (an invalid ring, a side
    location conflict). Each fallback is exact set arithmetic on repaired inputs, so the result
    only ever differs by slivers of zero area.
    """
    try:
        return unseen.difference(shapely.clip_by_rect(seen, *unseen.bounds))
    except shapely.errors.GEOSException:
        pass
    try:
        return unseen.difference(seen)
    except shapely.errors.GEOSException:
        pass
    a, b = shapely.make_valid(unseen), shapely.make_valid(seen)
    try:
        return a.difference(b)
    except shapely.errors.GEOSException:
        return a.buffer(0).difference(b.buffer(0))


class StationCoverage(CoverageTracker):
    """Coverage for disc robots: what is seen from the disc centres where robots stood.

    Vertices are the disc environment's stations; the visibility polygon of a visit is the one of
    the station's centre point (not of the map vertex it touches), and Theorem 2's shortcut
    does not apply (a disc's centre is not at the vertex).
    """

    def __init__(self, env: object, sensor_range: float | None = None):
        layout = env.layout  # type: ignore[attr-defined]
        super().__init__(layout, sensor_range, theorem2=False)
        self._env = env

    def visibility(self, vertex: int) -> Polygon:
        poly = self._cache.get(vertex)
        if poly is None:
            x, y = self._env.position(vertex)  # type: ignore[attr-defined]
            poly = self._index.polygon((float(x), float(y)), sensor_range=self.sensor_range)
            self._cache[vertex] = poly
        return poly
