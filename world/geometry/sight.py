"""Clear lines of sight among the obstacles (Sec 5.1): the geometry of the line-of-sight radio.

**Definition.** The line of sight between two points ``a`` and ``b`` of the free space is
*clear* when the closed segment ``ab`` meets the open interior of no obstacle and never leaves
the outer boundary (its outside is solid). Touching the boundary of an obstacle does not block:

* grazing a vertex (the segment passes through it with the obstacle on one side) is clear;
* running along an edge is clear;
* a point on a vertex or an edge sees along it, and robots standing at one vertex see each other.

This is the closed-free-space visibility of the visibility polygons (:mod:`.visibility`, which
cover the area robots sense, Lemma 2), and the opposite convention to the bitangents' (where a
touch disqualifies a segment as a path, :mod:`.bitangents`). It makes the rendezvous a special
case: whoever stands at the sender's vertex always has a clear line to it.

**Exactness.** Every sign comes from the exact orientation predicates of :mod:`.predicates` on
the input floats. The segment meets an obstacle's interior exactly when (1) it properly crosses
one of its edges, (2) it passes through one of its vertices (or starts there) in a direction that
points strictly into the obstacle's angle at that vertex, or (3) an end point lies inside one of
its edges and the other end is strictly on the solid side. (Both ends strictly inside one obstacle
would be a fourth case; end points are robot positions in free space, so it is not tested.)

**Points known to lie on an edge.** A point robot walking along a boundary edge is on that edge,
but its interpolated float position is off the line by a rounding error, on either side. The
caller may say which edge such a point lies on (``on_a`` / ``on_b``); the tests against that edge
then use the exact fact (the point is on its line, strictly between its ends), and every other
test the float position. A point that equals an end of its edge is at that vertex and is taken
as it is.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.geometry.predicates import orient_points, strictly_between
from circumnav.world.geometry.segments import EdgeFilter

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: ``on_a`` / ``on_b`` value of a point on no particular edge.
NO_EDGE = -1


def _same(u: FloatArray, v: FloatArray) -> BoolArray:
    return np.asarray((u[:, 0] == v[:, 0]) & (u[:, 1] == v[:, 1]), dtype=np.bool_)


class LineOfSight:
    """Exact clear-line tests among the obstacles of one map (built once, queried often).

    Edge ``e`` of the layout goes from vertex ``e`` to ``nxt[e]``; :attr:`solid` ``[e]`` is +1
    when the solid side of the edge is its left (obstacles, counter-clockwise) and -1 when it is
    its right (the outer boundary, whose outside is solid).
    """

    def __init__(self, layout: VertexLayout):
        self.layout = layout
        self.edges = EdgeFilter(layout)
        self.solid: IntArray = np.where(layout.owner == BOUNDARY, -1, 1).astype(np.int64)
        # The turn at each vertex as seen with the solid on the left: +1 where the solid's angle
        # is below pi (a convex obstacle corner), -1 above (a reflex one), 0 straight.
        self._turn: IntArray = self.solid * layout.turn

    def clear(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """One segment: is the line of sight from ``a`` to ``b`` clear?"""
        pa = np.array([a], dtype=np.float64)
        pb = np.array([b], dtype=np.float64)
        return not bool(self.blocked(pa, pb)[0])

    def blocked(
        self,
        a: FloatArray,
        b: FloatArray,
        on_a: IntArray | None = None,
        on_b: IntArray | None = None,
    ) -> BoolArray:
        """For ``(n, 2)`` arrays of end points: which segments ``a[i] b[i]`` are blocked.

        ``on_a[i]`` (``on_b[i]``) is the edge ``a[i]`` (``b[i]``) lies on, or :data:`NO_EDGE`.
        """
        n = int(a.shape[0])
        out = np.zeros(n, dtype=np.bool_)
        if n == 0:
            return out
        on_a = self._supports(a, on_a)
        on_b = self._supports(b, on_b)
        for seg, edge in self.edges.candidates(a, b):
            hit = self._enters(a[seg], b[seg], edge, on_a[seg], on_b[seg])
            out[seg[hit]] = True
        return out

    def _supports(self, pts: FloatArray, on: IntArray | None) -> IntArray:
        """The given edges, less those the point is an end of (it is at that vertex then)."""
        if on is None:
            return np.full(pts.shape[0], NO_EDGE, dtype=np.int64)
        on = np.asarray(on, dtype=np.int64).copy()
        has = np.flatnonzero(on >= 0)
        if has.size:
            e = on[has]
            p, q = self.edges.p[e], self.edges.q[e]
            at_end = _same(pts[has], p) | _same(pts[has], q)
            on[has[at_end]] = NO_EDGE
        return on

    def _side(self, e: IntArray, c: FloatArray, on_c: IntArray) -> IntArray:
        """Exact side of ``c`` of edge ``e``: +1 solid, -1 free, 0 on its line (forced 0 where
        ``c`` is known to lie on ``e``)."""
        s = orient_points(self.edges.p[e], self.edges.q[e], c) * self.solid[e]
        return np.where(on_c == e, 0, s)

    def _enters(
        self, a: FloatArray, b: FloatArray, e: IntArray, on_a: IntArray, on_b: IntArray
    ) -> BoolArray:
        """For candidate pairs (segment ``a b``, edge ``e``): does the segment enter the solid
        through edge ``e`` or through its first vertex ``e``? Cases (1)-(3) of the module doc;
        each vertex is tested through the one edge that starts at it."""
        p, q = self.edges.p[e], self.edges.q[e]
        o_p = orient_points(a, b, p)
        o_q = orient_points(a, b, q)
        s_a = self._side(e, a, on_a)
        s_b = self._side(e, b, on_b)
        hit = (o_p * o_q < 0) & (s_a * s_b < 0)  # (1) a proper crossing
        # (3) an end inside the edge, the other end strictly on the solid side
        a_in = (s_a == 0) & ((on_a == e) | strictly_between(p, q, a))
        b_in = (s_b == 0) & ((on_b == e) | strictly_between(p, q, b))
        hit |= (a_in & (s_b > 0)) | (b_in & (s_a > 0))
        # (2) through (or from) vertex p, into the solid's angle there
        at_a, at_b = _same(p, a), _same(p, b)
        through = (o_p == 0) & (at_a | at_b | strictly_between(a, b, p))
        idx = np.flatnonzero(through & ~hit)
        if idx.size:
            hit[idx] = self._into_angle(e[idx], a[idx], s_a[idx], on_a[idx], ~at_a[idx]) | (
                self._into_angle(e[idx], b[idx], s_b[idx], on_b[idx], ~at_b[idx])
            )
        return hit

    def _into_angle(
        self, v: IntArray, c: FloatArray, s_out: IntArray, on_c: IntArray, use: BoolArray
    ) -> BoolArray:
        """Does the direction from vertex ``v`` toward ``c`` point strictly into the solid's
        angle at ``v``? ``s_out``: ``c``'s side of the edge leaving ``v``; only where ``use``."""
        prv = self.layout.prv[v]
        s_in = self._side(prv, c, on_c)
        convex = self._turn[v] >= 0
        inside = np.where(convex, (s_in > 0) & (s_out > 0), (s_in > 0) | (s_out > 0))
        return np.asarray(inside & use, dtype=np.bool_)
