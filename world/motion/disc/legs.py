"""A disc move as a list of legs: curves followed in contact, and segments crossed in free space.

A boundary step is all contact: the robot follows the grown boundary at its speed (Sec 6.3 item
4). A bitangent travel rolls in contact to its tangent point, crosses free space along the
segment, and rolls in contact to the station; the free part is where the velocity obstacles
act (item 1: "only activated in robots moving without contact"). Walks to and from a standing
slot are free segments too.

On a free leg a robot that was pushed off its segment steers back by pure pursuit: its preferred
velocity points at the segment's point :data:`PURSUIT` ahead of its own projection (or at the
end of the segment when that is nearer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from circumnav.world.geometry.cspace.curves import Arc, Path, Segment

Point = tuple[float, float]

#: Pure-pursuit look-ahead along a free segment, in robot radii (at least ``PURSUIT_MIN``).
PURSUIT_RADII = 4.0
PURSUIT_MIN = 0.5
#: A free leg ends when the centre is this close to its end (map units).
END_TOLERANCE = 1e-9


@dataclass(frozen=True, slots=True)
class Leg:
    """One curve of a move. ``free``: crossed in free space (steered); else followed in contact."""

    curve: Segment | Arc
    free: bool


def path_legs(path: Path, *, bitangent: bool) -> list[Leg]:
    """The legs of a boundary step (all contact) or of a bitangent travel (its segments free)."""
    legs: list[Leg] = []
    for c in path:
        if c.length <= 0.0:
            continue
        legs.append(Leg(c, bitangent and isinstance(c, Segment)))
    return legs


def walk_legs(start: Point, points: list[Point]) -> list[Leg]:
    """Free segments from ``start`` through ``points``."""
    legs: list[Leg] = []
    here = start
    for p in points:
        if math.hypot(p[0] - here[0], p[1] - here[1]) > END_TOLERANCE:
            legs.append(Leg(Segment(here, p), True))
            here = p
    return legs


def project(seg: Segment, p: Point) -> tuple[float, float]:
    """(arc length of ``p``'s foot on ``seg``'s line, clamped; signed lateral offset)."""
    ax, ay = seg.start
    dx, dy = seg.end[0] - ax, seg.end[1] - ay
    length = math.hypot(dx, dy)
    if length == 0.0:
        return 0.0, math.hypot(p[0] - ax, p[1] - ay)
    ux, uy = dx / length, dy / length
    rx, ry = p[0] - ax, p[1] - ay
    s = rx * ux + ry * uy
    return min(max(s, 0.0), length), ux * ry - uy * rx


def pursuit_point(seg: Segment, p: Point, radius: float) -> Point:
    """Where a robot at ``p`` aims to rejoin and follow ``seg``."""
    s, _ = project(seg, p)
    ahead = max(PURSUIT_RADII * radius, PURSUIT_MIN)
    return seg.point_at(min(seg.length, s + ahead))


def advance(legs: list[Leg], leg: int, s: float, distance: float) -> tuple[int, float, Point]:
    """Move ``distance`` along the legs from (``leg``, ``s``); stops at the last leg's end.

    Returns the new (leg, s, point). A leg that is finished hands over to the next one.
    """
    while True:
        c = legs[leg].curve
        room = c.length - s
        if distance < room:
            s += distance
            return leg, s, c.point_at(s)
        distance -= room
        if leg == len(legs) - 1:
            return leg, c.length, c.end
        leg += 1
        s = 0.0


def capture_arc(arc: Arc, p: Point, tolerance: float) -> float | None:
    """If ``p`` touches ``arc``'s circle (within ``tolerance`` outside it) at an angle the arc
    sweeps, the arc length there; else ``None``. A robot pushed into the circle of the roll
    that follows its free leg joins the roll there instead of sliding along it."""
    dx, dy = p[0] - arc.centre[0], p[1] - arc.centre[1]
    dist = math.hypot(dx, dy)
    if dist > arc.radius + tolerance or arc.sweep == 0.0:
        return None
    a = math.atan2(dy, dx)
    rel = (a - arc.start_angle) * (1.0 if arc.sweep > 0 else -1.0)
    rel = math.remainder(rel, 2.0 * math.pi)
    if rel < 0.0:
        rel += 2.0 * math.pi
    if rel > abs(arc.sweep):
        return None
    return rel * arc.radius


#: Arcs are retraced as polygons of at most this many radians a side.
RETRACE_STEP = math.radians(5.0)


def traversed(legs: list[Leg], leg: int, s: float, here: Point) -> list[Point]:
    """The points a body went through from its legs' start to ``here`` (at ``s`` along leg
    ``leg``): the way to retrace when a move is given up mid-way, so that the walk back never
    cuts a corner of the grown obstacles. An arc is retraced as the polygon circumscribed about
    it (its sides touch the circle), so the walk keeps at least R from the corner."""
    out: list[Point] = []
    for i, lg in enumerate(legs[: leg + 1]):
        c = lg.curve
        upto = c.length if i < leg else min(max(s, 0.0), c.length)
        out.append(c.start)
        if isinstance(c, Arc) and c.radius > 0.0 and upto > 0.0:
            out.extend(_circumscribed(c, upto))
        if i < leg:
            out.append(c.end)
        elif upto > 0.0:
            out.append(c.point_at(upto))
    out.append(here)
    return out


def _circumscribed(arc: Arc, upto: float) -> list[Point]:
    """Corners of the polygon about the first ``upto`` of ``arc``: at angles (k + 1/2) d, at
    distance R / cos(d / 2), so that every side (and the first and last half-sides, which lie
    on the end tangents) touches the circle."""
    sweep = math.copysign(upto / arc.radius, arc.sweep)
    n = max(1, math.ceil(abs(sweep) / RETRACE_STEP))
    d = sweep / n
    far = arc.radius / math.cos(d / 2.0)
    cx, cy = arc.centre
    return [
        (
            cx + far * math.cos(arc.start_angle + (k + 0.5) * d),
            cy + far * math.sin(arc.start_angle + (k + 0.5) * d),
        )
        for k in range(n)
    ]
