"""Disc bitangents: segments tangent to two grown obstacles, clear of every other one.

**Which tangents the paper's definition keeps.** For points (Sec 2, :mod:`..bitangents`) a
segment ``u w`` is a bitangent when the line supports each polygon locally at its end (each
polygon on one closed side of the line, independently) and the open segment is free. Both
kinds of common support line pass: the polygons on the *same* side (an outer tangent, an edge of
their convex hull) or on *opposite* sides (an inner, separating tangent). For discs the grown
obstacle at a convex vertex is the arc of radius R around it, so a line supports it there exactly
when it is tangent to the arc at a point of the arc, with the arc on the side where the polygon
was. For two vertices ``u``, ``w`` the circles of radius R have four common tangents; the
definition keeps

* an **outer** tangent when the line ``u w`` itself supports both polygons on the same side
  ``s``: the line ``u w`` moved by R away from them (parallel, same length), touching at
  ``u - s R n`` and ``w - s R n`` (``n`` the unit left normal of ``u -> w``);
* an **inner** tangent for each side ``s`` whose line supports ``u``'s polygon on side ``s`` and
  ``w``'s on ``-s``: the line through the midpoint of ``u w`` turned by ``asin(2R/|uw|)`` towards
  ``s``, of length ``sqrt(|uw|^2 - 4R^2)``. It is tested for support itself: turning it may make
  it cut a corner that ``u w`` supported, or support one that ``u w`` cut (a sharp spike).

The other tangents touch the circle off the arc, inside the grown obstacle. At R = 0 all four
coincide with ``u w`` and the rule is the point rule; ``u``'s side then comes from exact
orientations, as does the outer tangents' (their direction is ``w - u`` exactly).

A tangent is kept when, in addition, no edge other than its end vertices' own comes within the
contact radius of the closed segment (:mod:`.clearance`), and an own edge does not run along it:
an own edge is never closer than R except when it lies on the line (the tangent touches the arc
at its end), and then it blocks only if it runs forward along the segment, as an edge along a
point bitangent does. Sec 5.1 **corner segments** run from the corner point of a convex corner of
the outer boundary (where the disc touches both walls) to a tangent point on an obstacle's arc,
pointing strictly into the corner's free wedge.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from circumnav.world.geometry.bitangents import blocked_segments
from circumnav.world.geometry.candidates import candidate_pairs
from circumnav.world.geometry.cspace.clearance import WallIndex
from circumnav.world.geometry.cspace.grown import FloatArray, GrownRings, IntArray
from circumnav.world.geometry.predicates import orient_points

_TOL = 1e-12  # relative tolerance of float support tests (inner tangents, corner segments)
_BLOCK = 400_000  # candidate lines handled at once


@dataclass(frozen=True)
class TangentSet:
    """Undirected disc bitangents between layout vertices ``a[i]`` and ``b[i]`` (for a corner
    segment ``a[i]`` is the boundary corner), touching at ``ta[i]`` and ``tb[i]``."""

    a: IntArray
    b: IntArray
    ta: FloatArray
    tb: FloatArray
    corner: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.a.shape[0])


@dataclass
class _Lines:
    a: IntArray
    b: IntArray
    ta: FloatArray
    tb: FloatArray
    exact: NDArray[np.bool_]  # incident collinearity decided by exact orientation about a, b

    @staticmethod
    def concat(parts: list[_Lines]) -> _Lines:
        if not parts:
            z = np.zeros(0, dtype=np.int64)
            return _Lines(z, z, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=bool))
        return _Lines(
            np.concatenate([p.a for p in parts]),
            np.concatenate([p.b for p in parts]),
            np.concatenate([p.ta for p in parts]),
            np.concatenate([p.tb for p in parts]),
            np.concatenate([p.exact for p in parts]),
        )

    def select(self, ok: NDArray[np.bool_]) -> _Lines:
        return _Lines(self.a[ok], self.b[ok], self.ta[ok], self.tb[ok], self.exact[ok])


def _support_side(o_prev: IntArray, o_next: IntArray) -> IntArray:
    """Side (+1 left, -1 right) on which both neighbours lie (closed), 0 if not supported."""
    ok = (o_prev * o_next >= 0) & ((o_prev != 0) | (o_next != 0))
    return np.where(ok, np.sign(o_prev + o_next), 0).astype(np.int64)


def _float_side_ok(
    f: FloatArray, vertex: FloatArray, nb: FloatArray, side: float | IntArray | FloatArray
) -> NDArray[np.bool_]:
    d = nb - vertex
    cross = f[:, 0] * d[:, 1] - f[:, 1] * d[:, 0]
    scale = np.hypot(f[:, 0], f[:, 1]) * np.hypot(d[:, 0], d[:, 1])
    return side * cross >= -_TOL * scale


def _left_normal(d: FloatArray) -> FloatArray:
    n = np.hypot(d[:, 0], d[:, 1])
    return np.stack([-d[:, 1] / n, d[:, 0] / n], axis=1)


def _pair_lines(rings: GrownRings, u: IntArray, w: IntArray) -> list[_Lines]:
    """Outer (or, with R = 0, the point) tangents and inner tangents of vertex pairs."""
    pts = rings.layout.points
    pu, pw = pts[u], pts[w]
    side_u = _support_side(
        orient_points(pu, pw, pts[rings.s_prev[u]]), orient_points(pu, pw, pts[rings.s_next[u]])
    )
    side_w = _support_side(
        orient_points(pu, pw, pts[rings.s_prev[w]]), orient_points(pu, pw, pts[rings.s_next[w]])
    )
    rc = rings.contact
    if rc == 0.0:
        ok = (side_u != 0) & (side_w != 0)
        return [_Lines(u[ok], w[ok], pu[ok], pw[ok], np.ones(int(ok.sum()), dtype=bool))]
    ok = (side_u != 0) & (side_u == side_w)
    n = _left_normal(pw[ok] - pu[ok])
    shift = (side_u[ok] * rc)[:, None] * n
    out = [_Lines(u[ok], w[ok], pu[ok] - shift, pw[ok] - shift, np.ones(int(ok.sum()), bool))]
    d = pw - pu
    length = np.hypot(d[:, 0], d[:, 1])
    far = length > 2.0 * rc * (1.0 + 1e-12)
    u2, w2, pu2, pw2, d2, l2 = u[far], w[far], pu[far], pw[far], d[far], length[far]
    e = d2 / l2[:, None]
    ne = np.stack([-e[:, 1], e[:, 0]], axis=1)
    for s in (1.0, -1.0):
        sin = s * 2.0 * rc / l2
        cos = np.sqrt(1.0 - sin * sin)
        f = cos[:, None] * e + sin[:, None] * ne
        nf = np.stack([-f[:, 1], f[:, 0]], axis=1)
        ta = pu2 - s * rc * nf
        tb = pw2 + s * rc * nf
        good = _float_side_ok(f, pu2, pts[rings.s_prev[u2]], s)
        good &= _float_side_ok(f, pu2, pts[rings.s_next[u2]], s)
        good &= _float_side_ok(f, pw2, pts[rings.s_prev[w2]], -s)
        good &= _float_side_ok(f, pw2, pts[rings.s_next[w2]], -s)
        out.append(_Lines(u2[good], w2[good], ta[good], tb[good], np.zeros(int(good.sum()), bool)))
    return out


def _corner_lines(rings: GrownRings, c: IntArray, p: FloatArray, w: IntArray) -> list[_Lines]:
    """Corner segments from boundary corners ``c`` (their corner points ``p``) to vertices ``w``."""
    pts = rings.layout.points
    pw, pc = pts[w], pts[c]
    nxt, prv = pts[rings.s_next[c]], pts[rings.s_prev[c]]
    rc = rings.contact
    if rc == 0.0:
        side = _support_side(
            orient_points(pc, pw, pts[rings.s_prev[w]]), orient_points(pc, pw, pts[rings.s_next[w]])
        )
        wedge = (orient_points(pc, nxt, pw) < 0) & (orient_points(prv, pc, pw) < 0)
        ok = (side != 0) & wedge
        return [_Lines(c[ok], w[ok], pc[ok], pw[ok], np.ones(int(ok.sum()), dtype=bool))]
    g = p - pw
    dist = np.hypot(g[:, 0], g[:, 1])
    far = dist > rc * (1.0 + 1e-12)
    c, p, w, pw, g, dist = c[far], p[far], w[far], pw[far], g[far], dist[far]
    nxt, prv, pc = nxt[far], prv[far], pc[far]
    g = g / dist[:, None]
    gamma = np.arccos(rc / dist)
    out = []
    for sigma in (1.0, -1.0):
        cg, sg = np.cos(sigma * gamma), np.sin(sigma * gamma)
        nu = np.stack([cg * g[:, 0] - sg * g[:, 1], sg * g[:, 0] + cg * g[:, 1]], axis=1)
        t = pw + rc * nu
        f = t - p
        side = np.sign(f[:, 0] * (pw[:, 1] - p[:, 1]) - f[:, 1] * (pw[:, 0] - p[:, 0]))
        good = _float_side_ok(f, pw, pts[rings.s_prev[w]], side)
        good &= _float_side_ok(f, pw, pts[rings.s_next[w]], side)
        # Strictly into the corner's free wedge: right of both walls (solid-left direction).
        good &= ~_float_side_ok(f, pc, nxt, -1.0) & ~_float_side_ok(f, pc, 2.0 * pc - prv, -1.0)
        out.append(_Lines(c[good], w[good], p[good], t[good], np.zeros(int(good.sum()), bool)))
    return out


def _own_edge_runs_along(rings: GrownRings, lines: _Lines, corner: bool) -> NDArray[np.bool_]:
    """An own edge of an end vertex that lies on the tangent line and runs along the segment."""
    pts = rings.layout.points
    pa, pb = pts[lines.a], pts[lines.b]
    f = lines.tb - lines.ta
    bad = np.zeros(lines.a.size, dtype=bool)
    ends = [(lines.b, pb, -1.0)] if corner else [(lines.a, pa, 1.0), (lines.b, pb, -1.0)]
    for v, pv, forward in ends:
        for nb in (rings.s_prev[v], rings.s_next[v]):
            dx = pts[nb] - pv
            exact_on = orient_points(pa, pb, pts[nb]) == 0
            cross = f[:, 0] * dx[:, 1] - f[:, 1] * dx[:, 0]
            scale = np.hypot(f[:, 0], f[:, 1]) * np.hypot(dx[:, 0], dx[:, 1])
            float_on = np.abs(cross) <= _TOL * scale
            on = np.where(lines.exact, exact_on, float_on)
            ahead = forward * (f[:, 0] * dx[:, 0] + f[:, 1] * dx[:, 1]) > 0
            bad |= on & ahead
    return bad


def _clear(walls: WallIndex, lines: _Lines, corner: bool) -> _Lines:
    rings = walls.rings
    lines = lines.select(~_own_edge_runs_along(rings, lines, corner))
    own = np.stack([rings.s_prev[lines.a], lines.a, rings.s_prev[lines.b], lines.b], axis=1).astype(
        np.int64
    )
    return lines.select(~walls.blocked(lines.ta, lines.tb, own))


def candidate_vertex_pairs(rings: GrownRings, vertices: IntArray) -> tuple[IntArray, IntArray]:
    """Pairs ``u < w`` of ``vertices`` that can carry a disc bitangent: the point-robot pruning
    (:func:`..candidates.candidate_pairs`) with the support test loosened by the inner tangents'
    turn, then the exact test that the open segment ``u w`` meets no obstacle. Both are
    necessary: an outer tangent is ``u w`` moved by R, and points of ``u w`` are closer than R
    to an inner tangent's points, so a clear tangent leaves ``u w`` free."""
    layout = rings.layout
    a, b = candidate_pairs(layout, radius=rings.contact)
    keep = ~layout.convex_corner[a] & np.isin(a, vertices) & np.isin(b, vertices)
    a, b = a[keep], b[keep]
    free = ~blocked_segments(layout, a, b)
    return a[free], b[free]


