"""Clipping the grown rings to the boundary of the free configuration space.

A point of a primitive (:mod:`.grown`) is on the free boundary when no wall other than its own
comes closer than the contact radius. So each primitive is cut wherever it crosses the boundary
of another edge's *stadium* (the points within the contact radius of that edge: two offset
segments and two circles), and each piece between cuts is kept or dropped by the distance of its
midpoint to those edges. Everything is vectorised over (primitive, nearby edge) pairs, which an
STRtree over the edges' stadium boxes provides.

Edges that are the primitive's own never count: an offset segment's own edge, the neighbours it
meets at a corner that turns left or goes straight (they only touch its end point), and both
edges of an arc's vertex (they are at exactly the contact radius all along the arc). Neighbours
at a right turn do count: they clip the overlapping ends of offset segments at reflex corners.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from circumnav.world.geometry.cspace.grown import (
    ARC,
    SEGMENT,
    FloatArray,
    GrownRings,
    IntArray,
    point_on,
)

_SLACK = 1e-9  # parameters this far outside [0, 1] still split: extra cuts are harmless


@dataclass(frozen=True)
class Pieces:
    """Maximal free parts of primitives: ``prim[i]`` from parameter ``lo[i]`` to ``hi[i]``."""

    prim: IntArray
    lo: FloatArray
    hi: FloatArray

    def __len__(self) -> int:
        return int(self.prim.shape[0])


def _cross(ax: FloatArray, ay: FloatArray, bx: FloatArray, by: FloatArray) -> FloatArray:
    return ax * by - ay * bx


def near_pairs(rings: GrownRings) -> tuple[IntArray, IntArray]:
    """(primitive, edge) pairs whose boxes overlap, the primitive's own edges left out."""
    rc = rings.contact
    a, b = rings.edge_points()
    pad = rc * (1.0 + 1e-6) + 1e-9 * rings.scale
    lo = np.minimum(a, b) - pad
    hi = np.maximum(a, b) + pad
    tree = shapely.STRtree(shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))
    arc = rings.kind == ARC
    plo = np.where(arc[:, None], rings.centre - rc, np.minimum(rings.p0, rings.p1))
    phi = np.where(arc[:, None], rings.centre + rc, np.maximum(rings.p0, rings.p1))
    prim, edge = tree.query(shapely.box(plo[:, 0], plo[:, 1], phi[:, 0], phi[:, 1]))
    prim = prim.astype(np.int64)
    edge = edge.astype(np.int64)
    f = rings.feature[prim]
    s_next, s_prev, turn = rings.s_next, rings.s_prev, rings.turn
    is_seg = rings.kind[prim] == SEGMENT
    own_seg = (
        (edge == f)
        | ((edge == s_prev[f]) & (turn[f] >= 0))
        | ((edge == s_next[f]) & (turn[s_next[f]] >= 0))
    )
    own_arc = (edge == f) | (edge == s_prev[f])
    keep = np.where(is_seg, ~own_seg, ~own_arc)
    return prim[keep], edge[keep]


