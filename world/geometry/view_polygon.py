"""The view of a sensor anywhere in the free space, as a pose-aware robot receives it.

The region is the visibility polygon of :mod:`.visibility` (clipped to the sensor range), the
same the coverage counts, so a robot that builds its map from it maps exactly what is counted as
seen. It is sent simplified to ``tolerance`` (a sensor's resolution), as a ring relative to the
robot, with a flag per edge: *solid* when the edge lies on an obstacle, the boundary or the
area's frame (the robot may mark it occupied), *open* when it borders unseen space (a shadow's
edge, or the end of the range: beyond it lies the unknown).
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.visibility import VisibilityIndex, free_region


class ViewSensor:
    """Visibility polygons and their solid edges on one map."""

    def __init__(
        self, layout: VertexLayout, sensor_range: float | None = None, tolerance: float = 0.02
    ):
        self.index = VisibilityIndex(layout)
        self.free = free_region(layout)
        # An edge is solid when it lies on the walls along its whole length (within the
        # tolerance): a shadow's edge that runs along collinear obstacle edges is not.
        self.walls = self.free.boundary.buffer(2.0 * tolerance)
        shapely.prepare(self.walls)
        self.sensor_range = sensor_range
        self.tolerance = tolerance

    def region(self, point: tuple[float, float], vertex: int | None = None) -> Polygon:
        """The exact view from ``point`` (pass ``vertex`` when the point is that vertex)."""
        return self.index.polygon(point, vertex=vertex, sensor_range=self.sensor_range)

    def ring(
        self, region: BaseGeometry, point: tuple[float, float]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """``region`` simplified, as ring coordinates relative to ``point`` and solid flags."""
        poly = _largest(region.simplify(self.tolerance, preserve_topology=False))
        if poly is None:
            return np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.bool_)
        xy = np.asarray(poly.exterior.coords, dtype=np.float64)[:-1]
        nxt = np.roll(xy, -1, axis=0)
        edges = shapely.linestrings(np.stack([xy, nxt], axis=1))
        solid = shapely.covers(self.walls, edges)
        return xy[:, 0] - point[0], xy[:, 1] - point[1], np.asarray(solid, dtype=np.bool_)


def _largest(geom: BaseGeometry) -> Polygon | None:
    """The largest polygon of ``geom`` (simplifying or clipping may split off slivers)."""
    parts = [g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and not g.is_empty]
    return max(parts, key=lambda g: g.area) if parts else None