def _all_pairs(rings: GrownRings, vertices: IntArray) -> Iterator[tuple[IntArray, IntArray]]:
    rows = max(1, _BLOCK // max(vertices.size, 1))
    for lo in range(0, vertices.size, rows):
        u = np.repeat(vertices[lo : lo + rows], vertices.size)
        w = np.tile(vertices, min(rows, vertices.size - lo))
        keep = (u < w) & (w != rings.s_next[u]) & (w != rings.s_prev[u])
        yield u[keep], w[keep]


def find_tangents(
    rings: GrownRings,
    vertices: IntArray,
    corners: IntArray,
    corner_points: FloatArray,
    pairs: tuple[IntArray, IntArray] | None = None,
) -> TangentSet:
    """Disc bitangents among ``vertices`` (arc vertices; every bitangent-eligible vertex when
    R = 0) and corner segments from boundary ``corners`` (their stations at ``corner_points``)
    to the obstacle vertices among ``vertices``. Each undirected segment once; pairs ``u < w``.

    ``pairs`` restricts the vertex pairs tried (:func:`candidate_vertex_pairs`); without it
    every pair is (slow: for tests).
    """
    vertices = np.sort(np.asarray(vertices, dtype=np.int64))
    walls = WallIndex(rings)
    parts: list[_Lines] = []
    blocks = [pairs] if pairs is not None else _all_pairs(rings, vertices)
    for u, w in blocks:
        for lo in range(0, u.size, _BLOCK):
            for lines in _pair_lines(rings, u[lo : lo + _BLOCK], w[lo : lo + _BLOCK]):
                parts.append(_clear(walls, lines, corner=False))
    n_plain = len(parts)
    targets = vertices[rings.layout.owner[vertices] >= 0]
    for k, c in enumerate(np.asarray(corners, dtype=np.int64)):
        cs = np.full(targets.size, c)
        ps = np.broadcast_to(corner_points[k], (targets.size, 2)).copy()
        for lines in _corner_lines(rings, cs, ps, targets):
            parts.append(_clear(walls, lines, corner=True))
    plain = _Lines.concat(parts[:n_plain])
    corner = _Lines.concat(parts[n_plain:])
    return TangentSet(
        a=np.concatenate([plain.a, corner.a]),
        b=np.concatenate([plain.b, corner.b]),
        ta=np.concatenate([plain.ta, corner.ta]),
        tb=np.concatenate([plain.tb, corner.tb]),
        corner=np.concatenate([np.zeros(plain.a.size, bool), np.ones(corner.a.size, bool)]),
    )
