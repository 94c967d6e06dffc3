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
   test or are hidden behind nearby edges or vertices;
3. the survivors are checked exactly: (a) and (b) with exact orientations, and (c) against every
   edge whose bounding box meets the segment's (shapely's STRtree over the edges), with exact
   orientation predicates (:mod:`.predicates`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from circumnav.world.geometry.candidates import candidate_pairs
from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.predicates import orient_points, strictly_between

KIND_BITANGENT = "bitangent"
KIND_CORNER = "corner"
_CHUNK = 200_000  # segment-edge pairs per exact batch: keeps the arrays in cache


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


class _EdgeGrid:
    """Uniform grid over the edges: cell -> edges whose bounding box meets the cell (CSR)."""

    def __init__(self, p: NDArray[np.float64], q: NDArray[np.float64]):
        lo = np.minimum(p, q)
        hi = np.maximum(p, q)
        self.origin = lo.min(axis=0)
        extent = hi.max(axis=0) - self.origin
        area = max(float(extent[0] * extent[1]), 1e-12)
        self.h = max(math.sqrt(area / max(p.shape[0], 1)), float(extent.max()) / 4096, 1e-9)
        self.shape = np.floor(extent / self.h).astype(np.int64) + 1
        c0 = self._cell(lo)
        c1 = self._cell(hi)
        nx = c1[:, 0] - c0[:, 0] + 1
        ny = c1[:, 1] - c0[:, 1] + 1
        edge, k = _expand(np.zeros_like(nx), nx * ny)
        cx = c0[edge, 0] + k % nx[edge]
        cy = c0[edge, 1] + k // nx[edge]
        cell = cx * self.shape[1] + cy
        order = np.argsort(cell, kind="stable")
        self.edges = edge[order]
        self.start = np.searchsorted(cell[order], np.arange(self.shape[0] * self.shape[1] + 1))

    def _cell(self, xy: NDArray[np.float64]) -> NDArray[np.int64]:
        c = np.floor((xy - self.origin) / self.h).astype(np.int64)
        return np.clip(c, 0, self.shape - 1)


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


def _blocked(layout: VertexLayout, a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Step 3 (c): does the open segment ``a b`` meet any edge? Exact.

    Segments march through the edge grid from ``a`` one slab of the dominant axis at a time,
    all segments in step; a blocked segment leaves the march, and most are blocked near ``a``,
    so long hidden segments cost little. Each slab is tested against every edge registered in
    the cells the segment's slab portion can touch (one cell of margin), which is conservative.
    """
    pts = layout.points
    blocked = np.zeros(a.size, dtype=bool)
    if a.size == 0:
        return blocked
    p, q = layout.edge_endpoints()
    grid = _EdgeGrid(p, q)
    h = grid.h
    sa, sb = pts[a], pts[b]
    d = sb - sa
    major = (np.abs(d[:, 1]) > np.abs(d[:, 0])).astype(np.int64)
    rows = np.arange(a.size)
    minor = 1 - major
    # Work in grid units; slabs are the grid's own columns (or rows) along the major axis.
    ua = (sa - grid.origin) / h
    ub = (sb - grid.origin) / h
    a_major, b_major = ua[rows, major], ub[rows, major]
    a_minor, b_minor = ua[rows, minor], ub[rows, minor]
    first = np.floor(np.minimum(a_major, b_major)).astype(np.int64)
    last = np.floor(np.maximum(a_major, b_major)).astype(np.int64)
    span = np.where(b_major != a_major, b_major - a_major, 1.0)
    forward = b_major >= a_major
    nmax = grid.shape - 1
    active = rows
    t = 0
    while active.size:
        active = active[last[active] - first[active] >= t]
        if active.size == 0:
            break
        # March from the ``a`` end so that segments blocked near their source stop early.
        col = np.where(forward[active], first[active] + t, last[active] - t)
        lo_m = np.maximum(col, np.minimum(a_major[active], b_major[active]))
        hi_m = np.minimum(col + 1, np.maximum(a_major[active], b_major[active]))
        f0 = (lo_m - a_major[active]) / span[active]
        f1 = (hi_m - a_major[active]) / span[active]
        m0 = a_minor[active] + f0 * (b_minor[active] - a_minor[active])
        m1 = a_minor[active] + f1 * (b_minor[active] - a_minor[active])
        # A small margin in the minor direction absorbs the float error of m0 and m1.
        r0 = np.floor(np.minimum(m0, m1) - 1e-6).astype(np.int64)
        r1 = np.floor(np.maximum(m0, m1) + 1e-6).astype(np.int64)
        maj = major[active]
        r0 = np.clip(r0, 0, nmax[1 - maj])
        r1 = np.clip(r1, 0, nmax[1 - maj])
        colc = np.clip(col, 0, nmax[maj])
        seg, k = _expand(np.zeros_like(r0), r1 - r0 + 1)
        rr = r0[seg] + k
        cc = colc[seg]
        cx = np.where(maj[seg] == 0, cc, rr)
        cy = np.where(maj[seg] == 0, rr, cc)
        cell = cx * grid.shape[1] + cy
        count = grid.start[cell + 1] - grid.start[cell]
        pair, pos = _expand(grid.start[cell], count)
        s_i = active[seg[pair]]
        e_i = grid.edges[pos]
        for lo in range(0, s_i.size, _CHUNK):
            ss, ee = s_i[lo : lo + _CHUNK], e_i[lo : lo + _CHUNK]
            hit = _hits(sa[ss], sb[ss], p[ee], q[ee])
            blocked[ss[hit]] = True
        active = active[~blocked[active]]
        t += 1
    return blocked


def find_bitangents(layout: VertexLayout) -> BitangentSet:
    """All bitangents and corner segments of a map, exactly by the module's definition."""
    a, b = candidate_pairs(layout)
    corner = layout.convex_corner[a]
    ok = _supports_exact(layout, b, a)
    ok[~corner] &= _supports_exact(layout, a[~corner], b[~corner])
    a, b, corner = a[ok], b[ok], corner[ok]
    ok = ~_blocked(layout, a, b)
    a, b, corner = a[ok], b[ok], corner[ok]
    # Corner pairs have the corner first; plain pairs have u < w. Sort for a stable order.
    order = np.lexsort((b, a))
    return BitangentSet(u=a[order], w=b[order], corner=corner[order])
