"""Visibility polygons among the obstacles (Lemma 2, Theorem 2).

The visibility polygon of a point is computed exactly up to float rounding of the hit points:
between two consecutive *critical directions* (the directions of the vertices) the nearest edge
along a ray does not change, so the polygon's vertices are the nearest hits just before and just
after each critical direction. For a point on an obstacle vertex only the directions into free
space count. All rays of one point are handled as one numpy array.

A map without a boundary is closed by its *frame*: the vertices' bounding box grown by 10% of
its width (height) on each side. With a sensor range the polygon is clipped to a disc
approximated by a 256-gon (:func:`sensor_disc`).
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.layout import VertexLayout

FRAME_MARGIN = 0.10
DISC_QUAD_SEGMENTS = 64
_NEAR_EDGES = 48  # edges of the first pass, whose hits bound the true ones from above
_ANGLE_MARGIN = 1e-9  # radians; far above arctan2's rounding
_COLLINEAR = 1e-12  # sine of the angle below which a point counts as on a ray (rounding: ~1e-16)
_TWO_PI = 2.0 * np.pi


def frame(layout: VertexLayout) -> NDArray[np.float64]:
    """The frame rectangle (ccw) of a boundary-less map; the boundary itself if there is one."""
    if layout.has_boundary:
        return layout.points[list(layout.polygon_vertices(BOUNDARY))]
    lo = layout.points.min(axis=0)
    hi = layout.points.max(axis=0)
    pad = np.maximum((hi - lo) * FRAME_MARGIN, 1e-9)
    lo, hi = lo - pad, hi + pad
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


def free_region(layout: VertexLayout) -> Polygon:
    """Free space: inside the boundary (or frame), outside every obstacle."""
    outer = Polygon(frame(layout))
    holes = [
        Polygon(layout.points[list(layout.polygon_vertices(k))]) for k in range(layout.n_obstacles)
    ]
    return outer.difference(shapely.unary_union(holes)) if holes else outer


def sensor_disc(center: tuple[float, float], radius: float) -> Polygon:
    """The sensor's range as a 256-gon inscribed in the circle (slightly under-estimates)."""
    return Point(center).buffer(radius, quad_segs=DISC_QUAD_SEGMENTS)


