"""Independent references for the configuration space, written without ``geometry.cspace``.

* :func:`free_space` -- the free configuration space by shapely: the boundary buffered inwards,
  minus every obstacle buffered with round joins (a polygonal approximation, slightly too much
  free space), split into its polygons.
* :func:`disc_bitangents` -- disc bitangents by brute force: every pair of convex obstacle
  vertices, the four common tangents of their circles by angles (not the module's formulas),
  kept when both tangent points are on the grown obstacle's boundary and the segment keeps its
  distance from every obstacle, all measured with shapely's distances.

Both report when an answer is too close to call (a gap within rounding of 2R, a tangent that
nearly grazes), so that property tests can skip those draws instead of flaking.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import shapely
from shapely.geometry import LineString, Point, Polygon, box

Ring = list[tuple[float, float]]
Key = tuple[tuple[float, float], tuple[float, float]]


@dataclass
class Free:
    """Free-space polygons; ``unbounded`` is the index of the one touching the frame (or -1)."""

    parts: list[Polygon]
    unbounded: int


def free_space(obstacles: list[Ring], boundary: Ring | None, radius: float, quad: int = 64) -> Free:
    grown = shapely.unary_union([Polygon(r).buffer(radius, quad_segs=quad) for r in obstacles])
    if boundary is not None:
        room = Polygon(boundary).buffer(-radius, quad_segs=quad, join_style="round")
        free = room.difference(grown)
        frame = None
    else:
        x0, y0, x1, y1 = grown.bounds
        pad = 4.0 * radius + 1.0
        frame = box(x0 - pad, y0 - pad, x1 + pad, y1 + pad)
        free = frame.difference(grown)
    parts = [p for p in getattr(free, "geoms", [free]) if not p.is_empty and p.area > 0]
    unbounded = -1
    if frame is not None:
        edge = frame.exterior
        for k, p in enumerate(parts):
            if p.exterior.distance(edge) < 1e-9:
                unbounded = k
    return Free(parts, unbounded)


def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def convex_vertices(ring: Ring) -> list[int]:
    """Indices of strictly convex vertices of a ccw ring."""
    n = len(ring)
    out = []
    for i in range(n):
        (px, py), (x, y), (qx, qy) = ring[i - 1], ring[i], ring[(i + 1) % n]
        if _cross(x - px, y - py, qx - x, qy - y) > 0:
            out.append(i)
    return out


def common_tangents(
    u: tuple[float, float], w: tuple[float, float], r: float
) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The (up to four) common tangent segments of two circles of radius ``r``, by angle: the
    tangent line's unit normal ``(cos a, sin a)`` satisfies ``n . u - c = s_u r`` and
    ``n . w - c = s_w r`` for sides ``s``; tangent points are the feet of the centres."""
    dx, dy = w[0] - u[0], w[1] - u[1]
    d = math.hypot(dx, dy)
    base = math.atan2(dy, dx)
    out = []
    for su, sw in ((1, 1), (-1, -1), (1, -1), (-1, 1)):
        # n . (w - u) = (sw - su) r  ->  d cos(a - base) = (sw - su) r
        k = (sw - su) * r / d
        if abs(k) > 1:
            continue
        for a in {base + math.acos(k), base - math.acos(k)}:
            n = (math.cos(a), math.sin(a))
            c = n[0] * u[0] + n[1] * u[1] - su * r
            if abs(n[0] * w[0] + n[1] * w[1] - c - sw * r) > 1e-9 * max(1.0, d):
                continue
            tu = (u[0] - su * r * n[0], u[1] - su * r * n[1])
            tw = (w[0] - sw * r * n[0], w[1] - sw * r * n[1])
            out.append((tu, tw))
    return out


class Ambiguous(Exception):
    """A distance within the gray zone: the answer depends on rounding."""


