"""Grown obstacles: the curves a disc of radius R traces when it slides along every wall.

Every ring is taken with its **solid on the left**: obstacles in their counter-clockwise order,
the outer boundary reversed (clockwise), since its solid is the outside. Then one rule covers both
(Minkowski sum with a disc for obstacles, the boundary shrunk by R):

* every edge ``v -> s_next[v]`` gives an **offset segment**, the edge moved by R to its right
  (the free side);
* every vertex where the ring turns left (a convex obstacle corner; a reflex corner of the
  boundary as seen from inside) gives an **arc** of radius R around the vertex, from the normal
  of the incoming edge to the normal of the outgoing one (counter-clockwise, less than pi);
* where the ring turns right or goes straight the two offset segments cross or meet: no arc.
  The parts of them past the crossing lie closer than R to the other edge and are clipped away
  with everything else that is (:mod:`.clip`).

The contact radius is a hair larger than R (:func:`contact_radius`) so that a gap of exactly 2R
on a lattice map is closed, not a degenerate line of zero width.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.layout import VertexLayout

SEGMENT = 0
ARC = 1

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def map_scale(layout: VertexLayout) -> float:
    """Largest absolute coordinate, at least 1: the unit of every length tolerance."""
    if layout.n_vertices == 0:
        return 1.0
    return max(1.0, float(np.abs(layout.points).max()))


def contact_radius(radius: float, scale: float) -> float:
    """``R + max(1e-9 R, 1e-11 scale)``: where a robot centre sits when its disc touches a wall.

    The excess is far above coordinate rounding (``1e-16 scale``) and far below anything a robot
    could measure. It makes a gap of exactly ``2R`` (common on lattice maps with round radii) a
    closed overlap of depth ``2e-9 R`` instead of two coinciding offset curves: gaps up to
    ``2R (1 + 1e-9)`` are not passable. ``R = 0`` stays 0 (point robots, exactly).
    """
    if radius == 0.0:
        return 0.0
    return radius + max(1e-9 * radius, 1e-11 * scale)


@dataclass(frozen=True, eq=False)
class GrownRings:
    """Rings with the solid on the left, and the primitives (offset segments and arcs).

    Vertex ids are the layout's. ``s_next``/``s_prev`` follow the solid-left order, ``turn`` is the
    exact turn sign in that order (+1 left: an arc). Edge ``v`` runs from ``v`` to ``s_next[v]``;
    ``normal[v]`` is its unit right normal. Primitive ``i`` is ``kind[i]`` (:data:`SEGMENT` or
    :data:`ARC`) of ``feature[i]`` (edge id, or vertex id for an arc), owned by obstacle
    ``owner[i]`` (or :data:`BOUNDARY`); it runs from ``p0[i]`` to ``p1[i]``; an arc is centred at
    ``centre[i]`` from angle ``theta0[i]`` through ``sweep[i] > 0``. ``seg_of[e]`` and
    ``arc_of[v]`` (-1 if none) map features to primitives.
    """

    layout: VertexLayout
    radius: float
    contact: float
    scale: float
    s_next: IntArray
    s_prev: IntArray
    turn: IntArray
    normal: FloatArray
    kind: IntArray
    feature: IntArray
    owner: IntArray
    p0: FloatArray
    p1: FloatArray
    centre: FloatArray
    theta0: FloatArray
    sweep: FloatArray
    seg_of: IntArray
    arc_of: IntArray

    @property
    def n_primitives(self) -> int:
        return int(self.kind.shape[0])

    def edge_points(self) -> tuple[FloatArray, FloatArray]:
        """``(a, b)``: start and end of every edge in solid-left order (edge id = start vertex)."""
        pts = self.layout.points
        return pts, pts[self.s_next]


def _solid_left(layout: VertexLayout) -> tuple[IntArray, IntArray, IntArray]:
    on_boundary = layout.owner == BOUNDARY
    s_next = np.where(on_boundary, layout.prv, layout.nxt)
    s_prev = np.where(on_boundary, layout.nxt, layout.prv)
    turn = np.where(on_boundary, -layout.turn, layout.turn)
    return s_next.astype(np.int64), s_prev.astype(np.int64), turn.astype(np.int64)


def grow(layout: VertexLayout, radius: float) -> GrownRings:
    """The grown rings of a (validated) map's layout for discs of radius ``radius`` (>= 0)."""
    if not radius >= 0.0 or not np.isfinite(radius):
        raise ValueError(f"robot radius must be a finite number >= 0, got {radius!r}")
    scale = map_scale(layout)
    rc = contact_radius(float(radius), scale)
    s_next, s_prev, turn = _solid_left(layout)
    pts = layout.points
    n = layout.n_vertices
    d = pts[s_next] - pts
    length = np.hypot(d[:, 0], d[:, 1])
    normal = np.stack([d[:, 1] / length, -d[:, 0] / length], axis=1) if n else np.zeros((0, 2))
    off_a = pts + rc * normal
    off_b = pts[s_next] + rc * normal
    convex = np.flatnonzero(turn > 0) if rc > 0 else np.zeros(0, dtype=np.int64)
    n_in = normal[s_prev[convex]]
    n_out = normal[convex]
    theta0 = np.arctan2(n_in[:, 1], n_in[:, 0])
    theta1 = np.arctan2(n_out[:, 1], n_out[:, 0])
    sweep = np.mod(theta1 - theta0, 2.0 * np.pi)
    # Primitive order: the segments (edge id order), then the arcs.
    m_seg, m_arc = n, convex.size
    kind = np.concatenate([np.full(m_seg, SEGMENT), np.full(m_arc, ARC)]).astype(np.int64)
    feature = np.concatenate([np.arange(n), convex]).astype(np.int64)
    owner = layout.owner[feature].astype(np.int64)
    # An arc starts where the incoming offset segment ends and ends where the outgoing one
    # starts: the same floats, so that junctions match exactly.
    p0 = np.concatenate([off_a, off_b[s_prev[convex]]])
    p1 = np.concatenate([off_b, off_a[convex]])
    centre = np.concatenate([np.zeros((m_seg, 2)), pts[convex]])
    arc_of = np.full(n, -1, dtype=np.int64)
    arc_of[convex] = m_seg + np.arange(m_arc)
    return GrownRings(
        layout=layout,
        radius=float(radius),
        contact=rc,
        scale=scale,
        s_next=s_next,
        s_prev=s_prev,
        turn=turn,
        normal=normal,
        kind=kind,
        feature=feature,
        owner=owner,
        p0=p0,
        p1=p1,
        centre=centre,
        theta0=np.concatenate([np.zeros(m_seg), theta0]),
        sweep=np.concatenate([np.zeros(m_seg), sweep]),
        seg_of=np.arange(n, dtype=np.int64),
        arc_of=arc_of,
    )


