"""An independent clear-line test, for the property tests of :mod:`circumnav.world.geometry.sight`.

It shares no code or method with the radio's. Polygons clearly apart from the segment (GEOS
distance above a margin) cannot block it. For the others it is exact, by another method than the
radio's local rules: the segment is split, in rational arithmetic, at every point where it meets
the polygon's boundary, and between two such points it lies wholly inside, wholly outside or
along the boundary, so the midpoint of each piece (and each end point) is classified, exactly,
by ray casting. (GEOS's own relate is not exact there: a segment that clips a corner by 1e-15 is a
"touch" to it.) The segment is blocked when a piece lies inside an obstacle or outside the
boundary.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from fractions import Fraction

from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

Pt = tuple[float, float]
Q = tuple[Fraction, Fraction]

#: Polygons farther than this from the segment (GEOS distance) are certainly apart from it.
MARGIN = 1e-6


def _cross(o: Q, a: Q, b: Q) -> Fraction:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _on_boundary(x: Q, ring: Sequence[Q]) -> bool:
    n = len(ring)
    for i in range(n):
        p, q = ring[i], ring[(i + 1) % n]
        within = min(p[0], q[0]) <= x[0] <= max(p[0], q[0])
        within = within and min(p[1], q[1]) <= x[1] <= max(p[1], q[1])
        if within and _cross(p, q, x) == 0:
            return True
    return False


def _inside(x: Q, ring: Sequence[Q]) -> bool:
    """Strictly inside (not on the boundary), by the crossing number of a ray to +x."""
    if _on_boundary(x, ring):
        return False
    inside = False
    n = len(ring)
    for i in range(n):
        p, q = ring[i], ring[(i + 1) % n]
        if (p[1] > x[1]) != (q[1] > x[1]):
            xs = p[0] + (x[1] - p[1]) * (q[0] - p[0]) / (q[1] - p[1])
            if xs > x[0]:
                inside = not inside
    return inside


def _outside(x: Q, ring: Sequence[Q]) -> bool:
    return not _on_boundary(x, ring) and not _inside(x, ring)


def _cuts(a: Q, b: Q, ring: Sequence[Q]) -> list[Fraction]:
    """Parameters in [0, 1] where the segment a + t (b - a) meets the ring."""
    d = (b[0] - a[0], b[1] - a[1])
    ts = {Fraction(0), Fraction(1)}
    n = len(ring)
    for i in range(n):
        p, q = ring[i], ring[(i + 1) % n]
        e = (q[0] - p[0], q[1] - p[1])
        den = d[0] * e[1] - d[1] * e[0]
        ap = (p[0] - a[0], p[1] - a[1])
        if den != 0:
            t = (ap[0] * e[1] - ap[1] * e[0]) / den
            u = (ap[0] * d[1] - ap[1] * d[0]) / den
            if 0 <= t <= 1 and 0 <= u <= 1:
                ts.add(t)
        elif ap[0] * d[1] - ap[1] * d[0] == 0:  # collinear: the edge's ends on the segment
            dd = d[0] * d[0] + d[1] * d[1]
            if dd == 0:
                continue
            for v in (p, q):
                t = ((v[0] - a[0]) * d[0] + (v[1] - a[1]) * d[1]) / dd
                if 0 <= t <= 1:
                    ts.add(t)
    return sorted(ts)


def _blocked_by(a: Pt, b: Pt, ring: Sequence[Pt], solid_inside: bool) -> bool:
    qa: Q = (Fraction(a[0]), Fraction(a[1]))
    qb: Q = (Fraction(b[0]), Fraction(b[1]))
    qr = [(Fraction(x), Fraction(y)) for x, y in ring]
    solid = _inside if solid_inside else _outside
    ts = _cuts(qa, qb, qr)
    probes = list(ts) + [(t0 + t1) / 2 for t0, t1 in itertools.pairwise(ts)]
    for t in probes:
        x = (qa[0] + t * (qb[0] - qa[0]), qa[1] + t * (qb[1] - qa[1]))
        if solid(x, qr):
            return True
    return False


class ReferenceSight:
    """Clear-line tests: GEOS distances to skip what is far, exact rational splitting for the
    rest."""

    def __init__(self, obstacles: Sequence[Sequence[Pt]], boundary: Sequence[Pt] | None):
        self.obstacles = [(list(o), Polygon(o)) for o in obstacles]
        self.boundary = (list(boundary), Polygon(boundary)) if boundary is not None else None

    def clear(self, a: Pt, b: Pt) -> bool:
        seg: BaseGeometry = Point(a) if a == b else LineString([a, b])
        for ring, poly in self.obstacles:
            if seg.distance(poly) <= MARGIN and _blocked_by(a, b, ring, solid_inside=True):
                return False
        if self.boundary is not None:
            ring, poly = self.boundary
            if seg.distance(poly.exterior) <= MARGIN:
                return not _blocked_by(a, b, ring, solid_inside=False)
            return bool(poly.covers(seg))
        return True
