"""The bitangents of a map: the segments robots travel between obstacles (Sec 2, Sec 4.5).

**Definition.** A segment between two obstacle vertices ``u`` and ``w``, not itself a polygon
edge, is a bitangent when (a) the line ``uw`` supports ``u``'s polygon locally at ``u`` (both
neighbours of ``u`` lie on one closed side of the line), (b) the same holds at ``w``, and (c) the
open segment meets no obstacle at all: touching a vertex, running along an edge or crossing an
interior disqualifies it. ``u`` and ``w`` may belong to the same non-convex obstacle (Fig 4). The
outer boundary counts as an obstacle whose outside is solid. A *convex corner* of the boundary
additionally gets ``"corner"`` segments to every obstacle vertex ``w`` where (b) and (c) hold
(Sec 5.1, last paragraph).

**Algorithm.** Exact answers with numpy-sized work:

1. only strictly convex obstacle corners (and strictly reflex boundary vertices) can carry a
   bitangent;
2. :mod:`.candidates` discards, conservatively and in bulk, pairs that fail the local support
   test or are hidden behind nearby obstacles (an angular horizon per source vertex, used from
   both ends of a pair) or vertices (grazes);
3. the survivors are checked exactly: (a) and (b) with exact orientations, and (c) against every
   edge of every obstacle whose bounding box the segment may cross (shapely's STRtree over the
   obstacle boxes, then float tests that only drop certain misses), with exact orientation
   predicates (:mod:`.predicates`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from circumnav.world.geometry.candidates import candidate_pairs
from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.predicates import orient_points, strictly_between

KIND_BITANGENT = "bitangent"
KIND_CORNER = "corner"
_SEGMENTS = 20_000  # segments per STRtree query and exact batch: bounds the memory


@dataclass(frozen=True)
class BitangentSet:
    """Undirected segments ``(u[i], w[i])``, each listed once. ``corner[i]`` marks the Sec 5.1
    corner segments, whose ``u`` is the boundary corner; for the others ``u < w``."""

    u: NDArray[np.int64]
    w: NDArray[np.int64]
    corner: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.u.shape[0])


def _supports_exact(
    layout: VertexLayout, a: NDArray[np.int64], b: NDArray[np.int64]
) -> NDArray[np.bool_]:
    """Exact test (a) at ``a`` for the lines ``a b``: neighbours on one closed side."""
    pts = layout.points
    s0 = orient_points(pts[a], pts[b], pts[layout.prv[a]])
    s1 = orient_points(pts[a], pts[b], pts[layout.nxt[a]])
    return s0 * s1 >= 0


def _expand(
    first: NDArray[np.int64], count: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    total = int(count.sum())
    owner = np.repeat(np.arange(count.size), count)
    value = np.repeat(first, count) + np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    return owner, value


def _hits(
    sa: NDArray[np.float64],
    sb: NDArray[np.float64],
    ep: NDArray[np.float64],
    eq: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """Exact: does the open segment ``sa sb`` meet the closed edge ``ep eq``?"""
    o1 = orient_points(sa, sb, ep)
    o2 = orient_points(sa, sb, eq)
    # Proper crossing, or an edge endpoint strictly inside the open segment (a graze or a
    # collinear overlap). An endpoint of the segment lying on an edge is impossible in a
    # valid map except for the segment's own incident edges, where it is harmless.
    hit = ((o1 == 0) & strictly_between(sa, sb, ep)) | ((o2 == 0) & strictly_between(sa, sb, eq))
    cross = (o1 * o2) < 0
    if cross.any():
        idx = np.flatnonzero(cross)
        o3 = orient_points(ep[idx], eq[idx], sa[idx])
        o4 = orient_points(ep[idx], eq[idx], sb[idx])
        hit[idx[(o3 * o4) < 0]] = True
    return hit


def _items(layout: VertexLayout) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Runs of consecutive edges indexed together: each obstacle's edges, and every boundary
    edge on its own (the boundary's box would hold every segment). ``(first edge, count)``."""
    k = layout.n_obstacles
    first = np.asarray(layout.offsets[:k], dtype=np.int64)
    offsets = np.asarray(layout.offsets[: k + 1], dtype=np.int64)
    count = np.asarray(offsets[1:] - offsets[:-1], dtype=np.int64)
    if layout.has_boundary:
        edges = np.arange(layout.offsets[k], layout.offsets[k + 1], dtype=np.int64)
        first = np.concatenate((first, edges))
        count = np.concatenate((count, np.ones_like(edges)))
    return first, count


