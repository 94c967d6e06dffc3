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

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from .cones import Cones, FloatArray

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]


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


@lru_cache(maxsize=64)
def _pair_index(n: int) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """The pairs i < j of n cones (``np.triu_indices``) and each repeated for its four
    crossings; the same arrays for every decision with n cones, so built once."""
    i, j = np.triu_indices(n, 1)
    out = (i, j, np.repeat(i, 4), np.repeat(j, 4))
    for a in out:
        a.setflags(write=False)
    return out


def _pair_hits(
    apex: FloatArray, sides: FloatArray, vmax2: float
) -> tuple[FloatArray, BoolArray, NDArray[np.intp], NDArray[np.intp]]:
    """Crossings of the sides of cones i < j, pair-major, in the library's four combinations."""
    i, j, i4, j4 = _pair_index(len(apex))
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
    return pts.reshape(-1, 2), ok.reshape(-1), i4, j4


def _judge(
    c: Cones, points: FloatArray, own1: NDArray[np.intp], own2: NDArray[np.intp]
) -> tuple[BoolArray, NDArray[np.intp]]:
    """For each candidate: whether it lies in a cone other than its own, and the first such
    cone in priority order (0 when none)."""
    ar = np.arange(len(c))
    inside = c.contains(points)
    inside &= (ar[None, :] != own1[:, None]) & (ar[None, :] != own2[:, None])
    hit: BoolArray = np.asarray(inside.any(axis=1))
    return hit, np.asarray(np.argmax(inside, axis=1), dtype=np.intp)


class Solver:
    """:func:`solve` for several preferred velocities against the same cones (the stall
    detour of ``decide.py`` asks up to four times).

    The candidates that do not depend on the preferred velocity -- the sides' crossings of
    the speed circle and of each other, most of them -- are built and tested against the
    cones once, at the first question that needs them; each question then adds only its own
    (the clipped preferred velocity and its projections on the sides). The answers are
    :func:`solve`'s, bit for bit: the same candidates, in the same order, each computed and
    tested by the same operations.
    """

    def __init__(self, c: Cones, max_speed: float):
        self.c = c
        self.max_speed = max_speed
        self.vmax2 = max_speed * max_speed
        self._fixed: tuple[FloatArray, BoolArray, NDArray[np.intp]] | None = None
        self._sides: FloatArray | None = None

    def _sides_of(self) -> FloatArray:
        if self._sides is None:
            self._sides = np.stack([self.c.side1, self.c.side2], axis=1)  # (n, side, 2)
        return self._sides

    def _fixed_candidates(self) -> tuple[FloatArray, BoolArray, NDArray[np.intp]]:
        if self._fixed is None:
            c, n, vmax2 = self.c, len(self.c), self.vmax2
            sides = self._sides_of()
            with np.errstate(over="ignore", invalid="ignore"):  # see solve()
                circ, circ_ok = _circle_hits(c.apex, sides, vmax2)
                if n > 1:
                    pair, pair_ok, pi, pj = _pair_hits(c.apex, sides, vmax2)
            if n <= 1:
                pair, pair_ok = np.zeros((0, 2)), np.zeros(0, dtype=bool)
                pi = pj = np.zeros(0, dtype=np.intp)
            ar = np.arange(n)
            points = np.concatenate([circ[circ_ok], pair[pair_ok]])
            own1 = np.concatenate([np.full(int(circ_ok.sum()), -1), pi[pair_ok]])
            own2 = np.concatenate([np.repeat(ar, 4)[circ_ok], pj[pair_ok]])
            hit, first_violated = _judge(c, points, own1, own2)
            self._fixed = (points, hit, first_violated)
        return self._fixed

    def solve(self, preferred: FloatArray) -> tuple[FloatArray, bool]:
        """The chosen velocity and whether it lies outside every cone."""
        c, max_speed, vmax2 = self.c, self.max_speed, self.vmax2
        p2 = float(preferred[0] * preferred[0] + preferred[1] * preferred[1])
        first = preferred if p2 < vmax2 or p2 == 0.0 else max_speed * preferred / np.sqrt(p2)
        n = len(c)
        if n == 0:
            return first.copy(), True
        # The clipped preferred velocity is the nearest point of the disc to v_pref, so when it
        # is outside every cone it is the answer the sorted candidates would give: skip them.
        if not c.contains(first[None, :]).any():
            return first.copy(), True
        with np.errstate(over="ignore", invalid="ignore"):
            proj, proj_ok = _projections(c.apex, self._sides_of(), preferred, vmax2)
        ar = np.arange(n)
        own = np.concatenate([[-1], np.repeat(ar, 2)[proj_ok]])
        mine = np.concatenate([first[None, :], proj[proj_ok]])
        hit_mine, fv_mine = _judge(c, mine, own, own)
        fixed, hit_fixed, fv_fixed = self._fixed_candidates()
        # The library's order: the preferred velocity, the projections, then the rest.
        points = np.concatenate([mine, fixed])
        delta = points - preferred[None, :]
        order = np.argsort((delta * delta).sum(axis=1), kind="stable")
        hit = np.concatenate([hit_mine, hit_fixed])[order]
        if not hit.all():
            return points[order[int(np.argmin(hit))]].copy(), True
        first_violated = np.concatenate([fv_mine, fv_fixed])[order]
        return points[order[int(np.argmax(first_violated))]].copy(), False


def solve(c: Cones, preferred: FloatArray, max_speed: float) -> tuple[FloatArray, bool]:
    """The chosen velocity and whether it lies outside every cone.

    Nearly parallel sides cross far away, where squares overflow to inf (and inf - inf is
    NaN): such candidates fail the speed test and are dropped, so the warnings say nothing a
    caller could act on (hypothesis met them with sensed values near 1e12)."""
    return Solver(c, max_speed).solve(preferred)
