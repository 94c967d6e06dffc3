"""Is a travel segment clear of every wall by more than the contact radius?

Used for disc bitangents: the closed segment between two tangent points must stay farther than
the contact radius from every edge except the ones at its own end points (those are settled
analytically by :mod:`.tangents`). A segment that comes exactly within the contact radius of a
third obstacle *grazes* it and does not count, as a point-robot segment through a vertex does not
(Sec 2): the segment splits into two bitangents there. With radius 0 every test is exact
(orientation predicates); otherwise distances are compared with a tolerance far above rounding,
so that the exact lattice ties (a segment running along another obstacle's offset edge) are
grazes.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray

from circumnav.world.geometry.cspace.clip import point_segment_distance
from circumnav.world.geometry.cspace.grown import FloatArray, GrownRings, IntArray
from circumnav.world.geometry.predicates import orient_points

_BATCH = 20_000


def graze_tolerance(rings: GrownRings) -> float:
    """How much closer than the contact radius plus this counts as touching."""
    return max(1e-9 * rings.contact, 1e-12 * rings.scale)


def _on_closed(a: FloatArray, b: FloatArray, p: FloatArray) -> NDArray[np.bool_]:
    """For ``p`` collinear with ``a b``: is it on the closed segment? (exact comparisons)"""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return np.all((lo <= p) & (p <= hi), axis=1)


def segments_meet_exact(
    p: FloatArray, q: FloatArray, a: FloatArray, b: FloatArray
) -> NDArray[np.bool_]:
    """Do the closed segments ``[p, q]`` and ``[a, b]`` share a point? Exact."""
    o1 = orient_points(p, q, a)
    o2 = orient_points(p, q, b)
    o3 = orient_points(a, b, p)
    o4 = orient_points(a, b, q)
    meet = (o1 * o2 < 0) & (o3 * o4 < 0)
    meet |= (o1 == 0) & _on_closed(p, q, a)
    meet |= (o2 == 0) & _on_closed(p, q, b)
    meet |= (o3 == 0) & _on_closed(a, b, p)
    meet |= (o4 == 0) & _on_closed(a, b, q)
    return meet


def segment_distance(p: FloatArray, q: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Float distance between closed segments ``[p, q]`` and ``[a, b]`` (row by row)."""
    d = np.minimum(
        np.minimum(point_segment_distance(p, a, b), point_segment_distance(q, a, b)),
        np.minimum(point_segment_distance(a, p, q), point_segment_distance(b, p, q)),
    )
    r, s = q - p, b - a
    denom = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    w = a - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / denom
        u = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / denom
    cross = (denom != 0.0) & (t > 0.0) & (t < 1.0) & (u > 0.0) & (u < 1.0)
    return np.where(cross, 0.0, d)


class WallIndex:
    """Every edge in an STRtree, for clearance queries of many segments."""

    def __init__(self, rings: GrownRings):
        self.rings = rings
        self.a, self.b = rings.edge_points()
        self.tree = shapely.STRtree(shapely.linestrings(np.stack([self.a, self.b], axis=1)))

    def blocked(self, p: FloatArray, q: FloatArray, own: IntArray) -> NDArray[np.bool_]:
        """Which segments ``[p[i], q[i]]`` come within the contact radius (plus the graze
        tolerance) of an edge other than those listed in ``own[i]``? Exact when R = 0."""
        rings = self.rings
        n = p.shape[0]
        blocked = np.zeros(n, dtype=bool)
        reach = rings.contact + graze_tolerance(rings)
        for lo in range(0, n, _BATCH):
            hi = min(n, lo + _BATCH)
            lines = shapely.linestrings(np.stack([p[lo:hi], q[lo:hi]], axis=1))
            seg, edge = self.tree.query(
                lines, predicate="dwithin", distance=reach + 1e-9 * rings.scale
            )
            seg = seg.astype(np.int64) + lo
            edge = edge.astype(np.int64)
            mine = (own[seg] == edge[:, None]).any(axis=1)
            seg, edge = seg[~mine], edge[~mine]
            ea, eb = self.a[edge], self.b[edge]
            if rings.contact == 0.0:
                hit = segments_meet_exact(p[seg], q[seg], ea, eb)
            else:
                hit = segment_distance(p[seg], q[seg], ea, eb) < reach
            blocked[seg[hit]] = True
        return blocked
