"""The map: polygonal obstacles, an optional outer boundary and the robots' start vertex.

A :class:`Map` is plain data. Its polygons are always counter-clockwise: the constructor
reverses clockwise input (keeping vertex 0 first, so that vertex ``i`` becomes ``n - i`` and the
start still names the same point). It does not check that the map is valid; see
:func:`circumnav.world.maps.validate.validate_map`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from circumnav.world.environment import BOUNDARY

Point = tuple[float, float]
Ring = tuple[Point, ...]


def signed_area(ring: Sequence[Sequence[float]]) -> float:
    """Shoelace area: positive for counter-clockwise rings."""
    n = len(ring)
    total = 0.0
    for i in range(n):
        x0, y0 = ring[i][0], ring[i][1]
        x1, y1 = ring[(i + 1) % n][0], ring[(i + 1) % n][1]
        total += x0 * y1 - x1 * y0
    return total / 2.0


def _as_ring(points: Iterable[Sequence[float]]) -> Ring:
    return tuple((float(p[0]), float(p[1])) for p in points)


def _ccw(ring: Ring) -> tuple[Ring, bool]:
    """The ring in counter-clockwise order, and whether it had to be reversed."""
    if len(ring) >= 3 and signed_area(ring) < 0:
        return (ring[0], *tuple(reversed(ring[1:]))), True
    return ring, False


@dataclass(frozen=True)
class Map:
    """Obstacles (ccw vertex tuples), optional outer boundary (ccw), and the start.

    ``start`` is ``(obstacle index or BOUNDARY, vertex index)``: all robots begin at that vertex
    (Sec 3.1).
    """

    obstacles: tuple[Ring, ...]
    boundary: Ring | None = None
    start: tuple[int, int] = (0, 0)
    name: str = "map"
    #: Static targets of a search (Sec 1), points of the free space; usually none.
    targets: tuple[Point, ...] = ()

    def __post_init__(self) -> None:
        # A ccw ring is never reversed again, so this is idempotent (dataclasses.replace is safe).
        obstacles = []
        start_obstacle, start_vertex = int(self.start[0]), int(self.start[1])
        for k, poly in enumerate(self.obstacles):
            ring, flipped = _ccw(_as_ring(poly))
            obstacles.append(ring)
            if flipped and k == start_obstacle and 0 <= start_vertex < len(ring):
                start_vertex = (len(ring) - start_vertex) % len(ring)
        boundary = None
        if self.boundary is not None:
            boundary, flipped = _ccw(_as_ring(self.boundary))
            if flipped and start_obstacle == BOUNDARY and 0 <= start_vertex < len(boundary):
                start_vertex = (len(boundary) - start_vertex) % len(boundary)
        object.__setattr__(self, "start", (start_obstacle, start_vertex))
        object.__setattr__(self, "obstacles", tuple(obstacles))
        object.__setattr__(self, "boundary", boundary)
        object.__setattr__(self, "targets", tuple((float(x), float(y)) for x, y in self.targets))

    @property
    def n_obstacles(self) -> int:
        return len(self.obstacles)

    @property
    def n_vertices(self) -> int:
        """All vertices, boundary included."""
        return sum(len(p) for p in self.obstacles) + (len(self.boundary) if self.boundary else 0)

    def polygon(self, obstacle: int) -> Ring:
        """An obstacle's ring, or the boundary's for :data:`BOUNDARY`."""
        if obstacle == BOUNDARY:
            if self.boundary is None:
                raise IndexError("map has no boundary")
            return self.boundary
        return self.obstacles[obstacle]

    @property
    def start_point(self) -> Point:
        obstacle, vertex = self.start
        return self.polygon(obstacle)[vertex]

    def bounding_box(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` over every vertex."""
        pts = [p for ring in self.obstacles for p in ring] + list(self.boundary or ())
        xs = [p[0] for p in pts]
        ys = [p[1] for p in pts]
        return min(xs), min(ys), max(xs), max(ys)