def point_on(rings: GrownRings, prim: IntArray, lam: FloatArray) -> FloatArray:
    """Points at normalised parameters ``lam`` in ``[0, 1]`` of primitives ``prim`` (vectorised).
    ``lam`` exactly 0 or 1 gives the stored end points."""
    p0, p1 = rings.p0[prim], rings.p1[prim]
    out = p0 + lam[:, None] * (p1 - p0)
    arc = rings.kind[prim] == ARC
    if arc.any():
        idx = np.flatnonzero(arc)
        pr = prim[idx]
        a = rings.theta0[pr] + lam[idx] * rings.sweep[pr]
        out[idx] = rings.centre[pr] + rings.contact * np.stack([np.cos(a), np.sin(a)], axis=1)
    out = np.where((lam == 0.0)[:, None], p0, out)
    return np.where((lam == 1.0)[:, None], p1, out)


def tangent_on(rings: GrownRings, prim: IntArray, lam: FloatArray) -> FloatArray:
    """Unit direction of travel (solid on the left) at ``lam`` along primitives ``prim``."""
    d = rings.p1[prim] - rings.p0[prim]
    norm = np.hypot(d[:, 0], d[:, 1])
    out = d / np.where(norm > 0, norm, 1.0)[:, None]
    arc = rings.kind[prim] == ARC
    if arc.any():
        idx = np.flatnonzero(arc)
        pr = prim[idx]
        a = rings.theta0[pr] + lam[idx] * rings.sweep[pr]
        out[idx] = np.stack([-np.sin(a), np.cos(a)], axis=1)
    return out
