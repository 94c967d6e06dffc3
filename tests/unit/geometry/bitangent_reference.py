"""Brute-force bitangents straight from the definition, for cross-checking the fast code.

Written independently of ``circumnav.world.geometry``: exact :class:`Fraction` arithmetic,
parametric segment intersection (not orientation tests), and a midpoint point-in-polygon check,
O(V^2 * E). Only for small maps.
"""

from __future__ import annotations

from fractions import Fraction

P = tuple[Fraction, Fraction]


def _pt(p: tuple[float, float]) -> P:
    return (Fraction(p[0]), Fraction(p[1]))


def _cross(ox: Fraction, oy: Fraction, ax: Fraction, ay: Fraction) -> Fraction:
    return ox * ay - oy * ax


def _side(a: P, b: P, c: P) -> int:
    v = _cross(b[0] - a[0], b[1] - a[1], c[0] - a[0], c[1] - a[1])
    return (v > 0) - (v < 0)


def _ccw(ring: list[P]) -> list[P]:
    area = sum(
        ring[i][0] * ring[(i + 1) % len(ring)][1] - ring[(i + 1) % len(ring)][0] * ring[i][1]
        for i in range(len(ring))
    )
    return ring if area > 0 else ring[::-1]


def _open_segment_meets(u: P, w: P, p: P, q: P) -> bool:
    """Does the open segment (u, w) meet the closed segment [p, q]?"""
    dx, dy = w[0] - u[0], w[1] - u[1]
    ex, ey = q[0] - p[0], q[1] - p[1]
    denom = _cross(dx, dy, ex, ey)
    fx, fy = p[0] - u[0], p[1] - u[1]
    if denom == 0:
        if _cross(fx, fy, dx, dy) != 0:
            return False  # parallel, not on one line
        dd = dx * dx + dy * dy
        t0 = (fx * dx + fy * dy) / dd
        t1 = ((q[0] - u[0]) * dx + (q[1] - u[1]) * dy) / dd
        lo, hi = min(t0, t1), max(t0, t1)
        return lo < 1 and hi > 0
    t = _cross(fx, fy, ex, ey) / denom
    s = _cross(fx, fy, dx, dy) / denom
    return 0 < t < 1 and 0 <= s <= 1


def _inside(pt: P, ring: list[P]) -> bool:
    """Strictly inside by ray crossing (caller guarantees pt is not on the ring)."""
    x, y = pt
    inside = False
    n = len(ring)
    for i in range(n):
        (x0, y0), (x1, y1) = ring[i], ring[(i + 1) % n]
        if (y0 > y) != (y1 > y):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
            if xc > x:
                inside = not inside
    return inside


def reference_bitangents(
    obstacles: list[list[tuple[float, float]]], boundary: list[tuple[float, float]] | None
) -> tuple[set[frozenset[tuple[float, float]]], set[frozenset[tuple[float, float]]]]:
    """(bitangents, corner segments), each a set of unordered coordinate pairs."""
    rings = [_ccw([_pt(p) for p in ring]) for ring in obstacles]
    outer = _ccw([_pt(p) for p in boundary]) if boundary else None
    all_rings = rings + ([outer] if outer else [])
    verts = [(k, i) for k, r in enumerate(all_rings) for i in range(len(r))]
    edges = [(r[i], r[(i + 1) % len(r)]) for r in all_rings for i in range(len(r))]
    n_obs = len(rings)

    def free(u: P, w: P) -> bool:
        if any(_open_segment_meets(u, w, p, q) for p, q in edges):
            return False
        mid = ((u[0] + w[0]) / 2, (u[1] + w[1]) / 2)
        if any(_inside(mid, r) for r in rings):
            return False
        return outer is None or _inside(mid, outer)

    def supports(k: int, i: int, other: P) -> bool:
        r = all_rings[k]
        v = r[i]
        return _side(v, other, r[i - 1]) * _side(v, other, r[(i + 1) % len(r)]) >= 0

    bit: set[frozenset[tuple[float, float]]] = set()
    corner: set[frozenset[tuple[float, float]]] = set()
    for a in range(len(verts)):
        for b in range(a + 1, len(verts)):
            (k1, i1), (k2, i2) = verts[a], verts[b]
            r1, r2 = all_rings[k1], all_rings[k2]
            u, w = r1[i1], r2[i2]
            if k1 == k2 and (i2 - i1) % len(r1) in (1, len(r1) - 1):
                continue
            key = frozenset({(float(u[0]), float(u[1])), (float(w[0]), float(w[1]))})
            if supports(k1, i1, w) and supports(k2, i2, u) and free(u, w):
                bit.add(key)
                continue
            # Sec 5.1: convex boundary corner -> obstacle vertex supported at the obstacle end.
            for (kc, ic), (ko, io), c, o in (
                ((k1, i1), (k2, i2), u, w),
                ((k2, i2), (k1, i1), w, u),
            ):
                if kc == n_obs and ko < n_obs and outer is not None:
                    convex = _side(outer[ic - 1], c, outer[(ic + 1) % len(outer)]) > 0
                    if convex and supports(ko, io, c) and free(c, o):
                        corner.add(key)
    return bit, corner