def _clear_of(
    ax: NDArray[np.float64],
    ay: NDArray[np.float64],
    dx: NDArray[np.float64],
    dy: NDArray[np.float64],
    px: NDArray[np.float64],
    py: NDArray[np.float64],
) -> NDArray[np.int64]:
    """Float side of points ``p`` of the line through ``a`` with direction ``d``: +1 or -1 where
    certainly strictly on that side, 0 where it may be on the line (a tolerance far above the
    float error of the determinant)."""
    ex, ey = px - ax, py - ay
    det = dx * ey - dy * ex
    tol = 1e-10 * (np.abs(dx) + np.abs(dy)) * (np.abs(ex) + np.abs(ey))
    return (det > tol).astype(np.int64) - (det < -tol)


def blocked_segments(
    layout: VertexLayout, a: NDArray[np.int64], b: NDArray[np.int64]
) -> NDArray[np.bool_]:
    """Step 3 (c): does the open segment ``a b`` meet any edge? Exact.

    An STRtree over the obstacles' bounding boxes (boundary edges one by one) gives the boxes
    that overlap a segment's box; a float test with a wide tolerance drops boxes whose corners
    are all strictly on one side of the segment's line, then edges whose endpoints are, or whose
    line has both segment ends strictly on one side. Every remaining edge is tested with exact
    orientation predicates. The float tests only drop edges that certainly miss the segment, so
    the answer is the exact test against every edge.
    """
    blocked = np.zeros(a.size, dtype=bool)
    if a.size == 0:
        return blocked
    pts = layout.points
    x, y = pts[:, 0], pts[:, 1]
    p, q = layout.edge_endpoints()
    first, count = _items(layout)
    ends = first + count - 1
    # Box of each item: its edges' endpoints are its vertices (a boundary edge: two vertices).
    lo = np.minimum(np.minimum.reduceat(p, first, axis=0), np.minimum(p[first], q[ends]))
    hi = np.maximum(np.maximum.reduceat(p, first, axis=0), np.maximum(p[first], q[ends]))
    tree = shapely.STRtree(shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))
    sa, sb = pts[a], pts[b]
    slo, shi = np.minimum(sa, sb), np.maximum(sa, sb)
    for start in range(0, a.size, _SEGMENTS):
        stop = min(start + _SEGMENTS, a.size)
        boxes = shapely.box(
            slo[start:stop, 0], slo[start:stop, 1], shi[start:stop, 0], shi[start:stop, 1]
        )
        seg, item = tree.query(boxes)
        seg += start
        ax, ay = x[a[seg]], y[a[seg]]
        dx, dy = x[b[seg]] - ax, y[b[seg]] - ay
        side = np.zeros(seg.size, dtype=np.int64)
        mixed = np.zeros(seg.size, dtype=bool)
        for cx, cy in ((lo, lo), (lo, hi), (hi, lo), (hi, hi)):
            s = _clear_of(ax, ay, dx, dy, cx[item, 0], cy[item, 1])
            mixed |= (s == 0) | (s * side < 0)
            side = np.where(side == 0, s, side)
        seg, item = seg[mixed], item[mixed]
        pair, edge = _expand(first[item], count[item])
        seg = seg[pair]
        ax, ay = x[a[seg]], y[a[seg]]
        bx, by = x[b[seg]], y[b[seg]]
        px, py = x[edge], y[edge]
        qx, qy = x[layout.nxt[edge]], y[layout.nxt[edge]]
        s1 = _clear_of(ax, ay, bx - ax, by - ay, px, py)
        s2 = _clear_of(ax, ay, bx - ax, by - ay, qx, qy)
        maybe = s1 * s2 <= 0
        s3 = _clear_of(px, py, qx - px, qy - py, ax, ay)
        s4 = _clear_of(px, py, qx - px, qy - py, bx, by)
        maybe &= ((s1 == 0) | (s2 == 0)) | (s3 * s4 <= 0)
        seg, edge = seg[maybe], edge[maybe]
        hit = _hits(pts[a[seg]], pts[b[seg]], p[edge], q[edge])
        blocked[seg[hit]] = True
    return blocked


def find_bitangents(layout: VertexLayout) -> BitangentSet:
    """All bitangents and corner segments of a map, exactly by the module's definition."""
    a, b = candidate_pairs(layout)
    corner = layout.convex_corner[a]
    ok = _supports_exact(layout, b, a)
    ok[~corner] &= _supports_exact(layout, a[~corner], b[~corner])
    a, b, corner = a[ok], b[ok], corner[ok]
    ok = ~blocked_segments(layout, a, b)
    a, b, corner = a[ok], b[ok], corner[ok]
    # Corner pairs have the corner first; plain pairs have u < w. Sort for a stable order.
    order = np.lexsort((b, a))
    return BitangentSet(u=a[order], w=b[order], corner=corner[order])
