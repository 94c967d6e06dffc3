"""Checks that a :class:`Map` is one the paper's strategy applies to (Sec 2, Sec 5).

Obstacles must be disjoint simple polygons with non-zero area, strictly inside the boundary if
there is one, and the start must be a vertex. Every failure raises one
:class:`~circumnav.protocol.errors.MapError` naming the file, the obstacle and the problem.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

import numpy as np
import shapely
from shapely.geometry import Polygon

from circumnav.protocol.errors import MapError
from circumnav.world.environment import BOUNDARY
from circumnav.world.maps.model import Map

Where = int | str


def _exact_area2(ring: Sequence[tuple[float, float]]) -> Fraction:
    n = len(ring)
    total = Fraction(0)
    for i in range(n):
        x0, y0 = ring[i]
        x1, y1 = ring[(i + 1) % n]
        total += Fraction(x0) * Fraction(y1) - Fraction(x1) * Fraction(y0)
    return total


def check_ring(ring: Sequence[tuple[float, float]], *, source: str | None, where: Where) -> Polygon:
    """Check one polygon on its own and return it as a shapely polygon."""
    if len(ring) < 3:
        raise MapError(f"has {len(ring)} vertices, needs at least 3", source=source, obstacle=where)
    for i, (x, y) in enumerate(ring):
        if not (math.isfinite(x) and math.isfinite(y)):
            raise MapError(f"vertex {i} is not finite: ({x}, {y})", source=source, obstacle=where)
    seen: dict[tuple[float, float], int] = {}
    for i, p in enumerate(ring):
        if p in seen:
            raise MapError(
                f"vertex {i} repeats vertex {seen[p]} at ({p[0]:g}, {p[1]:g})",
                source=source,
                obstacle=where,
            )
        seen[p] = i
    if _exact_area2(ring) == 0:
        raise MapError("has zero area", source=source, obstacle=where)
    poly = Polygon(ring)
    reason = shapely.is_valid_reason(poly)
    if reason != "Valid Geometry":
        raise MapError(f"is not a simple polygon ({reason})", source=source, obstacle=where)
    return poly


def validate_map(m: Map, *, source: str | None = None) -> None:
    """Raise :class:`MapError` on the first problem found; return quietly for a good map."""
    if not m.obstacles and m.boundary is None:
        raise MapError("map has no obstacles", source=source)
    polys = [check_ring(ring, source=source, where=k) for k, ring in enumerate(m.obstacles)]
    _check_disjoint(polys, source)
    if m.boundary is not None:
        outer = check_ring(m.boundary, source=source, where="boundary")
        for k, poly in enumerate(polys):
            if not outer.contains_properly(poly):
                problem = (
                    "touches the boundary"
                    if outer.contains(poly) or outer.intersection(poly).area > 0
                    else "lies outside the boundary"
                )
                raise MapError(problem, source=source, obstacle=k)
    _check_start(m, source)


def _check_disjoint(polys: list[Polygon], source: str | None) -> None:
    if len(polys) < 2:
        return
    tree = shapely.STRtree(polys)
    left, right = tree.query(np.asarray(polys, dtype=object), predicate="intersects")
    pairs = sorted((int(a), int(b)) for a, b in zip(left, right, strict=False) if a < b)
    if not pairs:
        return
    a, b = pairs[0]
    overlap = polys[a].intersection(polys[b]).area > 0
    verb = "overlaps" if overlap else "touches"
    raise MapError(f"{verb} obstacle {b}", source=source, obstacle=a)


def _check_start(m: Map, source: str | None) -> None:
    obstacle, vertex = m.start
    if obstacle == BOUNDARY:
        if m.boundary is None:
            raise MapError("start is on the boundary but the map has no boundary", source=source)
        ring = m.boundary
    elif 0 <= obstacle < m.n_obstacles:
        ring = m.obstacles[obstacle]
    else:
        raise MapError(f"start obstacle {obstacle} does not exist", source=source)
    if not 0 <= vertex < len(ring):
        where: Where = "boundary" if obstacle == BOUNDARY else obstacle
        raise MapError(
            f"start vertex {vertex} is not a vertex (it has {len(ring)})",
            source=source,
            obstacle=where,
        )
