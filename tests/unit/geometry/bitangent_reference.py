"""Brute-force bitangents straight from the definition, for cross-checking the fast code.

Written independently of ``circumnav.world.geometry``: exact arithmetic (every float coordinate
is a dyadic rational, so the whole map is scaled by one power of two to Python integers, and
every predicate is an integer sign; no division), parametric segment intersection (not
orientation tests), and a midpoint point-in-polygon check. O(V^2 * E), with a bounding-box
rejection before each segment test; fast enough for the golden maps (random 50: ~2 s).
"""

from __future__ import annotations

from fractions import Fraction

P = tuple[int, int]


def _cross(ox: int, oy: int, ax: int, ay: int) -> int:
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


def _strictly_between(num: int, den: int) -> bool:
    """0 < num / den < 1 (den != 0)."""
    return 0 < num < den if den > 0 else den < num < 0


def _open_segment_meets(u: P, w: P, p: P, q: P) -> bool:
    """Does the open segment (u, w) meet the closed segment [p, q]?"""
    dx, dy = w[0] - u[0], w[1] - u[1]
    ex, ey = q[0] - p[0], q[1] - p[1]
    denom = _cross(dx, dy, ex, ey)
    fx, fy = p[0] - u[0], p[1] - u[1]
    if denom == 0:
        if _cross(fx, fy, dx, dy) != 0:
            return False  # parallel, not on one line
        # On one line: the parameters of p and q along u -> w, times |w - u|^2.
        dd = dx * dx + dy * dy
        t0 = fx * dx + fy * dy
        t1 = (q[0] - u[0]) * dx + (q[1] - u[1]) * dy
        return min(t0, t1) < dd and max(t0, t1) > 0
    t = _cross(fx, fy, ex, ey)  # over denom: the parameter along (u, w)
    s = _cross(fx, fy, dx, dy)  # over denom: the parameter along [p, q]
    if not _strictly_between(t, denom):
        return False
    return 0 <= s <= denom if denom > 0 else denom <= s <= 0


def _inside(pt: P, ring: list[P]) -> bool:
    """Strictly inside by ray crossing (caller guarantees pt is not on the ring)."""
    x, y = pt
    inside = False
    n = len(ring)
    for i in range(n):
        (x0, y0), (x1, y1) = ring[i], ring[(i + 1) % n]
        if (y0 > y) != (y1 > y):
            # The crossing's x, x0 + (y - y0) (x1 - x0) / (y1 - y0), is right of x.
            num = (x0 - x) * (y1 - y0) + (y - y0) * (x1 - x0)
            if num != 0 and (num > 0) == (y1 > y0):
                inside = not inside
    return inside


def reference_bitangents(
    obstacles: list[list[tuple[float, float]]], boundary: list[tuple[float, float]] | None
) -> tuple[set[frozenset[tuple[float, float]]], set[frozenset[tuple[float, float]]]]:
    """(bitangents, corner segments), each a set of unordered coordinate pairs."""
    given = [list(r) for r in obstacles] + ([list(boundary)] if boundary else [])
    # Float denominators are powers of two: the largest is a common one. Twice it keeps
    # segment midpoints on the integer grid.
    scale = 2 * max(Fraction(c).denominator for r in given for p in r for c in p)
    original: dict[P, tuple[float, float]] = {}

    def exact(p: tuple[float, float]) -> P:
        ip = (int(Fraction(p[0]) * scale), int(Fraction(p[1]) * scale))
        original[ip] = (float(p[0]), float(p[1]))
        return ip

    all_rings = [_ccw([exact(p) for p in ring]) for ring in given]
    n_obs = len(obstacles)
    rings = all_rings[:n_obs]
    outer = all_rings[n_obs] if boundary else None
    verts = [(k, i) for k, r in enumerate(all_rings) for i in range(len(r))]
    edges = [(r[i], r[(i + 1) % len(r)]) for r in all_rings for i in range(len(r))]
    boxes = [(min(p[0], q[0]), max(p[0], q[0]), min(p[1], q[1]), max(p[1], q[1])) for p, q in edges]

    def free(u: P, w: P) -> bool:
        x0, x1 = min(u[0], w[0]), max(u[0], w[0])
        y0, y1 = min(u[1], w[1]), max(u[1], w[1])
        for (p, q), (a, b, c, d) in zip(edges, boxes, strict=True):
            if b < x0 or a > x1 or d < y0 or c > y1:
                continue  # bounding boxes apart: they cannot meet
            if _open_segment_meets(u, w, p, q):
                return False
        mid = ((u[0] + w[0]) // 2, (u[1] + w[1]) // 2)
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
            key = frozenset({original[u], original[w]})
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
