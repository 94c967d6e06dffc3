"""Which edges of a map a segment may touch: a conservative filter in front of exact tests.

Both the bitangent rule (:mod:`.bitangents`: a segment that touches any edge is not a bitangent)
and the line-of-sight rule (:mod:`.sight`: a segment that enters an obstacle is blocked) end in
exact orientation predicates on (segment, edge) pairs. Testing every pair would be O(segments x
edges); :class:`EdgeFilter` gives the pairs worth testing and drops only edges that certainly
miss the segment, so the exact answer over its pairs is the exact answer over all edges.

It is built once per map (an STRtree over the obstacles' bounding boxes, boundary edges one by
one since the boundary's box would hold every segment) and queried many times.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import shapely
from numpy.typing import NDArray

from circumnav.world.geometry.layout import VertexLayout

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Segments per STRtree query and exact batch: bounds the memory.
CHUNK = 20_000


def expand(first: IntArray, count: IntArray) -> tuple[IntArray, IntArray]:
    """``(owner, value)``: for each ``i``, the values ``first[i] .. first[i] + count[i] - 1``."""
    total = int(count.sum())
    owner = np.repeat(np.arange(count.size), count)
    value = np.repeat(first, count) + np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    return owner, value


def _items(layout: VertexLayout) -> tuple[IntArray, IntArray]:
    """Runs of consecutive edges indexed together: each obstacle's edges, and every boundary
    edge on its own. ``(first edge, count)``."""
    k = layout.n_obstacles
    first = np.asarray(layout.offsets[:k], dtype=np.int64)
    offsets = np.asarray(layout.offsets[: k + 1], dtype=np.int64)
    count = np.asarray(offsets[1:] - offsets[:-1], dtype=np.int64)
    if layout.has_boundary:
        edges = np.arange(layout.offsets[k], layout.offsets[k + 1], dtype=np.int64)
        first = np.concatenate((first, edges))
        count = np.concatenate((count, np.ones_like(edges)))
    return first, count


def side_of(
    ax: FloatArray, ay: FloatArray, dx: FloatArray, dy: FloatArray, px: FloatArray, py: FloatArray
) -> IntArray:
    """Float side of points ``p`` of the line through ``a`` with direction ``d``: +1 or -1 where
    certainly strictly on that side, 0 where it may be on the line (a tolerance far above the
    float error of the determinant)."""
    ex, ey = px - ax, py - ay
    det = dx * ey - dy * ex
    tol = 1e-10 * (np.abs(dx) + np.abs(dy)) * (np.abs(ex) + np.abs(ey))
    return (det > tol).astype(np.int64) - (det < -tol)


class EdgeFilter:
    """The edges of ``layout`` that segments may touch (see the module doc)."""

    def __init__(self, layout: VertexLayout):
        self.layout = layout
        first, count = _items(layout)
        self._first, self._count = first, count
        p, q = layout.edge_endpoints()
        self.p, self.q = p, q
        self._has_items = first.size > 0
        if not self._has_items:
            return
        ends = first + count - 1
        # Box of each item: its edges' endpoints are its vertices (a boundary edge: two vertices).
        lo = np.minimum(np.minimum.reduceat(p, first, axis=0), np.minimum(p[first], q[ends]))
        hi = np.maximum(np.maximum.reduceat(p, first, axis=0), np.maximum(p[first], q[ends]))
        self._lo, self._hi = lo, hi
        self._mid = (lo + hi) / 2.0
        self._half = (hi - lo) / 2.0
        self._size = self._half.sum(axis=1)
        self._tree = shapely.STRtree(shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))

    def candidates(self, sa: FloatArray, sb: FloatArray) -> Iterator[tuple[IntArray, IntArray]]:
        """Chunks of ``(segment, edge)`` index pairs that may touch, for the closed segments
        ``sa[i] sb[i]`` (``(n, 2)`` arrays); every pair left out certainly does not touch."""
        n = int(sa.shape[0])
        if n == 0 or not self._has_items:
            return
        x, y = self.p[:, 0], self.p[:, 1]
        nxt = self.layout.nxt
        first, count = self._first, self._count
        # Degenerate boxes (axis-parallel or point-like segments) are fine: envelopes that
        # only touch intersect.
        slo, shi = np.minimum(sa, sb), np.maximum(sa, sb)
        for start in range(0, n, CHUNK):
            stop = min(start + CHUNK, n)
            boxes = shapely.box(
                slo[start:stop, 0], slo[start:stop, 1], shi[start:stop, 0], shi[start:stop, 1]
            )
            seg, item = self._tree.query(boxes)
            seg = seg.astype(np.int64) + start
            # Drop boxes the segment's line certainly misses: the box's centre is farther from
            # the line than its half-width across the line (with a wide float margin).
            ax, ay = sa[seg, 0], sa[seg, 1]
            dx, dy = sb[seg, 0] - ax, sb[seg, 1] - ay
            cx, cy = self._mid[item, 0] - ax, self._mid[item, 1] - ay
            reach = np.abs(dx) * self._half[item, 1] + np.abs(dy) * self._half[item, 0]
            tol = 1e-9 * (np.abs(dx) + np.abs(dy)) * (np.abs(cx) + np.abs(cy) + self._size[item])
            near = np.abs(dx * cy - dy * cx) <= reach + tol
            seg, item = seg[near], item[near]
            pair, edge = expand(first[item], count[item])
            seg = seg[pair]
            ax, ay = sa[seg, 0], sa[seg, 1]
            bx, by = sb[seg, 0], sb[seg, 1]
            px, py = x[edge], y[edge]
            qx, qy = x[nxt[edge]], y[nxt[edge]]
            s1 = side_of(ax, ay, bx - ax, by - ay, px, py)
            s2 = side_of(ax, ay, bx - ax, by - ay, qx, qy)
            maybe = s1 * s2 <= 0
            s3 = side_of(px, py, qx - px, qy - py, ax, ay)
            s4 = side_of(px, py, qx - px, qy - py, bx, by)
            maybe &= ((s1 == 0) | (s2 == 0)) | (s3 * s4 <= 0)
            yield seg[maybe], edge[maybe]
