"""Stitching the free pieces into the closed loops that bound the free configuration space.

Each piece keeps the solid on its left, so where one piece ends (entering another wall's
stadium) the next one starts (leaving it): pieces are joined end to start, nearest first. The
sign of a loop's area says what it bounds: positive, a C-obstacle (one or more grown obstacles
that overlap); negative, a free region it encloses (the shrunk outer boundary, or a courtyard
inside a C-obstacle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from circumnav.world.geometry.cspace.clip import Pieces
from circumnav.world.geometry.cspace.grown import ARC, FloatArray, GrownRings, IntArray, point_on


class CSpaceError(Exception):
    """The free boundary could not be stitched into closed loops (a degenerate map)."""


@dataclass(frozen=True, eq=False)
class Loops:
    """Free pieces and the loops through them (solid on the left).

    ``prim``/``lo``/``hi`` describe piece ``i``; ``start``/``end`` are its end points,
    ``length`` its length, ``loop_of[i]`` its loop. ``loops[k]`` lists loop ``k``'s pieces in
    order; ``area[k]`` is its signed area.
    """

    prim: IntArray
    lo: FloatArray
    hi: FloatArray
    start: FloatArray
    end: FloatArray
    length: FloatArray
    loop_of: IntArray
    loops: tuple[IntArray, ...]
    area: FloatArray


def piece_lengths(rings: GrownRings, prim: IntArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    d = rings.p1[prim] - rings.p0[prim]
    seg = np.hypot(d[:, 0], d[:, 1]) * (hi - lo)
    arc = rings.contact * rings.sweep[prim] * (hi - lo)
    return np.where(rings.kind[prim] == ARC, arc, seg)


def _area_terms(
    rings: GrownRings,
    prim: IntArray,
    lo: FloatArray,
    hi: FloatArray,
    start: FloatArray,
    end: FloatArray,
) -> FloatArray:
    """Twice the signed-area contribution of each piece (Green's theorem, exact for arcs)."""
    chord = start[:, 0] * end[:, 1] - end[:, 0] * start[:, 1]
    c = rings.centre[prim]
    rc = rings.contact
    arc = (
        rc * rc * rings.sweep[prim] * (hi - lo)
        + c[:, 0] * (end[:, 1] - start[:, 1])
        - c[:, 1] * (end[:, 0] - start[:, 0])
    )
    return np.where(rings.kind[prim] == ARC, arc, chord)


def _successors(start: FloatArray, end: FloatArray, tol: float) -> IntArray:
    """For each piece the piece that starts where it ends: nearest pairs first, each start
    used once (so two nearly coinciding junctions are not confused)."""
    n = start.shape[0]
    k = min(4, n)
    dist, idx = cKDTree(start).query(end, k=k)
    dist = np.asarray(dist).reshape(n, k)
    idx = np.asarray(idx).reshape(n, k)
    src = np.repeat(np.arange(n), k)
    dst, dd = idx.ravel(), dist.ravel()
    ok = dd <= tol
    src, dst, dd = src[ok], dst[ok], dd[ok]
    succ = np.full(n, -1, dtype=np.int64)
    used = np.zeros(n, dtype=bool)
    for i in np.argsort(dd, kind="stable"):
        s, t = src[i], dst[i]
        if succ[s] < 0 and not used[t]:
            succ[s] = t
            used[t] = True
    if (succ < 0).any():
        bad = int(np.flatnonzero(succ < 0)[0])
        raise CSpaceError(f"free boundary does not close at ({end[bad, 0]:.9g}, {end[bad, 1]:.9g})")
    return succ


def stitch(rings: GrownRings, pieces: Pieces) -> Loops:
    """Join the pieces into loops; pieces shorter than ``1e-12`` of the map's size are dropped
    (the junction tolerance bridges them)."""
    length = piece_lengths(rings, pieces.prim, pieces.lo, pieces.hi)
    keep = length > 1e-12 * rings.scale
    prim, lo, hi, length = pieces.prim[keep], pieces.lo[keep], pieces.hi[keep], length[keep]
    start = point_on(rings, prim, lo)
    end = point_on(rings, prim, hi)
    n = prim.size
    loop_of = np.full(n, -1, dtype=np.int64)
    loops: list[IntArray] = []
    if n:
        succ = _successors(start, end, 1e-6 * rings.scale)
        for first in range(n):
            if loop_of[first] >= 0:
                continue
            order = [first]
            loop_of[first] = len(loops)
            nxt = int(succ[first])
            while nxt != first:
                if loop_of[nxt] >= 0:
                    raise CSpaceError("free boundary pieces do not form simple loops")
                loop_of[nxt] = len(loops)
                order.append(nxt)
                nxt = int(succ[nxt])
            loops.append(np.asarray(order, dtype=np.int64))
    terms = _area_terms(rings, prim, lo, hi, start, end)
    area = np.array([0.5 * float(np.sum(terms[lp])) for lp in loops])
    return Loops(
        prim=prim,
        lo=lo,
        hi=hi,
        start=start,
        end=end,
        length=length,
        loop_of=loop_of,
        loops=tuple(loops),
        area=area,
    )
