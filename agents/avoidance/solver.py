"""The velocity nearest the preferred one outside every cone (the HRVO library's construction).

The optimum of |v - v_pref| over the disc |v| <= max_speed minus open cones lies at one of a few
candidate points; the candidates are built and ordered exactly as the HRVO library does
(navground 0.7.0, `HRVO::Agent::computeNewVelocity`):

1. the preferred velocity, clipped to the speed disc;
2. for each cone i: the projections of v_pref onto its right and left sides (when v_pref is on the
   inner side of that side and the foot is on the ray and strictly inside the disc);
3. for each cone j: the intersections of its right, then left side with the speed circle
   (both roots, larger first, when on the ray);
4. for each pair i < j: the intersections side1_i/side1_j, side2_i/side1_j, side1_i/side2_j,
   side2_i/side2_j (when on both rays and strictly inside the disc).

They are sorted by |v - v_pref|^2, ties kept in that order (the library's std::multimap), and the
first that lies in no cone other than the one or two it was built on is the answer.

Infeasible (every candidate lies in some cone): the library's fallback, kept here on purpose. Each
candidate is charged with the first cone, in priority order, that contains it; the candidate whose
first violated cone comes latest wins (ties: the nearest to v_pref). The cones come nearest and
most important first (`decide.py`), so the fallback keeps clear of walls, then of the nearest
robots, and gives up the farthest constraint.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .cones import Cones, FloatArray, _det

BoolArray = NDArray[np.bool_]


def _projections(c: Cones, pref: FloatArray, vmax2: float) -> tuple[FloatArray, BoolArray]:
    rel = pref[None, :] - c.apex
    d1 = np.einsum("ij,ij->i", rel, c.side1)
    d2 = np.einsum("ij,ij->i", rel, c.side2)
    p1 = c.apex + d1[:, None] * c.side1
    p2 = c.apex + d2[:, None] * c.side2
    ok1 = (d1 > 0.0) & (_det(c.side1, rel) > 0.0) & (np.einsum("ij,ij->i", p1, p1) < vmax2)
    ok2 = (d2 > 0.0) & (_det(c.side2, rel) < 0.0) & (np.einsum("ij,ij->i", p2, p2) < vmax2)
    pts = np.stack([p1, p2], axis=1).reshape(-1, 2)
    return pts, np.stack([ok1, ok2], axis=1).reshape(-1)


def _circle_hits(c: Cones, vmax2: float) -> tuple[FloatArray, BoolArray]:
    sides = np.stack([c.side1, c.side2], axis=1)  # (n, 2, 2)
    apex = c.apex[:, None, :]
    along = -np.einsum("nsk,nsk->ns", apex.repeat(2, axis=1), sides)
    across = apex[..., 0] * sides[..., 1] - apex[..., 1] * sides[..., 0]
    disc = vmax2 - across * across
    root = np.sqrt(np.maximum(disc, 0.0))
    t = np.stack([along + root, along - root], axis=2)  # (n, side, root)
    ok = (disc > 0.0)[..., None] & (t >= 0.0)
    pts = apex[:, :, None, :] + t[..., None] * sides[:, :, None, :]
    return pts.reshape(-1, 2), ok.reshape(-1)


def _pair_hits(
    c: Cones, vmax2: float
) -> tuple[FloatArray, BoolArray, NDArray[np.intp], NDArray[np.intp]]:
    i, j = np.triu_indices(len(c), 1)
    di = c.apex[j] - c.apex[i]
    pts, oks = [], []
    for a_side, b_side in (
        (c.side1, c.side1),
        (c.side2, c.side1),
        (c.side1, c.side2),
        (c.side2, c.side2),
    ):
        a, b = a_side[i], b_side[j]
        d = _det(a, b)
        nz = d != 0.0
        safe = np.where(nz, d, 1.0)
        s = _det(di, b) / safe
        t = _det(di, a) / safe
        p = c.apex[i] + s[:, None] * a
        pts.append(p)
        oks.append(nz & (s >= 0.0) & (t >= 0.0) & (np.einsum("ij,ij->i", p, p) < vmax2))
    return (
        np.stack(pts, axis=1).reshape(-1, 2),
        np.stack(oks, axis=1).reshape(-1),
        np.repeat(i, 4),
        np.repeat(j, 4),
    )


def solve(c: Cones, preferred: FloatArray, max_speed: float) -> tuple[FloatArray, bool]:
    """The chosen velocity and whether it lies outside every cone."""
    vmax2 = max_speed * max_speed
    p2 = float(preferred @ preferred)
    first = preferred if p2 < vmax2 or p2 == 0.0 else max_speed * preferred / np.sqrt(p2)
    n = len(c)
    if n == 0:
        return first.copy(), True
    # The clipped preferred velocity is the nearest point of the disc to v_pref, so when it is
    # outside every cone it is the answer the sorted candidates would give: skip building them.
    if not c.contains(first[None, :]).any():
        return first.copy(), True
    proj, proj_ok = _projections(c, preferred, vmax2)
    circ, circ_ok = _circle_hits(c, vmax2)
    if n > 1:
        pair, pair_ok, pi, pj = _pair_hits(c, vmax2)
    else:
        pair, pair_ok = np.zeros((0, 2)), np.zeros(0, dtype=bool)
        pi = pj = np.zeros(0, dtype=np.intp)
    ar = np.arange(n)
    points = np.concatenate([first[None, :], proj[proj_ok], circ[circ_ok], pair[pair_ok]])
    own1 = np.concatenate(
        [[-1], np.repeat(ar, 2)[proj_ok], np.full(int(circ_ok.sum()), -1), pi[pair_ok]]
    )
    own2 = np.concatenate([[-1], np.repeat(ar, 2)[proj_ok], np.repeat(ar, 4)[circ_ok], pj[pair_ok]])
    delta = points - preferred[None, :]
    order = np.argsort(np.einsum("ij,ij->i", delta, delta), kind="stable")
    points, own1, own2 = points[order], own1[order], own2[order]
    inside = c.contains(points)
    inside &= (ar[None, :] != own1[:, None]) & (ar[None, :] != own2[:, None])
    hit = inside.any(axis=1)
    if not hit.all():
        return points[int(np.argmin(hit))].copy(), True
    first_violated = np.argmax(inside, axis=1)
    return points[int(np.argmax(first_violated))].copy(), False
