"""The real (not grown) walls as edge arrays: distances, line of sight, nearby reflex vertices.

What the disc motion model needs of the map, vectorised over the edges: how far a centre is from
the nearest wall (non-penetration and ``min_clearance``), whether a segment between two points
crosses a wall (line of sight), and which reflex vertices of the free space lie near a point
(Fig 18's circles). Edges are the map's polygon edges, the outer boundary's included.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.layout import VertexLayout

FloatArray = NDArray[np.float64]

#: Relative slack of the bounding-box prefilter, so that rounding never drops a pair that meets.
BOX_SLACK = 1e-9
#: Side (map units) of the cells of the clearance floor (:meth:`Walls.clearance_floor`); more
#: on maps that would need more than :data:`FLOOR_CELLS` cells.
FLOOR_CELL = 0.25
FLOOR_CELLS = 40_000
#: The floor reaches this far (map units) beyond the walls' bounding box.
FLOOR_MARGIN = 2.0


def point_segment_distance(x: FloatArray, p: FloatArray, q: FloatArray) -> FloatArray:
    """Distances from points ``x`` (n, 2) to segments ``p -> q`` (m, 2): an (n, m) array."""
    d = q - p
    dd = np.einsum("ij,ij->i", d, d)
    dd = np.where(dd > 0.0, dd, 1.0)
    rel = x[:, None, :] - p[None, :, :]
    t = np.clip(np.einsum("nmk,mk->nm", rel, d) / dd[None, :], 0.0, 1.0)
    foot = p[None, :, :] + t[:, :, None] * d[None, :, :]
    diff = x[:, None, :] - foot
    return np.asarray(np.sqrt(np.einsum("nmk,nmk->nm", diff, diff)), dtype=np.float64)


def _orient(a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    return np.asarray(
        (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
        - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]),
        dtype=np.float64,
    )


def _cross(A: FloatArray, B: FloatArray, P: FloatArray, Q: FloatArray) -> NDArray[np.bool_]:
    """Whether ``A -> B`` meets ``P -> Q``, element by element over broadcast arrays (..., 2)."""
    d1 = _orient(P, Q, A)
    d2 = _orient(P, Q, B)
    d3 = _orient(A, B, P)
    d4 = _orient(A, B, Q)
    proper = (d1 * d2 <= 0.0) & (d3 * d4 <= 0.0)
    # Collinear pairs meet only where their extents overlap.
    col = (d1 == 0.0) & (d2 == 0.0)
    if np.any(col):
        lo_ab = np.minimum(A, B)
        hi_ab = np.maximum(A, B)
        lo_pq = np.minimum(P, Q)
        hi_pq = np.maximum(P, Q)
        overlap = np.all((lo_ab <= hi_pq) & (lo_pq <= hi_ab), axis=-1)
        proper = np.where(col, overlap, proper)
    return np.asarray(proper, dtype=np.bool_)


def segments_cross(a: FloatArray, b: FloatArray, p: FloatArray, q: FloatArray) -> NDArray[np.bool_]:
    """Whether segments ``a -> b`` (n, 2) meet segments ``p -> q`` (m, 2), touching included:
    an (n, m) array."""
    return _cross(a[:, None, :], b[:, None, :], p[None, :, :], q[None, :, :])


def _pad(slo: FloatArray, shi: FloatArray) -> float:
    return BOX_SLACK * (1.0 + float(np.abs(slo).max()) + float(np.abs(shi).max()))


def boxes_meet(
    a: FloatArray, b: FloatArray, lo: FloatArray, hi: FloatArray, pad: float | None = None
) -> NDArray[np.bool_]:
    """(n, m): whether the bounding box of segment ``a[i] -> b[i]`` meets box ``lo[j]..hi[j]``
    (with a little slack, ``pad``, so that rounding never separates two that touch)."""
    slo, shi = np.minimum(a, b), np.maximum(a, b)
    if pad is None:
        pad = _pad(slo, shi)
    return np.asarray(
        (lo[None, :, 0] <= shi[:, None, 0] + pad)
        & (slo[:, None, 0] - pad <= hi[None, :, 0])
        & (lo[None, :, 1] <= shi[:, None, 1] + pad)
        & (slo[:, None, 1] - pad <= hi[None, :, 1]),
        dtype=np.bool_,
    )


def crossing_where(
    a: FloatArray, b: FloatArray, p: FloatArray, q: FloatArray, meet: NDArray[np.bool_]
) -> NDArray[np.bool_]:
    """``segments_cross(a, b, p, q).any(axis=1)`` over the pairs ``meet`` (n, m) allows only.

    With ``meet`` from :func:`boxes_meet` the answer is the full test's: two segments meet only
    where their boxes do, and each pair is computed exactly as there (segments collinear with a
    distant wall aside, where the full test's answer is a rounding accident)."""
    i, e = np.nonzero(meet)
    out = np.zeros(len(a), dtype=np.bool_)
    if len(i):
        hit = _cross(a[i], b[i], p[e], q[e])
        out[i[hit]] = True
    return out


class Walls:
    """The map's edges, for distance and sight queries in world coordinates."""

    def __init__(self, layout: VertexLayout):
        self.layout = layout
        p, q = layout.edge_endpoints()
        self.p = np.ascontiguousarray(p, dtype=np.float64)
        self.q = np.ascontiguousarray(q, dtype=np.float64)
        self.owner = np.asarray(layout.owner, dtype=np.int64)
        self.nxt = np.asarray(layout.nxt, dtype=np.int64)
        self.prv = np.asarray(layout.prv, dtype=np.int64)
        # Reflex vertices of the free space: convex obstacle corners and reflex boundary
        # corners (Fig 18's circles sit there).
        eligible = np.flatnonzero(layout.bitangent_eligible)
        self.reflex_ids = eligible.astype(np.int64)
        self.reflex_points = np.asarray(layout.points[eligible], dtype=np.float64).reshape(-1, 2)
        self._tree = cKDTree(self.reflex_points) if len(eligible) else None
        lo = self.p.min(axis=0) if len(self.p) else np.zeros(2)
        hi = self.p.max(axis=0) if len(self.p) else np.zeros(2)
        self.bbox = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
        self.lo = np.minimum(self.p, self.q)  # the edges' bounding boxes
        self.hi = np.maximum(self.p, self.q)
        self._floor: list[list[float]] | None = None  # built on first use
        self._floor_at = (0.0, 0.0, 1.0)  # origin x, y and 1 / cell

    def clearance_floor(self, x: tuple[float, float]) -> float:
        """A lower bound of ``clearance`` at ``x`` that costs no array operation: the exact
        clearance at the centre of ``x``'s grid cell less the cell's half diagonal (-inf
        beyond the grid). A control step asks for the clearance of every free move; most of
        them are far enough from every wall for this bound to settle the question."""
        if self._floor is None:
            self._build_floor()
        assert self._floor is not None
        ox, oy, inv = self._floor_at
        i, j = math.floor((x[0] - ox) * inv), math.floor((x[1] - oy) * inv)
        if 0 <= i < len(self._floor) and 0 <= j < len(self._floor[0]):
            return self._floor[i][j]
        return -math.inf

    def _build_floor(self) -> None:
        if len(self.p) == 0:
            self._floor = [[math.inf]]
            self._floor_at = (0.0, 0.0, 0.0)
            return
        lo = self.p.min(axis=0) - FLOOR_MARGIN
        hi = self.p.max(axis=0) + FLOOR_MARGIN
        cell = FLOOR_CELL
        while math.ceil((hi[0] - lo[0]) / cell) * math.ceil((hi[1] - lo[1]) / cell) > FLOOR_CELLS:
            cell *= 1.25
        nx, ny = math.ceil((hi[0] - lo[0]) / cell), math.ceil((hi[1] - lo[1]) / cell)
        xs = lo[0] + cell * (np.arange(nx) + 0.5)
        gx, gy = np.meshgrid(xs, lo[1] + cell * (np.arange(ny) + 0.5), indexing="ij")
        centres = np.stack([gx.ravel(), gy.ravel()], axis=1)
        d = np.concatenate(
            [self.clearance(centres[k : k + 2048]) for k in range(0, len(centres), 2048)]
        )
        # Less the half diagonal, and a little more for the rounding of the cell lookup and of
        # the distances themselves.
        slack = 1e-9 * (1.0 + float(np.abs(centres).max()))
        floor = d - cell * math.sqrt(0.5) - slack
        self._floor = floor.reshape(nx, ny).tolist()
        self._floor_at = (float(lo[0]), float(lo[1]), 1.0 / cell)

    def clearance(self, x: FloatArray) -> FloatArray:
        """Distance from each point of ``x`` (n, 2) to the nearest wall."""
        if len(self.p) == 0:
            return np.full(x.shape[0], np.inf)
        return np.asarray(point_segment_distance(x, self.p, self.q).min(axis=1), dtype=np.float64)

    def nearest(self, x: tuple[float, float]) -> tuple[float, float] | None:
        """The wall point nearest to ``x`` (None on a map without walls)."""
        if len(self.p) == 0:
            return None
        d = self.q - self.p
        dd = np.einsum("ij,ij->i", d, d)
        dd = np.where(dd > 0.0, dd, 1.0)
        rel = np.asarray(x, dtype=np.float64)[None, :] - self.p
        t = np.clip(np.einsum("mk,mk->m", rel, d) / dd, 0.0, 1.0)
        foot = self.p + t[:, None] * d
        k = int(np.argmin(np.einsum("mk,mk->m", rel - t[:, None] * d, rel - t[:, None] * d)))
        return float(foot[k, 0]), float(foot[k, 1])

    def segment_clearance(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Smallest distance from each segment ``a[i] -> b[i]`` to any wall (0 if it crosses)."""
        if len(self.p) == 0:
            return np.full(a.shape[0], np.inf)
        cross = segments_cross(a, b, self.p, self.q).any(axis=1)
        d = np.minimum(
            point_segment_distance(a, self.p, self.q).min(axis=1),
            point_segment_distance(b, self.p, self.q).min(axis=1),
        )
        # Wall end points against the moving segments.
        ends = point_segment_distance(self.p, a, b).min(axis=0) if len(a) else d
        return np.asarray(np.where(cross, 0.0, np.minimum(d, ends)), dtype=np.float64)

    def sight(self, a: FloatArray, b: FloatArray) -> NDArray[np.bool_]:
        """Whether each segment ``a[i] -> b[i]`` between two free points meets no wall."""
        if len(a) == 0 or len(self.p) == 0:
            return np.ones(len(a), dtype=np.bool_)
        # First the edges whose box meets the box round all the segments (none of the others
        # can meet one of them), then each segment's own box.
        slo, shi = np.minimum(a, b), np.maximum(a, b)
        pad = _pad(slo, shi)
        ulo, uhi = slo.min(axis=0), shi.max(axis=0)
        keep = np.flatnonzero(
            (self.lo[:, 0] <= uhi[0] + pad)
            & (ulo[0] - pad <= self.hi[:, 0])
            & (self.lo[:, 1] <= uhi[1] + pad)
            & (ulo[1] - pad <= self.hi[:, 1])
        )
        meet = boxes_meet(a, b, self.lo[keep], self.hi[keep], pad)
        return ~crossing_where(a, b, self.p[keep], self.q[keep], meet)

    def reflex_near(self, x: tuple[float, float], radius: float) -> list[int]:
        """Reflex vertices (layout ids) within ``radius`` of ``x`` that ``x`` sees."""
        if self._tree is None:
            return []
        idx = sorted(self._tree.query_ball_point(x, radius))
        if not idx:
            return []
        ids = self.reflex_ids[idx]
        targets = self.reflex_points[idx]
        src = np.repeat(np.asarray([x], dtype=np.float64), len(idx), axis=0)
        meet = boxes_meet(src, targets, self.lo, self.hi)
        # A vertex is not hidden by its own two edges (v -> nxt[v] and prv[v] -> v).
        rows = np.arange(len(idx))
        meet[rows, ids] = False
        meet[rows, self.prv[ids]] = False
        hidden = crossing_where(src, targets, self.p, self.q, meet)
        return [int(v) for v in ids[~hidden]]

    def obstacle_label(self, v: int) -> int:
        """The obstacle (or :data:`BOUNDARY`) vertex ``v`` belongs to."""
        o = int(self.owner[v])
        return BOUNDARY if o == BOUNDARY else o
