"""Cheap, conservative pruning of vertex pairs before the exact bitangent test.

Nothing here decides that a pair *is* a bitangent; it only throws away pairs that certainly are
not, so that the exact stage (:mod:`.bitangents`) sees a few candidates per vertex instead of
all ``V**2`` pairs. Source vertices are processed in blocks, each block as 2-D numpy arrays whose
second axis runs over *groups* (the obstacles, and the boundary as one more group), not vertices.

For each source ``u`` an **angular horizon** is built from its ``_NEAR_GROUPS`` nearest
obstacles: ``H[bin]`` is the smallest far distance of an obstacle whose direction set, seen from
``u``, contains the angle bin strictly (with a margin much larger than the float error of
``arctan2``). The direction set of a polygon ``O`` with ``u`` outside its convex hull is the arc
spanned by the directions of its strictly convex vertices (they include every extreme point of
the hull, and the polygon is connected), and the arc is known to be that when it is narrower
than ``pi``; a ray from ``u`` strictly inside it meets ``O`` no farther than ``O``'s farthest
vertex. So a vertex beyond ``H`` in its bin is hidden: the open segment to it meets ``O``.

Filters, all safe:

* **whole groups**: a group whose bounding circle, seen from ``u``, lies beyond the horizon in
  every bin it can span (range maximum over a sparse table) is dropped before any vertex pair of
  it is formed: that is most of the ``V**2`` pairs;
* **local support** in floats with a tolerance: a pair is dropped only when the neighbours of an
  endpoint are clearly on strictly opposite sides of the line;
* **horizon** per vertex pair, as above, from both ends (every target is a source too);
* **grazing**: a target exactly collinear with, and farther than, a vertex of a nearby obstacle
  in the same direction is hidden by it (touching a vertex disqualifies a bitangent). Suspects
  are found by nearly equal float angles and confirmed with the exact orientation predicate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.predicates import orient_points

_BINS = 512
_BIN_WIDTH = 2.0 * np.pi / _BINS
_LEVELS = _BINS.bit_length()  # sparse-table levels: spans 1, 2, 4, ..., _BINS
_ANGLE_MARGIN = 1e-9
_GRAZE_TOL = 1e-9
# Obstacles that build a source's horizon: the nearest ones do nearly all the hiding, and the
# exact stage catches whatever they miss.
_NEAR_GROUPS = 128
# Of those, the nearest few whose vertices are checked for grazes.
_GRAZE_GROUPS = 16
_BLOCK_ELEMENTS = 200_000

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def _supports_float(
    dx: FloatArray,
    dy: FloatArray,
    e0x: FloatArray,
    e0y: FloatArray,
    e1x: FloatArray,
    e1y: FloatArray,
    slack: FloatArray | float = 0.0,
) -> NDArray[np.bool_]:
    """Float local-support test for directions ``d``; False only when certainly unsupported,
    even after turning the line by any angle whose sine is below ``slack``."""
    c0 = dx * e0y - dy * e0x
    c1 = dx * e1y - dy * e1x
    scale = (1e-9 + slack) * (np.abs(dx) + np.abs(dy))
    t0 = scale * (np.abs(e0x) + np.abs(e0y))
    t1 = scale * (np.abs(e1x) + np.abs(e1y))
    opposite = ((c0 > t0) & (c1 < -t1)) | ((c0 < -t0) & (c1 > t1))
    return ~opposite


def _bin(angle: FloatArray) -> IntArray:
    """Bin of angles in ``[0, 2 pi]`` (2 pi itself, a rounding artefact, goes to the last)."""
    return np.minimum(np.floor(angle / _BIN_WIDTH).astype(np.int64), _BINS - 1)


def _expand(first: IntArray, count: IntArray) -> tuple[IntArray, IntArray]:
    """For ranges ``[first[i], first[i] + count[i])``: (owner index i, value) of every element."""
    total = int(count.sum())
    owner = np.repeat(np.arange(count.size), count)
    value = np.repeat(first, count) + np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    return owner, value


class _Groups:
    """Per group (obstacles, then the boundary if any): vertex range, bounding circle, and the
    strictly convex vertices (the bitangent-eligible ones), padded with -1."""

    def __init__(self, layout: VertexLayout):
        pts = layout.points
        offsets = np.asarray(layout.offsets, dtype=np.int64)
        self.n = len(offsets) - 1 if layout.has_boundary else layout.n_obstacles
        self.first = offsets[: self.n]
        self.last = offsets[1 : self.n + 1] - 1
        group = np.repeat(np.arange(self.n), offsets[1 : self.n + 1] - offsets[: self.n])
        self.of_vertex = np.full(layout.n_vertices, -1, dtype=np.int64)
        self.of_vertex[: group.size] = group
        lo = np.minimum.reduceat(pts[: group.size], self.first, axis=0)
        hi = np.maximum.reduceat(pts[: group.size], self.first, axis=0)
        self.centre = 0.5 * (lo + hi)
        rad = np.hypot(*(pts[: group.size] - self.centre[group]).T)
        # Inflated far beyond the float error, so that every vertex is inside its circle.
        self.radius = np.maximum.reduceat(rad, self.first) * (1.0 + 1e-9) + 1e-12
        self.boundary = layout.has_boundary
        eligible = np.flatnonzero(layout.bitangent_eligible[: group.size])
        eg = group[eligible]
        count = np.bincount(eg, minlength=self.n)
        self.elig_start = np.concatenate(([0], np.cumsum(count)))
        self.eligible = eligible  # sorted by vertex id, hence by group
        width = max(int(count.max()) if count.size else 0, 1)
        self.convex = np.full((self.n, width), -1, dtype=np.int64)
        slot = np.arange(eligible.size) - self.elig_start[eg]
        self.convex[eg, slot] = eligible
        self.convex_t = np.ascontiguousarray(self.convex.T)


def _horizon(
    layout: VertexLayout, groups: _Groups, src: IntArray, gap: FloatArray
) -> tuple[FloatArray, IntArray]:
    """``(rows, _BINS)`` horizon of each source (inf where nothing is known), and the nearest
    ``_GRAZE_GROUPS`` groups of each source ``(rows, k)``."""
    x, y = layout.points[:, 0], layout.points[:, 1]
    rows = src.size
    gap = gap.copy()
    own = groups.of_vertex[src]
    has_own = own >= 0
    gap[np.flatnonzero(has_own), own[has_own]] = np.inf
    if groups.boundary:
        gap[:, groups.n - 1] = np.inf  # the boundary surrounds every source: never a blocker
    k = min(_NEAR_GROUPS, groups.n)
    if k < groups.n:
        kth = sorted({min(_GRAZE_GROUPS, k) - 1, k - 1})
        near = np.argpartition(gap, kth, axis=1)[:, :k]
    else:
        near = np.broadcast_to(np.arange(groups.n), (rows, groups.n))
    usable = np.isfinite(np.take_along_axis(gap, near, axis=1))
    verts = groups.convex_t[:, near]  # (width, rows, k): reductions run over the first axis
    valid = verts >= 0
    v = np.where(valid, verts, 0)
    dx = x[v] - x[src][:, None]
    dy = y[v] - y[src][:, None]
    ang = np.arctan2(dy, dx)
    ref = ang[0]
    rel = np.mod(ang - ref + np.pi, 2.0 * np.pi) - np.pi
    lo = np.where(valid, rel, np.inf).min(axis=0)
    hi = np.where(valid, rel, -np.inf).max(axis=0)
    far = np.where(valid, np.hypot(dx, dy), 0.0).max(axis=0)
    width = hi - lo
    # At least one vertex; and an arc of pi or more may mean the source is inside the hull.
    ok = usable & valid[0] & (width < np.pi - 1e-6)
    width = np.where(ok, width, 0.0)
    start = np.where(ok, ref + lo, 0.0)
    first = np.floor((start + _ANGLE_MARGIN) / _BIN_WIDTH).astype(np.int64) + 1
    last = np.floor((start + width - _ANGLE_MARGIN) / _BIN_WIDTH).astype(np.int64) - 1
    count = np.where(ok, np.maximum(last - first + 1, 0), 0).ravel()
    horizon = np.full(rows * _BINS, np.inf)
    if count.sum():
        owner, b = _expand(first.ravel(), count)
        row = owner // near.shape[1]
        np.minimum.at(horizon, row * _BINS + np.mod(b, _BINS), far.ravel()[owner])
    return horizon.reshape(rows, _BINS), near[:, : min(_GRAZE_GROUPS, k)]


def _range_max_table(horizon: FloatArray, levels: int, buffer: FloatArray) -> FloatArray:
    """Sparse table ``(levels, rows, 2 * _BINS)`` over the horizon repeated twice (for arcs that
    wrap past angle 0): ``t[k, r, i]`` is the maximum of bins ``i .. i + 2**k - 1`` (inf past
    the end). Written into ``buffer`` (reused across blocks: allocating it is the slow part)."""
    rows = horizon.shape[0]
    table = buffer[:levels, :rows]
    table[0, :, :_BINS] = horizon
    table[0, :, _BINS:] = horizon
    for k in range(1, levels):
        h = 1 << (k - 1)
        np.maximum(table[k - 1, :, :-h], table[k - 1, :, h:], out=table[k, :, :-h])
        table[k, :, -h:] = np.inf
    return table


def _visible_groups(
    groups: _Groups,
    horizon: FloatArray,
    dcx: FloatArray,
    dcy: FloatArray,
    dist: FloatArray,
    buffer: FloatArray,
) -> NDArray[np.bool_]:
    """``(rows, groups)``: False where the group's bounding circle lies wholly beyond the
    horizon, so that none of its vertices can be seen."""
    rows = horizon.shape[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = groups.radius[None, :] / dist
    far_off = ratio < 1.0 - 1e-6
    half = np.arcsin(np.where(far_off, ratio, 0.0))
    centre = np.arctan2(dcy, dcx)
    b0 = np.floor((centre - half - _ANGLE_MARGIN) / _BIN_WIDTH).astype(np.int64)
    b1 = np.floor((centre + half + _ANGLE_MARGIN) / _BIN_WIDTH).astype(np.int64)
    span = b1 - b0 + 1
    narrow = far_off & (span < _BINS)
    span = np.where(narrow, span, 1)
    b0 = np.mod(b0, _BINS)
    level = np.zeros(span.shape, dtype=np.int64)
    levels = int(span.max()).bit_length()
    for k in range(1, levels):
        level += span >= (1 << k)
    table = _range_max_table(horizon, levels, buffer)
    r = np.arange(rows)[:, None]
    top = np.maximum(table[level, r, b0], table[level, r, b0 + span - (np.int64(1) << level)])
    nearest = (dist - groups.radius[None, :]) * (1.0 - 1e-9)
    hidden = narrow & (nearest > top * (1.0 + 1e-9))
    return ~hidden


def _grazed(
    layout: VertexLayout,
    sources: IntArray,
    verts: IntArray,
    row: IntArray,
    target: IntArray,
    angle: FloatArray,
    dist: FloatArray,
) -> NDArray[np.bool_]:
    """For candidates ``(sources[row], target)``: True where one of the vertices ``verts[row]``
    lies exactly on the open segment (confirmed exactly). Suspects: nearly the same angle from
    the source, and nearer."""
    pts = layout.points
    x, y = pts[:, 0], pts[:, 1]
    rows = verts.shape[0]
    valid = verts >= 0
    v = np.where(valid, verts, 0)
    dvx = x[v] - x[sources][:, None]
    dvy = y[v] - y[sources][:, None]
    av = np.mod(np.arctan2(dvy, dvx), 2.0 * np.pi)
    # One sorted key space for all rows: angles live in [0, 2 pi) < 8.
    key = np.where(valid, av + 8.0 * np.arange(rows)[:, None], -1.0).ravel()
    order = np.argsort(key)
    key = key[order]
    tkey = angle + 8.0 * row
    left = np.searchsorted(key, tkey - _GRAZE_TOL, side="left")
    right = np.searchsorted(key, tkey + _GRAZE_TOL, side="right")
    cand, pos = _expand(left, right - left)
    flat = order[pos]
    near = np.hypot(dvx, dvy).ravel()[flat] < dist[cand] * (1.0 - 1e-12)
    cand, vertex = cand[near], v.ravel()[flat[near]]
    hidden = np.zeros(row.size, dtype=bool)
    if cand.size:
        pa, pb, pv = pts[sources[row[cand]]], pts[target[cand]], pts[vertex]
        collinear = orient_points(pa, pb, pv) == 0
        same_side = np.einsum("ij,ij->i", pv - pa, pb - pa) > 0
        hidden[cand[collinear & same_side]] = True
    return hidden


def candidate_pairs(layout: VertexLayout, radius: float = 0.0) -> tuple[IntArray, IntArray]:
    """Pairs ``(a, b)`` that may be bitangents (``a < b``) or corner segments (``a`` the boundary
    corner, ``b`` an obstacle vertex): a superset of the answer, each pair once.

    With ``radius > 0`` the support test allows the line to turn by ``asin(2 radius / |ab|)``:
    the pairs whose inner disc tangents may support both ends (:mod:`.cspace.tangents`).

    Pairs are formed from ``a``'s side (groups ``a`` can see, then each vertex), and then also
    checked against ``b``'s horizon, which is stored for every source (float32, rounded up).
    """
    pts = layout.points
    x, y = pts[:, 0], pts[:, 1]
    n = layout.n_vertices
    eligible = layout.bitangent_eligible
    corner = layout.convex_corner
    e0x, e0y = x[layout.prv] - x, y[layout.prv] - y
    e1x, e1y = x[layout.nxt] - x, y[layout.nxt] - y
    sources = np.flatnonzero(eligible | corner)
    empty = np.zeros(0, dtype=np.int64)
    if sources.size == 0 or n == 0:
        return empty, empty
    groups = _Groups(layout)
    row_of = np.full(n, -1, dtype=np.int64)
    row_of[sources] = np.arange(sources.size)
    block = max(1, _BLOCK_ELEMENTS // max(groups.n, 1))
    buffer = np.empty((_LEVELS, min(block, sources.size), 2 * _BINS))
    horizons = np.empty((sources.size, _BINS), dtype=np.float32)
    gid = np.arange(groups.n)
    out_a: list[IntArray] = []
    out_b: list[IntArray] = []
    for start in range(0, sources.size, block):
        src = sources[start : start + block]
        is_corner = corner[src]
        dcx = groups.centre[None, :, 0] - x[src][:, None]
        dcy = groups.centre[None, :, 1] - y[src][:, None]
        dist = np.hypot(dcx, dcy)
        horizon, near = _horizon(layout, groups, src, dist - groups.radius[None, :])
        # Rounded up, so that the stored horizon never hides more than the exact one.
        horizons[start : start + src.size] = (horizon * (1.0 + 1e-6)).astype(np.float32)
        # Targets: plain sources pair with larger ids, corner sources with obstacle vertices.
        wanted = np.where(
            is_corner[:, None],
            gid[None, :] < layout.n_obstacles,
            groups.last[None, :] > src[:, None],
        )
        wanted &= _visible_groups(groups, horizon, dcx, dcy, dist, buffer)
        row, g = np.nonzero(wanted)
        count = groups.elig_start[g + 1] - groups.elig_start[g]
        pair, pos = _expand(groups.elig_start[g], count)
        row = row[pair]
        target = groups.eligible[pos]
        s = src[row]
        plain = ~is_corner[row]
        keep = ~plain | ((target > s) & (target != layout.nxt[s]) & (target != layout.prv[s]))
        row, target, s = row[keep], target[keep], s[keep]
        dx, dy = x[target] - x[s], y[target] - y[s]
        slack = 0.0
        if radius > 0.0:
            slack = np.minimum(2.0 * radius * (1.0 + 1e-6) / np.hypot(dx, dy) + 1e-12, 2.0)
        ok = _supports_float(-dx, -dy, e0x[target], e0y[target], e1x[target], e1y[target], slack)
        ok &= is_corner[row] | _supports_float(dx, dy, e0x[s], e0y[s], e1x[s], e1y[s], slack)
        row, target, dx, dy = row[ok], target[ok], dx[ok], dy[ok]
        if row.size == 0:
            continue
        angle = np.mod(np.arctan2(dy, dx), 2.0 * np.pi)
        dist_t = np.hypot(dx, dy)
        ok = dist_t <= horizon[row, _bin(angle)] * (1.0 + 1e-9)
        row, target, angle, dist_t = row[ok], target[ok], angle[ok], dist_t[ok]
        verts = groups.convex_t[:, near].transpose(1, 2, 0).reshape(src.size, -1)
        hidden = _grazed(layout, src, verts, row, target, angle, dist_t)
        out_a.append(src[row[~hidden]])
        out_b.append(target[~hidden])
    if not out_a:
        return empty, empty
    a = np.concatenate(out_a)
    b = np.concatenate(out_b)
    # The same horizon test from the other end (every target is a source too).
    dx, dy = x[a] - x[b], y[a] - y[b]
    back = np.mod(np.arctan2(dy, dx), 2.0 * np.pi)
    ok = np.hypot(dx, dy) <= horizons[row_of[b], _bin(back)] * (1.0 + 1e-9)
    return a[ok], b[ok]
