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

from circumnav.agents.avoidance.cones import Cones, FloatArray

BoolArray = NDArray[np.bool_]


def _projections(
    apex: FloatArray, sides: FloatArray, pref: FloatArray, vmax2: float
) -> tuple[FloatArray, BoolArray]:
    """Feet of v_pref on each side, cone-major then side (the library's order)."""
    rel = (pref[None, :] - apex)[:, None, :]  # (n, 1, 2)
    dot = (rel * sides).sum(axis=2)  # (n, side)
    across = sides[..., 0] * rel[..., 1] - sides[..., 1] * rel[..., 0]
    pts = apex[:, None, :] + dot[..., None] * sides
    inner = np.stack([across[:, 0] > 0.0, across[:, 1] < 0.0], axis=1)
    ok = (dot > 0.0) & inner & ((pts * pts).sum(axis=2) < vmax2)
    return pts.reshape(-1, 2), ok.reshape(-1)


def _circle_hits(apex: FloatArray, sides: FloatArray, vmax2: float) -> tuple[FloatArray, BoolArray]:
    """Each side's crossings of the speed circle, cone-major, then side, then the larger root."""
    a = apex[:, None, :]
    along = -(a * sides).sum(axis=2)  # (n, side)
    across = a[..., 0] * sides[..., 1] - a[..., 1] * sides[..., 0]
    disc = vmax2 - across * across
    root = np.sqrt(np.maximum(disc, 0.0))
    t = np.stack([along + root, along - root], axis=2)  # (n, side, root)
    ok = (disc > 0.0)[..., None] & (t >= 0.0)
    pts = a[:, :, None, :] + t[..., None] * sides[:, :, None, :]
    return pts.reshape(-1, 2), ok.reshape(-1)


_A_SIDE = np.array(
    [0, 1, 0, 1]
)  # side1_i/side1_j, side2_i/side1_j, side1_i/side2_j, side2_i/side2_j
_B_SIDE = np.array([0, 0, 1, 1])


def _pair_hits(
    apex: FloatArray, sides: FloatArray, vmax2: float
) -> tuple[FloatArray, BoolArray, NDArray[np.intp], NDArray[np.intp]]:
    """Crossings of the sides of cones i < j, pair-major, in the library's four combinations."""
    i, j = np.triu_indices(len(apex), 1)
    a = sides[i][:, _A_SIDE, :]  # (pairs, 4, 2)
    b = sides[j][:, _B_SIDE, :]
    di = (apex[j] - apex[i])[:, None, :]
    d = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    nz = d != 0.0
    safe = np.where(nz, d, 1.0)
    s = (di[..., 0] * b[..., 1] - di[..., 1] * b[..., 0]) / safe
    t = (di[..., 0] * a[..., 1] - di[..., 1] * a[..., 0]) / safe
    pts = apex[i][:, None, :] + s[..., None] * a
    ok = nz & (s >= 0.0) & (t >= 0.0) & ((pts * pts).sum(axis=2) < vmax2)
    return pts.reshape(-1, 2), ok.reshape(-1), np.repeat(i, 4), np.repeat(j, 4)


def solve(c: Cones, preferred: FloatArray, max_speed: float) -> tuple[FloatArray, bool]:
    """The chosen velocity and whether it lies outside every cone."""
    vmax2 = max_speed * max_speed
    p2 = float(preferred[0] * preferred[0] + preferred[1] * preferred[1])
    first = preferred if p2 < vmax2 or p2 == 0.0 else max_speed * preferred / np.sqrt(p2)
    n = len(c)
    if n == 0:
        return first.copy(), True
    # The clipped preferred velocity is the nearest point of the disc to v_pref, so when it is
    # outside every cone it is the answer the sorted candidates would give: skip building them.
    if not c.contains(first[None, :]).any():
        return first.copy(), True
    sides = np.stack([c.side1, c.side2], axis=1)  # (n, side, 2)
    # Nearly parallel sides cross far away, where squares overflow to inf (and inf - inf is
    # NaN): such candidates fail the speed test below and are dropped, so the warnings say
    # nothing a caller could act on (hypothesis met them with sensed values near 1e12).
    with np.errstate(over="ignore", invalid="ignore"):
        proj, proj_ok = _projections(c.apex, sides, preferred, vmax2)
        circ, circ_ok = _circle_hits(c.apex, sides, vmax2)
        if n > 1:
            pair, pair_ok, pi, pj = _pair_hits(c.apex, sides, vmax2)
    if n <= 1:
        pair, pair_ok = np.zeros((0, 2)), np.zeros(0, dtype=bool)
        pi = pj = np.zeros(0, dtype=np.intp)
    ar = np.arange(n)
    points = np.concatenate([first[None, :], proj[proj_ok], circ[circ_ok], pair[pair_ok]])
    own1 = np.concatenate(
        [[-1], np.repeat(ar, 2)[proj_ok], np.full(int(circ_ok.sum()), -1), pi[pair_ok]]
    )
    own2 = np.concatenate([[-1], np.repeat(ar, 2)[proj_ok], np.repeat(ar, 4)[circ_ok], pj[pair_ok]])
    delta = points - preferred[None, :]
    order = np.argsort((delta * delta).sum(axis=1), kind="stable")
    points, own1, own2 = points[order], own1[order], own2[order]
    inside = c.contains(points)
    inside &= (ar[None, :] != own1[:, None]) & (ar[None, :] != own2[:, None])
    hit = inside.any(axis=1)
    if not hit.all():
        return points[int(np.argmin(hit))].copy(), True
    first_violated = np.argmax(inside, axis=1)
    return points[int(np.argmax(first_violated))].copy(), False