def disc_bitangents(
    obstacles: list[Ring], radius: float, gray: float = 1e-6
) -> dict[tuple[tuple[int, int], tuple[int, int]], set[Key]]:
    """Brute-force disc bitangents of a boundary-free map: for each pair of vertices
    ``((obstacle, index), (obstacle, index))`` the tangent segments between their arcs, as
    unordered pairs of tangent points rounded to 7 digits. Raises :class:`Ambiguous` in the
    gray zone."""
    polys = [Polygon(r) for r in obstacles]
    verts = [(k, i) for k, r in enumerate(obstacles) for i in convex_vertices(r)]
    r = radius
    out: dict[tuple[tuple[int, int], tuple[int, int]], set[Key]] = {}
    for x in range(len(verts)):
        for y in range(x + 1, len(verts)):
            (k1, i1), (k2, i2) = verts[x], verts[y]
            n1 = len(obstacles[k1])
            if k1 == k2 and (i2 - i1) % n1 in (1, n1 - 1):
                continue
            u, w = obstacles[k1][i1], obstacles[k2][i2]
            for tu, tw in common_tangents(u, w, r):
                if _kept(polys, obstacles, (k1, i1), (k2, i2), tu, tw, r, gray):
                    out.setdefault(((k1, i1), (k2, i2)), set()).add(key(tu, tw))
    return out


def key(a, b) -> Key:  # type: ignore[no-untyped-def]
    ra = (round(a[0], 7), round(a[1], 7))
    rb = (round(b[0], 7), round(b[1], 7))
    return (ra, rb) if ra <= rb else (rb, ra)


def _check(d: float, r: float, gray: float) -> bool:
    """True if ``d`` is clearly above ``r``; False if clearly below; else ambiguous."""
    if abs(d - r) <= gray * max(r, 1e-12):
        raise Ambiguous(f"distance {d!r} vs {r!r}")
    return d > r


def _on_arc(ring: Ring, i: int, t: tuple[float, float], r: float, gray: float) -> bool:
    """Is ``t`` (on the circle of radius ``r`` around vertex ``i``) on the vertex's arc: is its
    normal in the vertex's normal cone (both edges on the far side)?"""
    v = ring[i]
    nx, ny = (t[0] - v[0]) / r, (t[1] - v[1]) / r
    for x in (ring[i - 1], ring[(i + 1) % len(ring)]):
        ex, ey = x[0] - v[0], x[1] - v[1]
        dot = nx * ex + ny * ey
        if abs(dot) <= gray * math.hypot(ex, ey):
            raise Ambiguous("tangent point at the end of an arc")
        if dot > 0:
            return False
    return True


def _kept(polys, rings, a, b, tu, tw, r, gray) -> bool:  # type: ignore[no-untyped-def]
    seg = LineString([tu, tw])
    for (k, i), t in ((a, tu), (b, tw)):
        if not _on_arc(rings[k], i, t, r, gray):
            return False
    for j, poly in enumerate(polys):
        shape = poly
        for k, i in (a, b):
            if k == j:  # own obstacle: leave out a small disc around the touched vertex
                shape = shape.difference(Point(rings[k][i]).buffer(0.3 * r, quad_segs=32))
        if shape.is_empty:
            continue
        if not _check(shape.distance(seg), r, gray):
            return False
    return True


def random_convex_map(seed: int, k: int, span: float, gap: float = 0.05) -> list[Ring]:
    """``k`` (or fewer) random convex polygons in general position (random rotations, sizes
    0.5-2), at least ``gap`` apart, centres in ``[0, span]^2``; counter-clockwise."""
    import numpy as np

    from circumnav.world.maps import shapes

    rng = np.random.default_rng(seed)
    out: list[Ring] = []
    polys: list[Polygon] = []
    for _ in range(200):
        if len(out) == k:
            break
        shape = shapes.rotate(shapes.random_convex(rng), float(rng.uniform(0, 2 * math.pi)))
        shape = shapes.place(
            shape,
            float(rng.uniform(0, span)),
            float(rng.uniform(0, span)),
            float(rng.uniform(0.5, 2.0)),
        )
        p = Polygon(shape)
        if all(p.distance(q) >= gap for q in polys):
            out.append([(float(x), float(y)) for x, y in shape])
            polys.append(p)
    return out
