"""An independent clear-line test, for the property tests of :mod:`circumnav.world.geometry.sight`.

It asks GEOS (through shapely) for the DE-9IM relation of the segment with each obstacle polygon
and with the boundary polygon, so it shares no code with the radio: the segment is blocked when
its interior or an end point meets an obstacle's interior, or when any of it lies outside the
boundary.
"""

from __future__ import annotations

from collections.abc import Sequence

from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

Pt = tuple[float, float]


class ReferenceSight:
    """Clear-line tests by DE-9IM relations (GEOS's robust predicates)."""

    def __init__(self, obstacles: Sequence[Sequence[Pt]], boundary: Sequence[Pt] | None):
        self.obstacles = [Polygon(o) for o in obstacles]
        self.boundary = Polygon(boundary) if boundary is not None else None

    def clear(self, a: Pt, b: Pt) -> bool:
        seg: BaseGeometry = Point(a) if a == b else LineString([a, b])
        for poly in self.obstacles:
            rel = seg.relate(poly)
            # rel[0]: interior of the segment / interior of the polygon; rel[3]: its end points
            # (a point has no boundary: its one cell is rel[0]).
            if rel[0] != "F" or rel[3] != "F":
                return False
        return self.boundary is None or bool(self.boundary.covers(seg))
