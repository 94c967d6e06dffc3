"""Stations: where a disc robot stands "at a vertex", and the boundary steps between them.

Robots walk every loop counter-clockwise (positive orientation), as point robots do: around a
C-obstacle with it on their left, along an enclosing loop (the shrunk outer boundary, a
courtyard) with the free space on their left. In walking order:

* an **arc** of a vertex (a convex obstacle corner, a reflex boundary corner) gives a station at
  the first point of each free piece of it: the disc arrives there along the incoming edge and
  first touches the vertex. Bitangents leave from anywhere on the piece; the robot rolls there
  (:mod:`.tangents`). An arc split in two by another obstacle gives two stations;
* a vertex without an arc (a reflex obstacle corner, a convex or straight boundary corner, and
  every vertex when R = 0) gives a **corner** station where the offset segments of its two edges
  meet, if they do on the free boundary: the disc touches both edges there;
* a vertex whose arc or corner is swallowed by another grown obstacle gives no station.

The **reference direction** of a station, from which its bitangents' angles are measured, is the
walking direction where the robot leaves the vertex: at the end of its arc piece, or along the
segment after its corner. With R = 0 that is the outgoing edge, as for point robots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from circumnav.world.geometry.cspace.curves import Arc, Curve, Path, Point, Segment
from circumnav.world.geometry.cspace.grown import ARC, GrownRings, IntArray, tangent_on
from circumnav.world.geometry.cspace.loops import Loops


@dataclass(frozen=True)
class Walk:
    """A loop in walking order: its pieces and whether each is walked forward (solid-left
    direction, true on C-obstacle loops) or backward (enclosing loops)."""

    loop: int
    pieces: IntArray
    forward: bool


@dataclass(frozen=True)
class Station:
    """A place where a disc stands at a vertex (see the module docstring).

    ``vertex`` is the layout vertex id it touches, ``obstacle`` that vertex's obstacle (or
    ``BOUNDARY``), ``index`` the position in its loop's walk of the piece that starts there (the
    arc piece itself for an arc station), ``point`` the disc centre, ``reference`` the walking
    direction leaving the vertex (not normalised), ``convex`` whether the free space has a
    convex corner there (Sec 5.1).
    """

    vertex: int
    obstacle: int
    loop: int
    index: int
    kind: str
    point: Point
    reference: tuple[float, float]
    convex: bool
    order: float = 0.0  # position along the vertex's arc in walking order (sorts split arcs)


def walks(loops: Loops) -> list[Walk]:
    """Every loop in walking order."""
    out = []
    for k, lp in enumerate(loops.loops):
        forward = bool(loops.area[k] > 0.0)
        out.append(Walk(k, lp if forward else lp[::-1].copy(), forward))
    return out


def entry_exit(loops: Loops, piece: int, forward: bool) -> tuple[Point, Point]:
    """Where the walk enters and leaves a piece."""
    a = (float(loops.start[piece, 0]), float(loops.start[piece, 1]))
    b = (float(loops.end[piece, 0]), float(loops.end[piece, 1]))
    return (a, b) if forward else (b, a)


def piece_curve(rings: GrownRings, loops: Loops, piece: int, forward: bool) -> Curve:
    """The curve of a piece in walking direction."""
    entry, leave = entry_exit(loops, piece, forward)
    prim = int(loops.prim[piece])
    if rings.kind[prim] != ARC:
        return Segment(entry, leave)
    t0 = float(rings.theta0[prim])
    sw = float(rings.sweep[prim])
    lo, hi = float(loops.lo[piece]), float(loops.hi[piece])
    a0, a1 = (t0 + lo * sw, t0 + hi * sw) if forward else (t0 + hi * sw, t0 + lo * sw)
    c = (float(rings.centre[prim, 0]), float(rings.centre[prim, 1]))
    return Arc(c, rings.contact, a0, a1 - a0, entry, leave)


def _direction(
    rings: GrownRings, loops: Loops, piece: int, forward: bool, at_end: bool
) -> tuple[float, float]:
    """Walking direction at the entry (``at_end`` False) or exit of a piece."""
    prim = int(loops.prim[piece])
    if rings.kind[prim] != ARC:
        entry, leave = entry_exit(loops, piece, forward)
        return (leave[0] - entry[0], leave[1] - entry[1])
    lam = loops.hi[piece] if forward == at_end else loops.lo[piece]
    t = tangent_on(rings, np.array([prim]), np.array([lam]))[0]
    sign = 1.0 if forward else -1.0
    return (sign * float(t[0]), sign * float(t[1]))


def _corner_vertex(rings: GrownRings, f1: int, f2: int) -> int:
    """The vertex two consecutive offset segments (edges ``f1`` then ``f2`` in walking order)
    share, or -1."""
    if rings.s_next[f1] == f2:
        return f2
    if rings.s_next[f2] == f1:
        return f1
    return -1


def _loop_stations(rings: GrownRings, loops: Loops, walk: Walk) -> list[Station]:
    out = []
    owner = rings.layout.owner
    pieces = walk.pieces
    for i, piece in enumerate(pieces):
        prim = int(loops.prim[piece])
        entry, _ = entry_exit(loops, int(piece), walk.forward)
        if rings.kind[prim] == ARC:
            v = int(rings.feature[prim])
            ref = _direction(rings, loops, int(piece), walk.forward, at_end=True)
            order = float(loops.lo[piece]) if walk.forward else -float(loops.hi[piece])
            out.append(Station(v, int(owner[v]), walk.loop, i, "arc", entry, ref, False, order))
            continue
        prev = int(pieces[i - 1])
        if rings.kind[int(loops.prim[prev])] == ARC:
            continue
        v = _corner_vertex(rings, int(rings.feature[loops.prim[prev]]), int(rings.feature[prim]))
        if v < 0 or (rings.contact > 0.0 and rings.turn[v] > 0):
            continue
        ref = _direction(rings, loops, int(piece), walk.forward, at_end=False)
        convex = bool(rings.turn[v] < 0)
        out.append(Station(v, int(owner[v]), walk.loop, i, "corner", entry, ref, convex))
    return out


def find_stations(rings: GrownRings, loops: Loops, all_walks: list[Walk]) -> list[Station]:
    """Every station on every loop, ordered by vertex id, then loop, then along the arc."""
    out: list[Station] = []
    for walk in all_walks:
        out.extend(_loop_stations(rings, loops, walk))
    out.sort(key=lambda s: (s.vertex, s.loop, s.order))
    return out


def step_pieces(walk: Walk, i: int, j: int) -> list[int]:
    """Walk positions from station position ``i`` up to (not including) ``j``, cyclically; the
    whole loop when ``i == j``."""
    n = len(walk.pieces)
    count = (j - i) % n or n
    return [(i + k) % n for k in range(count)]


def step_path(rings: GrownRings, loops: Loops, walk: Walk, i: int, j: int) -> Path:
    """The boundary step from the station at walk position ``i`` to the one at ``j``."""
    return tuple(
        piece_curve(rings, loops, int(walk.pieces[k]), walk.forward)
        for k in step_pieces(walk, i, j)
    )
