"""Coverage for robots that sense anywhere (pose-aware robots, :mod:`..motion.waypoints`): the
same tracker, with places beyond the vertices looked up in the motion model's
:class:`~circumnav.world.motion.places.Places`.

A place that is a vertex is sensed from that vertex (its visibility polygon, as for point
robots); any other place from its point. Theorem 2's shortcut (every vertex visited, so
everything seen) does not apply: places are not vertices.
"""

from __future__ import annotations

from typing import Any

from shapely.geometry import Polygon

from circumnav.world.geometry.coverage import CoverageTracker
from circumnav.world.geometry.layout import VertexLayout


class PlaceCoverage(CoverageTracker):
    """A :class:`CoverageTracker` whose visits are places (vertices, then any points)."""

    def __init__(self, layout: VertexLayout, places: Any, sensor_range: float | None = None):
        super().__init__(layout, sensor_range, theorem2=False)
        self.places = places

    def visibility(self, vertex: int) -> Polygon:
        if vertex < self.layout.n_vertices:
            return super().visibility(vertex)
        poly = self._cache.get(vertex)
        if poly is None:
            poly = self.places.views.get(vertex)  # the motion model's sensor saw it already
            if poly is None:
                point = self.places.position(vertex)
                poly = self._index.polygon(point, sensor_range=self.sensor_range)
            self._cache[vertex] = poly
        return poly