class VisibilityIndex:
    """Edge arrays of a map (plus the frame), ready for many visibility queries."""

    def __init__(self, layout: VertexLayout):
        self.layout = layout
        p, q = layout.edge_endpoints()
        self.incident_of = [layout.prv, np.arange(layout.n_vertices)]
        if not layout.has_boundary:
            f = frame(layout)
            p = np.vstack([p, f])
            q = np.vstack([q, np.roll(f, -1, axis=0)])
        self.p = p
        self.q = q
        # Frame or boundary edges: always in the first pass, so that escaping rays get a bound.
        self.outer = np.zeros(p.shape[0], dtype=bool)
        if layout.has_boundary:
            self.outer[list(layout.polygon_vertices(BOUNDARY))] = True
        else:
            self.outer[layout.n_vertices :] = True
        self.vertices = p  # every vertex (and frame corner) starts exactly one edge

    def polygon(
        self,
        point: tuple[float, float],
        vertex: int | None = None,
        sensor_range: float | None = None,
    ) -> Polygon:
        """Visibility polygon of ``point``; pass ``vertex`` when the point is that vertex."""
        x = np.asarray(point, dtype=np.float64)
        keep = np.ones(self.p.shape[0], dtype=bool)
        if vertex is not None:
            keep[vertex] = False
            keep[int(self.layout.prv[vertex])] = False
        p, q = self.p[keep], self.q[keep]
        dirs = self.vertices[keep] - x
        dirs = dirs[np.any(dirs != 0, axis=1)]
        cone = None
        if vertex is not None:
            lay = self.layout
            d_next = lay.points[lay.nxt[vertex]] - x
            d_prev = lay.points[lay.prv[vertex]] - x
            # Free space is right of a ccw obstacle's edges and left of the ccw boundary's.
            first, last = (d_next, d_prev) if lay.owner[vertex] == BOUNDARY else (d_prev, d_next)
            cone = (first, last)
            dirs = np.vstack([first, dirs, last])
        ang = np.mod(np.arctan2(dirs[:, 1], dirs[:, 0]), 2 * np.pi)
        if cone is not None:
            a0 = ang[0]
            rel = np.mod(ang - a0, 2 * np.pi)
            width = rel[-1] if rel[-1] > 0 else 2 * np.pi
            rel[0], rel[-1] = 0.0, width
            inside = (rel >= 0) & (rel <= width)
            inside[1:-1] &= (rel[1:-1] > 0) & (rel[1:-1] < width)
            dirs, rel = dirs[inside], rel[inside]
            order = np.argsort(rel, kind="stable")
        else:
            order = np.argsort(ang, kind="stable")
        dirs = dirs[order]
        sorted_ang = (rel if cone is not None else ang)[order]
        base = float(ang[0]) if cone is not None else 0.0
        dirs, r_minus, r_plus = self._sweep(
            x, dirs, sorted_ang, base, p, q, self.outer[keep], cone is not None
        )
        # No hit at all only happens on the solid side of a cone limit, which is dropped below.
        r_minus = np.where(np.isfinite(r_minus), r_minus, 0.0)
        r_plus = np.where(np.isfinite(r_plus), r_plus, 0.0)
        pts_minus = x + dirs * r_minus[:, None]
        pts_plus = x + dirs * r_plus[:, None]
        ring = np.empty((2 * dirs.shape[0], 2))
        ring[0::2] = pts_minus
        ring[1::2] = pts_plus
        if cone is not None:
            ring = np.vstack([x[None, :], ring[1:-1]])
        poly = Polygon(ring)
        if not poly.is_valid:
            poly = _repair(poly)
        if sensor_range is not None:
            poly = poly.intersection(sensor_disc((float(x[0]), float(x[1])), sensor_range))
        return poly

    @classmethod
    def _sweep(
        cls,
        x: NDArray[np.float64],
        dirs: NDArray[np.float64],
        ang: NDArray[np.float64],
        base: float,
        p: NDArray[np.float64],
        q: NDArray[np.float64],
        outer: NDArray[np.bool_],
        is_cone: bool,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Limits of every direction (see _limits), without testing every edge.

        ``dirs`` are sorted by ``ang`` (nondecreasing, radians ccw from ``base``). A first pass
        against the nearest few edges (and the frame or boundary) bounds every direction's
        limits from above; an edge whose distance from ``x`` exceeds the bound of every
        direction inside its angular extent cannot be a nearest hit and is left out of the
        second pass. The result is the same as testing every edge, to the last bit: the minima
        are taken over the same float values.

        Not done (yet): dropping hidden directions or merging collinear ones. Both look safe
        in exact arithmetic but, with the float angle order and the float predicates of
        _limits disagreeing for nearly collinear vertices, they lose visible area.
        """
        k = p.shape[0]
        pr = p - x
        e = q - p
        ee = np.einsum("ij,ij->i", e, e)
        s = np.clip(-np.einsum("ij,ij->i", pr, e) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
        c = pr + e * s[:, None]
        dmin = np.hypot(c[:, 0], c[:, 1])
        near = None
        if k > _NEAR_EDGES:
            near = np.argpartition(dmin, _NEAR_EDGES)[:_NEAR_EDGES]
            near = np.union1d(near, np.flatnonzero(outer))
        if near is None:
            r_minus, r_plus = cls._limits(x, dirs, p, q)
        else:
            r_minus, r_plus = cls._limits(x, dirs, p[near], q[near])
        if near is None:
            return dirs, r_minus, r_plus
        bound = np.maximum(r_minus, r_plus) * np.hypot(dirs[:, 0], dirs[:, 1])
        bound = np.where(np.isfinite(bound), bound, np.inf)
        mk = dirs.shape[0]
        # Angular extent of every edge, relative to base; ranges over a tripled direction list
        # need no wrap-around logic.
        qr = q - x
        ap = np.mod(np.arctan2(pr[:, 1], pr[:, 0]) - base, _TWO_PI)
        aq = np.mod(np.arctan2(qr[:, 1], qr[:, 0]) - base, _TWO_PI)
        delta = np.mod(aq - ap + np.pi, _TWO_PI) - np.pi
        lo = np.where(delta > 0, ap, aq) - _ANGLE_MARGIN
        hi = lo + np.abs(delta) + 2 * _ANGLE_MARGIN
        tang = np.concatenate([ang - _TWO_PI, ang, ang + _TWO_PI])
        i0 = np.searchsorted(tang, lo, side="left")
        i1 = np.searchsorted(tang, hi, side="right")
        length = i1 - i0
        # Sparse table for range maxima of the bounds.
        b3 = np.tile(bound, 3)
        levels = [b3]
        span = 1
        while 2 * span <= 3 * mk:
            prev = levels[-1]
            levels.append(np.maximum(prev[:-span], prev[span:]))
            span *= 2
        width = 3 * mk
        table = np.full((len(levels), width), -np.inf)
        for j, lev in enumerate(levels):
            table[j, : lev.size] = lev
        lvl = np.zeros(k, dtype=np.int64)
        pos = length > 0
        lvl[pos] = np.floor(np.log2(length[pos])).astype(np.int64)
        lvl = np.minimum(lvl, len(levels) - 1)
        top = np.maximum(
            table[lvl, np.clip(i0, 0, width - 1)],
            table[lvl, np.clip(i1 - (1 << lvl), 0, width - 1)],
        )
        top = np.where(pos, top, -np.inf)
        wide = np.abs(delta) >= np.pi - 1e-6
        needed = wide | (dmin * (1.0 - 1e-9) <= top)
        # The near edges were tested against every direction in the first pass; every other
        # needed edge is tested only against the directions inside its angular extent (all of
        # them for an edge seen nearly edge-on), which is most of the work saved: a ray
        # outside an edge's extent cannot meet it.
        needed[near] = False
        sel = np.flatnonzero(needed)
        counts = np.where(wide[sel], mk, np.minimum(length[sel], mk))
        starts = np.where(wide[sel], 0, i0[sel])
        total = int(counts.sum())
        if total == 0:
            return dirs, r_minus, r_plus
        edge = np.repeat(sel, counts)
        first = np.cumsum(counts) - counts
        step = np.arange(total) - np.repeat(first, counts)
        di = (np.repeat(starts, counts) + step) % mk
        m2, p2 = cls._pair_limits(x, dirs[di], p[edge], q[edge])
        np.minimum.at(r_minus, di, m2)
        np.minimum.at(r_plus, di, p2)
        return dirs, r_minus, r_plus

    @classmethod
    def _limits(
        cls,
        x: NDArray[np.float64],
        dirs: NDArray[np.float64],
        p: NDArray[np.float64],
        q: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Nearest hit (in units of each direction's length) just clockwise and just
        counter-clockwise of each direction, over every edge."""
        px, py = p[None, :, 0] - x[0], p[None, :, 1] - x[1]
        qx, qy = q[None, :, 0] - x[0], q[None, :, 1] - x[1]
        dx, dy = dirs[:, 0:1], dirs[:, 1:2]
        r_minus, r_plus = cls._hits(px, py, qx, qy, dx, dy)
        return r_minus.min(axis=1), r_plus.min(axis=1)

    @classmethod
    def _pair_limits(
        cls,
        x: NDArray[np.float64],
        dirs: NDArray[np.float64],
        p: NDArray[np.float64],
        q: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Like :meth:`_limits` for the pairs ``(dirs[i], edge i)`` only (same float values)."""
        return cls._hits(
            p[:, 0] - x[0], p[:, 1] - x[1], q[:, 0] - x[0], q[:, 1] - x[1], dirs[:, 0], dirs[:, 1]
        )

    @staticmethod
    def _hits(
        px: NDArray[np.float64],
        py: NDArray[np.float64],
        qx: NDArray[np.float64],
        qy: NDArray[np.float64],
        dx: NDArray[np.float64],
        dy: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Hit distance of each ray-edge pair just cw and just ccw of the ray (inf: none).

        An endpoint whose side of the ray is below the cross product's rounding counts as on
        the ray: a collinear edge (a U's mouth in line with the tops of its arms, once rotated)
        would otherwise stop the ray on whichever side the rounding put it.
        """
        # Sides from the unit direction: the signed distance of each endpoint from the ray's
        # line, compared with the endpoint's distance from the ray's origin.
        dd = np.hypot(dx, dy)
        ux, uy = dx / dd, dy / dd
        sp = ux * py - uy * px
        sq = ux * qy - uy * qx
        sp[np.abs(sp) <= _COLLINEAR * np.hypot(px, py)] = 0.0
        sq[np.abs(sq) <= _COLLINEAR * np.hypot(qx, qy)] = 0.0
        ex, ey = qx - px, qy - py
        denom = dx * ey - dy * ex
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t = (px * ey - py * ex) / denom
            # An endpoint exactly on the ray: its distance along the ray, even when parallel.
            tp = (px * dx + py * dy) / (dx * dx + dy * dy)
            tq = (qx * dx + qy * dy) / (dx * dx + dy * dy)
        t = np.where(sp == 0, tp, np.where(sq == 0, tq, t))
        proper = ((sp < 0) & (sq > 0)) | ((sp > 0) & (sq < 0))
        ccw = proper | ((sp == 0) & (sq > 0)) | ((sq == 0) & (sp > 0))
        cw = proper | ((sp == 0) & (sq < 0)) | ((sq == 0) & (sp < 0))
        ahead = t > 0
        big = np.inf
        return np.where(cw & ahead, t, big), np.where(ccw & ahead, t, big)


def _repair(poly: Polygon) -> BaseGeometry:
    """A valid polygon of the same area as a star-shaped ring with zero-width spikes.

    Collinear vertices (lattice maps) make the ring run out and back along one ray. GEOS's
    "structure" repair keeps the enclosed area and drops the spikes, about 3 times faster than
    the default "linework" repair followed by buffer(0), which was measured to give the same
    region (symmetric difference 0 on grid, random and world maps).
    """
    fixed = shapely.make_valid(poly, method="structure")
    if isinstance(fixed, (Polygon, MultiPolygon)):
        return fixed
    return shapely.make_valid(poly).buffer(0)
