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
from numpy.typing import NDArray

from circumnav.world.geometry.candidates import candidate_pairs
from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.predicates import orient_points, strictly_between
from circumnav.world.geometry.segments import EdgeFilter

KIND_BITANGENT = "bitangent"
KIND_CORNER = "corner"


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


def blocked_segments(
    layout: VertexLayout, a: NDArray[np.int64], b: NDArray[np.int64]
) -> NDArray[np.bool_]:
    """Step 3 (c): does the open segment ``a b`` meet any edge? Exact.

    :class:`~.segments.EdgeFilter` gives the edges a segment may touch (an STRtree over the
    obstacles' bounding boxes, then float tests that only drop edges that certainly miss it);
    each of them is tested with exact orientation predicates, so the answer is the exact test
    against every edge.
    """
    blocked = np.zeros(a.size, dtype=bool)
    if a.size == 0:
        return blocked
    pts = layout.points
    edges = EdgeFilter(layout)
    for seg, edge in edges.candidates(pts[a], pts[b]):
        hit = _hits(pts[a[seg]], pts[b[seg]], edges.p[edge], edges.q[edge])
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
