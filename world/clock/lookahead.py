"""How far ahead a clock may release events without changing the outcome.

A robot whose event happens at time ``t_x`` at vertex ``v_x`` can influence vertex ``v`` (place
a marker there, speak there, stand there) no earlier than ``t_x + d(v_x, v)``, where ``d`` is the
shortest travel time over the actions robots have: boundary steps (directed, counter-clockwise)
and bitangents (both ways). So an event at ``(t, v)`` can be released together with the earlier
ones when every other pending event ``(t_x, v_x)`` with ``t_x < t`` has ``t_x + d(v_x, v) > t``.
This is conservative parallel discrete-event simulation with a lookahead per pair of vertices;
on maps too big for a distance matrix the straight-line distance stands in for the shortest
path (every path is at least that long), and the uniform lookahead (the shortest edge) is the
special case for what has no places.

The bound is not assumed here: the motion model declares how soon moving can carry influence from
one place to another (:meth:`~circumnav.world.motion.base.MotionModel.influence_bound`), and the
radio may shorten it (:meth:`~circumnav.world.radio.base.Radio.influence_bound`: a radio that
reaches across the map makes it zero). An :class:`InfluenceBound` answers the one question the
scheduler asks: which of the pending events may be released now.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from circumnav.world.environment import Environment

#: Above this many vertices the matrix (float32, n^2) is not worth its memory.
MAX_VERTICES = 3000


def travel_times(env: Environment, speed: float) -> NDArray[np.float32] | None:
    """All-pairs shortest travel times (``None`` if the map is too big for a matrix)."""
    n = env.n_vertices
    if n > MAX_VERTICES or n == 0:
        return None
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    for v in range(n):
        rows.append(v)
        cols.append(env.next_vertex(v))
        vals.append(env.edge_length(v) / speed)
        for b in env.bitangents_at(v):
            rows.append(v)
            cols.append(b.target)
            vals.append(b.length / speed)
    graph = csr_matrix((vals, (rows, cols)), shape=(n, n))
    dist = dijkstra(graph, directed=True)
    # Round down a hair so float error can only make the clock more careful, never less.
    return np.nextafter(dist.astype(np.float32), np.float32(0.0))


#: How many of the earliest events are tested against every event first (see releasable).
PREFILTER = 8


def releasable(
    times: NDArray[np.float64], vertices: NDArray[np.int64], dist: NDArray[np.float32]
) -> NDArray[np.bool_]:
    """Which of the pending events (sorted by time) can be released now.

    Event ``j`` is releasable when no other event ``i`` with ``times[i] < times[j]`` can reach
    ``vertices[j]`` by ``times[j]``. The earliest event is always releasable.

    Only the earliest event at each vertex matters as a blocker (its reach ``t + d`` is the
    smallest of that vertex's, float rounding being monotone), and with ``d(v, v) = 0`` every
    later event at a vertex is blocked by the earliest one there. So the pairwise test runs over
    the distinct vertices, each at its earliest time (:func:`_releasable_sorted`); the answer is
    the plain pairwise test's (a property test compares them).
    """
    k = times.shape[0]
    if k <= 1:
        return np.ones(k, dtype=np.bool_)
    places, first, inverse = np.unique(vertices, return_index=True, return_inverse=True)
    if places.shape[0] == k or np.any(dist[places, places] != 0):
        return _releasable_sorted(times, vertices, dist)
    earliest = times[first]  # times are sorted: a vertex's first event is its earliest
    order = np.argsort(earliest, kind="stable")
    free = np.empty(places.shape[0], dtype=np.bool_)
    free[order] = _releasable_sorted(earliest[order], places[order], dist)
    return np.asarray(free[inverse] & (times == earliest[inverse]), dtype=np.bool_)


def _releasable_sorted(
    times: NDArray[np.float64], vertices: NDArray[np.int64], dist: NDArray[np.float32]
) -> NDArray[np.bool_]:
    """:func:`releasable`'s pairwise test, blockers taken in growing chunks so that it is not
    O(K^2) on every batch: the few earliest events already block most of the later ones, so
    they are tested against everything first, and each next chunk (four times bigger) only
    against the survivors, and only while it is earlier than the latest survivor."""
    k = times.shape[0]
    if k <= 1:
        return np.ones(k, dtype=np.bool_)
    t = times
    # A bound computed pair by pair may test the pairs itself (see _StraightLine.blocks).
    blocks = getattr(dist, "blocks", None)
    alive = np.arange(k)
    start, size = 0, PREFILTER
    while True:
        tc = t[alive]
        # Events at or after the latest survivor's time cannot block any survivor.
        end = int(np.searchsorted(t, tc[-1], side="left"))
        if start >= end:
            break
        stop = min(end, start + size)
        tb = t[start:stop]
        if blocks is not None:
            hit = blocks(tb, vertices[start:stop], tc, vertices[alive]).any(axis=0)
        else:
            reach = tb[:, None] + dist[np.ix_(vertices[start:stop], vertices[alive])]
            hit = ((tb[:, None] < tc[None, :]) & (reach <= tc[None, :])).any(axis=0)
        alive = alive[~hit]
        start, size = stop, 4 * size
    out = np.zeros(k, dtype=np.bool_)
    out[alive] = True
    return out


class InfluenceBound(Protocol):
    """How soon an event at (time, place) can influence an event elsewhere."""

    def horizon(self, t0: float) -> float:
        """Events at or after this time are never releasable together with one at ``t0``
        (``inf``: look at every pending event)."""
        ...

    def releasable(
        self, times: NDArray[np.float64], places: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        """Which of the pending events (sorted by time) may be released now; the earliest one
        always may."""
        ...


@dataclass(frozen=True)
class PairwiseBound:
    """Influence travels from place ``u`` to place ``v`` in no less than ``dist[u, v]``."""

    dist: NDArray[np.float32]

    def horizon(self, t0: float) -> float:
        return float("inf")

    def releasable(
        self, times: NDArray[np.float64], places: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        return releasable(times, places, self.dist)


@dataclass(frozen=True)
class UniformBound:
    """Influence needs ``lookahead`` to reach another place, and none to reach the same one.

    ``UniformBound(0.0)`` releases only the events tied at the earliest time: always safe, and
    what a radio that reaches anywhere at once leaves of any other bound.
    """

    lookahead: float

    def horizon(self, t0: float) -> float:
        return t0 + self.lookahead

    def releasable(
        self, times: NDArray[np.float64], places: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        # Only events inside the window are handed here (see horizon), so the one rule left is
        # the zero distance of a place to itself: at each place only the earliest events go.
        t = times.tolist()
        first: dict[int, float] = {}
        out = np.zeros(len(t), dtype=np.bool_)
        t0 = t[0] if t else 0.0
        end = t0 + self.lookahead
        for i, (ti, p) in enumerate(zip(t, places.tolist(), strict=True)):
            at = first.setdefault(p, ti)
            out[i] = ti == at and (ti < end or ti == t0)
        return out


#: Only events tied at the earliest time go together.
TIES_ONLY = UniformBound(0.0)


class _StraightLine:
    """Indexed like a distance matrix (``d[np.ix_(rows, cols)]``): straight-line travel times,
    computed for just the pairs asked for."""

    def __init__(self, xy: NDArray[np.float64], speed: float):
        # A hair short, so that float error can only make the clock more careful.
        scale = (1.0 - 1e-9) / speed
        self.x = xy[:, 0] * scale
        self.y = xy[:, 1] * scale

        span = max(float(np.ptp(self.x)), float(np.ptp(self.y))) if len(xy) else 0.0
        #: No two vertices are farther apart than this (the reach test's error margin uses it).
        self.diameter = 2.0 * span

    def __getitem__(self, ix: tuple[NDArray[np.int64], NDArray[np.int64]]) -> NDArray[np.float64]:
        rows, cols = ix
        return np.hypot(self.x[rows] - self.x[cols], self.y[rows] - self.y[cols])

    def _cheap(
        self,
        tb: NDArray[np.float64],
        rows: NDArray[np.int64],
        tc: NDArray[np.float64],
        cols: NDArray[np.int64],
    ) -> tuple[
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.bool_],
    ]:
        """The pairs' offsets, cheap reach ``tb + sqrt(dx^2 + dy^2)``, error margin per column
        and which rows are earlier: what :meth:`blocks` and :meth:`reach` both start from."""
        dx = self.x[rows][:, None] - self.x[cols][None, :]
        dy = self.y[rows][:, None] - self.y[cols][None, :]
        reach = tb[:, None] + np.sqrt(dx * dx + dy * dy)
        tol = 1e-9 * (1.0 + np.abs(tc) + self.diameter)
        earlier = tb[:, None] < tc[None, :]
        return dx, dy, reach, tol, earlier

    def blocks(
        self,
        tb: NDArray[np.float64],
        rows: NDArray[np.int64],
        tc: NDArray[np.float64],
        cols: NDArray[np.int64],
    ) -> NDArray[np.bool_]:
        """``(tb[:, None] < tc) & (tb[:, None] + self[np.ix_(rows, cols)] <= tc)``, exactly, with
        ``np.hypot`` (about 25 ns a pair here, most of a batch selection on big maps) only for
        the pairs whose answer the cheap ``sqrt(dx^2 + dy^2)`` leaves in doubt.

        The two distances differ by a few ulps, and so do the sums with ``tb``: a pair whose
        cheap reach is more than ``tol`` (far above those ulps) on either side of ``tc`` gets
        the same answer from both; the pairs within ``tol`` are tested with ``np.hypot``.
        """
        dx, dy, reach, tol, earlier = self._cheap(tb, rows, tc, cols)
        out = earlier & (reach < (tc - tol)[None, :])
        doubt = np.nonzero(earlier & ~out & (reach <= (tc + tol)[None, :]))
        if doubt[0].size:
            i, j = doubt
            exact = tb[i] + np.hypot(dx[i, j], dy[i, j]) <= tc[j]
            out[i[exact], j[exact]] = True
        return out

    def reach(
        self,
        tb: NDArray[np.float64],
        rows: NDArray[np.int64],
        tc: NDArray[np.float64],
        cols: NDArray[np.int64],
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Per column: blocked by some row (exactly as :meth:`blocks`), and reached by some
        row to within the error margin (a superset: what may be blocked with float error)."""
        dx, dy, reach, tol, earlier = self._cheap(tb, rows, tc, cols)
        near = earlier & (reach <= (tc + tol)[None, :])
        sure = near & (reach < (tc - tol)[None, :])
        hit: NDArray[np.bool_] = np.asarray(sure.any(axis=0))
        doubt = np.nonzero(near & ~sure & ~hit[None, :])
        if doubt[0].size:
            i, j = doubt
            exact = tb[i] + np.hypot(dx[i, j], dy[i, j]) <= tc[j]
            hit[j[exact]] = True
        return hit, np.asarray(near.any(axis=0))


class StraightLineBound:
    """Influence travels from vertex ``u`` to ``v`` in no less than their straight-line
    distance over the speed: a lower bound of every path between them (boundary edges and
    bitangents are straight segments), so as safe as the exact matrix, a little less tight, and
    it needs no ``n^2`` memory or all-pairs Dijkstra (62 s for the 4,096 vertices of a 32 x 32
    lattice on this machine). The bound of maps over :data:`MAX_VERTICES` vertices."""

    def __init__(self, xy: NDArray[np.float64], speed: float):
        self._dist = _StraightLine(np.asarray(xy, dtype=np.float64), speed)

    def horizon(self, t0: float) -> float:
        return float("inf")

    def releasable(
        self, times: NDArray[np.float64], places: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        return releasable_metric(times, places, self._dist)


#: The first chunk of :func:`releasable_metric` (then four times bigger each round); 16 was the
#: fastest of 2-64 on the batches of the 1,000-robot lattice run.
METRIC_CHUNK = 16


def releasable_metric(
    times: NDArray[np.float64], vertices: NDArray[np.int64], dist: _StraightLine
) -> NDArray[np.bool_]:
    """:func:`releasable` for a bound that is a metric (the straight line): the same answer,
    with far fewer pairs tested.

    A metric obeys the triangle inequality, so blocking is transitive: if ``h`` blocks ``i``
    (``t_h + d(h, i) <= t_i``) and ``i`` blocks ``j``, then ``t_h + d(h, j) <= t_j`` and ``h``
    blocks ``j``. Following blockers back in time ends at an event nothing blocks -- one that is
    released -- so an event is blocked exactly when a *released* event blocks it, and only the
    few released events (a batch's) need testing against the rest, not every earlier one.

    Events are decided in time order, in chunks (:data:`METRIC_CHUNK`, then four times bigger):
    a chunk's members are tested against each other (every pair, exactly), the free ones among
    them are released, and those are tested against every later event still open.

    Float rounding may break the triangle inequality by a few ulps. So an event that a released
    event misses by less than the error margin of :meth:`_StraightLine.blocks` (far above those
    ulps, times the length of any chain) is in doubt, and if nothing released blocks it, it is
    tested against every earlier event, exactly as :func:`releasable` would. A property test
    compares the two, with times on the reach boundaries and one ulp either side.
    """
    k = times.shape[0]
    if k <= 1:
        return np.ones(k, dtype=np.bool_)
    t, v = times, vertices
    open_ = np.arange(k)  # not known to be blocked, in time order; [:pos] are released
    doubt = np.zeros(k, dtype=np.bool_)
    pos, size = 0, METRIC_CHUNK
    while pos < open_.shape[0]:
        chunk = open_[pos : pos + size]
        tc, vc = t[chunk], v[chunk]
        free = chunk
        if chunk.shape[0] > 1 and tc[0] < tc[-1]:  # all tied: none can block another
            free = chunk[~dist.blocks(tc, vc, tc, vc).any(axis=0)]
        rest = open_[pos + size :]
        if rest.shape[0]:
            hit, near = dist.reach(t[free], v[free], t[rest], v[rest])
            doubt[rest[near & ~hit]] = True
            rest = rest[~hit]
        open_ = np.concatenate((open_[:pos], free, rest))
        pos += free.shape[0]
        size *= 4
    out = np.zeros(k, dtype=np.bool_)
    out[open_] = True
    unsure = open_[doubt[open_]]
    if unsure.shape[0]:
        out[unsure[dist.blocks(t, v, t[unsure], v[unsure]).any(axis=0)]] = False
    return out


def reach_bound(
    points: NDArray[np.float64], reach: float, speed: float
) -> PairwiseBound | UniformBound:
    """The bound of influence that jumps up to ``reach`` at once (messages relayed from robot
    to robot in one instant) and otherwise travels at most at ``speed`` (robots moving): from
    place ``u`` to place ``v`` it needs at least ``max(0, |p_u - p_v| - reach) / speed``.

    ``points[u]`` is where place ``u`` lies. ``TIES_ONLY`` on maps too big for a matrix.
    """
    n = int(points.shape[0])
    if n > MAX_VERTICES or n == 0 or not math.isfinite(reach):
        return TIES_ONLY
    from scipy.spatial.distance import cdist

    gap = np.maximum(cdist(points, points) - reach, 0.0) / speed
    # Round down a hair, as travel_times does: float error may only make the clock more careful.
    return PairwiseBound(np.nextafter(gap.astype(np.float32), np.float32(0.0)))


def point_bound(env: Environment, speed: float) -> PairwiseBound | StraightLineBound | UniformBound:
    """The bound of robots that move only along boundary edges and bitangents at ``speed``: the
    shortest travel times between vertices, or the straight-line ones on maps too big for a
    matrix."""
    dist = travel_times(env, speed)
    if dist is not None:
        return PairwiseBound(dist)
    if env.n_vertices == 0:
        return UniformBound(0.0)
    xy = np.array([env.position(v) for v in range(env.n_vertices)], dtype=np.float64)
    return StraightLineBound(xy, speed)
