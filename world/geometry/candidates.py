"""Cheap, conservative pruning of vertex pairs before the exact bitangent test.

Nothing here decides that a pair *is* a bitangent; it only throws away pairs that certainly are
not, so that the exact stage (:mod:`.bitangents`) sees a few candidates per vertex instead of
all ``V**2`` pairs. Source vertices are processed in blocks, each block as 2-D numpy arrays.

Three filters, all safe:

* **local support** in floats with a tolerance: a pair is dropped only when the neighbours of an
  endpoint are clearly on strictly opposite sides of the line;
* **angular occlusion**: a ray strictly inside the angular extent (as seen from the source) of an
  edge crosses that edge no farther than the edge's far endpoint, so a target beyond that
  distance, in an angle bin that lies strictly inside the extent, is hidden. Bins are entered
  with a margin much larger than the float error of ``arctan2``;
* **grazing**: a target exactly collinear with, and farther than, another vertex in the same
  direction is hidden by it (touching a vertex disqualifies a bitangent). Suspects are found by
  nearly equal float angles and confirmed with the exact orientation predicate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.predicates import orient_points

_BINS = 2048
_BIN_WIDTH = 2.0 * np.pi / _BINS
_ANGLE_MARGIN = 1e-9
_GRAZE_TOL = 1e-9
# Above this many edges a source only looks at its nearest edges: they do nearly all the
# blocking, and the exact stage catches whatever they miss.
_NEAR_EDGES = 600
_BLOCK_ELEMENTS = 400_000

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def _supports_float(d: FloatArray, e0: FloatArray, e1: FloatArray) -> NDArray[np.bool_]:
    """Float local-support test for directions ``d``; False only when certainly unsupported."""
    c0 = d[..., 0] * e0[..., 1] - d[..., 1] * e0[..., 0]
    c1 = d[..., 0] * e1[..., 1] - d[..., 1] * e1[..., 0]
    scale = np.abs(d[..., 0]) + np.abs(d[..., 1])
    t0 = 1e-9 * scale * (np.abs(e0[..., 0]) + np.abs(e0[..., 1]))
    t1 = 1e-9 * scale * (np.abs(e1[..., 0]) + np.abs(e1[..., 1]))
    opposite = ((c0 > t0) & (c1 < -t1)) | ((c0 < -t0) & (c1 > t1))
    return ~opposite


def _expand(first: IntArray, count: IntArray) -> tuple[IntArray, IntArray]:
    """For ranges ``[first[i], first[i] + count[i])``: (owner index i, value) of every element."""
    total = int(count.sum())
    owner = np.repeat(np.arange(count.size), count)
    value = np.repeat(first, count) + np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    return owner, value


def _block_edges(layout: VertexLayout, sources: IntArray) -> IntArray:
    """For each source row, the edges (by start vertex) used for occlusion: all of them on small
    maps, the nearest ones on big maps; edges incident to the source are replaced by -1."""
    n = layout.n_vertices
    pts = layout.points
    if n <= _NEAR_EDGES:
        edges = np.broadcast_to(np.arange(n), (sources.size, n)).copy()
    else:
        p = pts
        q = pts[layout.nxt]
        o = pts[sources][:, None, :]
        gap = np.minimum(
            np.abs(p[None, :, 0] - o[..., 0]) + np.abs(p[None, :, 1] - o[..., 1]),
            np.abs(q[None, :, 0] - o[..., 0]) + np.abs(q[None, :, 1] - o[..., 1]),
        )
        edges = np.argpartition(gap, _NEAR_EDGES, axis=1)[:, :_NEAR_EDGES]
    incident = (edges == sources[:, None]) | (edges == layout.prv[sources][:, None])
    edges[incident] = -1
    return edges


def _nearest_by_bin(layout: VertexLayout, sources: IntArray, edges: IntArray) -> FloatArray:
    """``(rows, _BINS)``: for each angle bin, the smallest far-endpoint distance of an edge whose
    angular extent strictly contains the bin (inf if none)."""
    pts = layout.points
    rows = sources.size
    valid = edges >= 0
    e = np.where(valid, edges, 0)
    o = pts[sources][:, None, :]
    dp = pts[e] - o
    dq = pts[layout.nxt[e]] - o
    ap = np.arctan2(dp[..., 1], dp[..., 0])
    aq = np.arctan2(dq[..., 1], dq[..., 0])
    delta = np.mod(aq - ap + np.pi, 2.0 * np.pi) - np.pi
    lo = np.mod(np.where(delta > 0, ap, aq), 2.0 * np.pi)
    width = np.abs(delta)
    far = np.maximum(np.hypot(dp[..., 0], dp[..., 1]), np.hypot(dq[..., 0], dq[..., 1]))
    # An edge seen (almost) pi wide runs (almost) through the source: no safe statement.
    ok = valid & (width < np.pi - 1e-6)
    first = np.floor((lo + _ANGLE_MARGIN) / _BIN_WIDTH).astype(np.int64) + 1
    last = np.floor((lo + width - _ANGLE_MARGIN) / _BIN_WIDTH).astype(np.int64) - 1
    count = np.where(ok, np.maximum(last - first + 1, 0), 0).ravel()
    nearest = np.full(rows * _BINS, np.inf)
    if count.sum():
        owner, b = _expand(first.ravel(), count)
        row = owner // edges.shape[1]
        np.minimum.at(nearest, row * _BINS + np.mod(b, _BINS), far.ravel()[owner])
    return nearest.reshape(rows, _BINS)


def _graze_suspects(
    layout: VertexLayout,
    sources: IntArray,
    edges: IntArray,
    row: IntArray,
    target: IntArray,
    angle: FloatArray,
    dist: FloatArray,
) -> tuple[IntArray, IntArray]:
    """Pairs ``(candidate index, vertex)`` where the vertex may lie on the candidate segment:
    nearly the same angle from the source, and nearer."""
    pts = layout.points
    rows, _width = edges.shape
    valid = edges >= 0
    verts = np.where(valid, edges, 0)
    dv = pts[verts] - pts[sources][:, None, :]
    av = np.mod(np.arctan2(dv[..., 1], dv[..., 0]), 2.0 * np.pi)
    dvd = np.hypot(dv[..., 0], dv[..., 1])
    # One sorted key space for all rows: angles live in [0, 2 pi) < 8.
    key = np.where(valid, av + 8.0 * np.arange(rows)[:, None], -1.0).ravel()
    order = np.argsort(key)
    key = key[order]
    tkey = angle + 8.0 * row
    left = np.searchsorted(key, tkey - _GRAZE_TOL, side="left")
    right = np.searchsorted(key, tkey + _GRAZE_TOL, side="right")
    cand, pos = _expand(left, right - left)
    flat = order[pos]
    near = dvd.ravel()[flat] < dist[cand] * (1.0 - 1e-12)
    cand, flat = cand[near], flat[near]
    return cand, verts.ravel()[flat]


def candidate_pairs(layout: VertexLayout) -> tuple[IntArray, IntArray]:
    """Pairs ``(a, b)`` that may be bitangents (``a < b``) or corner segments (``a`` the boundary
    corner, ``b`` an obstacle vertex): a superset of the answer, each pair once."""
    pts = layout.points
    n = layout.n_vertices
    eligible = layout.bitangent_eligible
    corner = layout.convex_corner
    on_obstacle = layout.owner >= 0
    e0 = pts[layout.prv] - pts
    e1 = pts[layout.nxt] - pts
    sources = np.flatnonzero(eligible | corner)
    block = max(1, _BLOCK_ELEMENTS // max(n, 1))
    out_a: list[IntArray] = []
    out_b: list[IntArray] = []
    sus_pair: list[IntArray] = []
    sus_vertex: list[IntArray] = []
    offset = 0
    ids = np.arange(n)
    for start in range(0, sources.size, block):
        src = sources[start : start + block]
        is_corner = corner[src]
        mask = np.where(
            is_corner[:, None],
            (eligible & on_obstacle)[None, :],
            eligible[None, :] & (ids[None, :] > src[:, None]),
        )
        r = np.arange(src.size)
        plain = ~is_corner
        mask[r[plain], layout.nxt[src[plain]]] = False
        mask[r[plain], layout.prv[src[plain]]] = False
        row, target = np.nonzero(mask)
        if row.size == 0:
            continue
        s = src[row]
        d = pts[target] - pts[s]
        ok = _supports_float(-d, e0[target], e1[target])
        ok &= is_corner[row] | _supports_float(d, e0[s], e1[s])
        row, target, d = row[ok], target[ok], d[ok]
        if row.size == 0:
            continue
        edges = _block_edges(layout, src)
        nearest = _nearest_by_bin(layout, src, edges)
        angle = np.mod(np.arctan2(d[:, 1], d[:, 0]), 2.0 * np.pi)
        dist = np.hypot(d[:, 0], d[:, 1])
        tb = np.minimum(np.floor(angle / _BIN_WIDTH).astype(np.int64), _BINS - 1)
        ok = dist <= nearest[row, tb] * (1.0 + 1e-9)
        row, target, angle, dist = row[ok], target[ok], angle[ok], dist[ok]
        cand, vertex = _graze_suspects(layout, src, edges, row, target, angle, dist)
        out_a.append(src[row])
        out_b.append(target)
        sus_pair.append(cand + offset)
        sus_vertex.append(vertex)
        offset += row.size
    if not out_a:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    a = np.concatenate(out_a)
    b = np.concatenate(out_b)
    cand = np.concatenate(sus_pair)
    vertex = np.concatenate(sus_vertex)
    keep = np.ones(a.size, dtype=bool)
    if cand.size:
        pa, pb, pv = pts[a[cand]], pts[b[cand]], pts[vertex]
        collinear = orient_points(pa, pb, pv) == 0
        same_side = np.einsum("ij,ij->i", pv - pa, pb - pa) > 0
        keep[cand[collinear & same_side]] = False
    return a[keep], b[keep]