def _line_circle(
    px: FloatArray,
    py: FloatArray,
    dx: FloatArray,
    dy: FloatArray,
    cx: FloatArray,
    cy: FloatArray,
    r: float,
) -> tuple[FloatArray, FloatArray]:
    """Parameters ``t`` where ``p + t d`` is at distance ``r`` from ``c`` (nan where none)."""
    ex, ey = px - cx, py - cy
    qa = dx * dx + dy * dy
    qb = 2.0 * (dx * ex + dy * ey)
    qc = ex * ex + ey * ey - r * r
    disc = qb * qb - 4.0 * qa * qc
    ok = (disc >= 0.0) & (qa > 0.0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    q = -0.5 * (qb + np.where(qb >= 0.0, root, -root))
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(ok, q / qa, np.nan)
        t2 = np.where(ok & (q != 0.0), qc / q, t1)
    return t1, t2


def _arc_params(rings: GrownRings, prim: IntArray, x: FloatArray, y: FloatArray) -> FloatArray:
    """Normalised arc parameters of points on the arcs' circles (nan stays nan)."""
    c = rings.centre[prim]
    theta = np.arctan2(y - c[:, 1], x - c[:, 0])
    return np.mod(theta - rings.theta0[prim], 2.0 * np.pi) / rings.sweep[prim]


def _cuts_segment(rings: GrownRings, prim: IntArray, edge: IntArray) -> list[FloatArray]:
    """Parameters where offset segments ``prim`` cross the stadium boundaries of ``edge``."""
    rc = rings.contact
    a, b = rings.edge_points()
    p0 = rings.p0[prim]
    d = rings.p1[prim] - p0
    n = rings.normal[edge]
    out: list[FloatArray] = []
    for side in (1.0, -1.0):
        q0 = a[edge] + side * rc * n
        e = b[edge] - a[edge]
        denom = _cross(d[:, 0], d[:, 1], e[:, 0], e[:, 1])
        wx, wy = q0[:, 0] - p0[:, 0], q0[:, 1] - p0[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = _cross(wx, wy, e[:, 0], e[:, 1]) / denom
            s = _cross(wx, wy, d[:, 0], d[:, 1]) / denom
        ok = (denom != 0.0) & (s >= -_SLACK) & (s <= 1.0 + _SLACK)
        out.append(np.where(ok, t, np.nan))
    for ends in (a[edge], b[edge]):
        t1, t2 = _line_circle(p0[:, 0], p0[:, 1], d[:, 0], d[:, 1], ends[:, 0], ends[:, 1], rc)
        out += [t1, t2]
    return out


def _cuts_arc(rings: GrownRings, prim: IntArray, edge: IntArray) -> list[FloatArray]:
    """Parameters where arcs ``prim`` cross the stadium boundaries of ``edge``."""
    rc = rings.contact
    a, b = rings.edge_points()
    c = rings.centre[prim]
    n = rings.normal[edge]
    out: list[FloatArray] = []
    for side in (1.0, -1.0):
        q0 = a[edge] + side * rc * n
        e = b[edge] - a[edge]
        for s in _line_circle(q0[:, 0], q0[:, 1], e[:, 0], e[:, 1], c[:, 0], c[:, 1], rc):
            ok = (s >= -_SLACK) & (s <= 1.0 + _SLACK)
            x = np.where(ok, q0[:, 0] + s * e[:, 0], np.nan)
            y = np.where(ok, q0[:, 1] + s * e[:, 1], np.nan)
            out.append(_arc_params(rings, prim, x, y))
    for ends in (a[edge], b[edge]):
        dx, dy = ends[:, 0] - c[:, 0], ends[:, 1] - c[:, 1]
        dist = np.hypot(dx, dy)
        ok = (dist > 0.0) & (dist < 2.0 * rc)
        alpha = np.arctan2(dy, dx)
        beta = np.arccos(np.clip(np.where(ok, dist / (2.0 * rc), 0.0), -1.0, 1.0))
        for sign in (1.0, -1.0):
            theta = np.where(ok, alpha + sign * beta, np.nan)
            lam = np.mod(theta - rings.theta0[prim], 2.0 * np.pi) / rings.sweep[prim]
            out.append(lam)
    return out


def _cuts(rings: GrownRings, prim: IntArray, edge: IntArray) -> tuple[IntArray, FloatArray]:
    """Every cut ``(primitive, parameter)`` strictly inside its primitive."""
    prims: list[IntArray] = []
    lams: list[FloatArray] = []
    for kind, finder in ((SEGMENT, _cuts_segment), (ARC, _cuts_arc)):
        sel = rings.kind[prim] == kind
        if not sel.any():
            continue
        for lam in finder(rings, prim[sel], edge[sel]):
            ok = np.isfinite(lam) & (lam > 0.0) & (lam < 1.0)
            prims.append(prim[sel][ok])
            lams.append(lam[ok])
    if not prims:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    return np.concatenate(prims), np.concatenate(lams)


def point_segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distances from points ``p`` to closed segments ``[a, b]`` (row by row)."""
    e = b - a
    ee = np.einsum("ij,ij->i", e, e)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ee > 0, np.einsum("ij,ij->i", p - a, e) / ee, 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[:, None] * e
    return np.hypot(p[:, 0] - q[:, 0], p[:, 1] - q[:, 1])


def _expand(first: IntArray, count: IntArray) -> tuple[IntArray, IntArray]:
    total = int(count.sum())
    owner = np.repeat(np.arange(count.size), count)
    value = np.repeat(first, count) + np.arange(total) - np.repeat(np.cumsum(count) - count, count)
    return owner, value


def _classify(
    rings: GrownRings, sub_prim: IntArray, mid: FloatArray, prim: IntArray, edge: IntArray
) -> np.ndarray:
    """Free flags of sub-pieces (primitive, midpoint parameter) against the nearby edges."""
    order = np.argsort(prim, kind="stable")
    prim, edge = prim[order], edge[order]
    m = rings.n_primitives
    first = np.searchsorted(prim, np.arange(m), side="left")
    count = np.searchsorted(prim, np.arange(m), side="right") - first
    owner, pos = _expand(first[sub_prim], count[sub_prim])
    pts = point_on(rings, sub_prim, mid)
    a, b = rings.edge_points()
    e = edge[pos]
    dist = point_segment_distance(pts[owner], a[e], b[e])
    blocked = np.zeros(sub_prim.size, dtype=bool)
    np.logical_or.at(blocked, owner, dist < rings.contact * (1.0 - 1e-12))
    return ~blocked


def free_pieces(rings: GrownRings) -> Pieces:
    """The maximal free pieces of every primitive (whole segments when the radius is 0)."""
    m = rings.n_primitives
    if rings.contact == 0.0:
        ids = np.flatnonzero(rings.kind == SEGMENT).astype(np.int64)
        return Pieces(prim=ids, lo=np.zeros(ids.size), hi=np.ones(ids.size))
    prim, edge = near_pairs(rings)
    cut_prim, cut_lam = _cuts(rings, prim, edge)
    all_prim = np.concatenate([np.arange(m), np.arange(m), cut_prim])
    all_lam = np.concatenate([np.zeros(m), np.ones(m), cut_lam])
    order = np.lexsort((all_lam, all_prim))
    bp, bl = all_prim[order], all_lam[order]
    same = (bp[1:] == bp[:-1]) & (bl[1:] > bl[:-1])
    sub_prim, sub_lo, sub_hi = bp[:-1][same], bl[:-1][same], bl[1:][same]
    free = _classify(rings, sub_prim, 0.5 * (sub_lo + sub_hi), prim, edge)
    sub_prim, sub_lo, sub_hi = sub_prim[free], sub_lo[free], sub_hi[free]
    # Merge runs of free sub-pieces of one primitive that share a cut.
    if sub_prim.size == 0:
        return Pieces(prim=sub_prim, lo=sub_lo, hi=sub_hi)
    starts = np.ones(sub_prim.size, dtype=bool)
    starts[1:] = (sub_prim[1:] != sub_prim[:-1]) | (sub_lo[1:] != sub_hi[:-1])
    first = np.flatnonzero(starts)
    last = np.concatenate([first[1:] - 1, [sub_prim.size - 1]])
    return Pieces(prim=sub_prim[first], lo=sub_lo[first], hi=sub_hi[last])
