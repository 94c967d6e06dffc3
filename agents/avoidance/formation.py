"""Where gathered robots stand so that the arrival vertex stays free (Sec 6.3 item 3).

The rule (docs/algorithms.md, Sec 6.3): robots that gather at vertex G move on counter-clockwise
along the boundary to the next vertex V and line up on the outward bisector of V's exterior angle.
Slot 0 is 3R + gap from V, so a robot following the boundary round V (its centre at R from V)
still passes with `gap` to spare, and G, where the others arrive, is left empty; slot k is
2R + gap further out. At a convex corner every point of the bisector's outward ray is nearer V
than any other point of the two edges, so the distance to V is the clearance from the obstacle.

Pure geometry in the robot's own frame: V and the two edge directions relative to me; the answer is
relative to me too.
"""

from __future__ import annotations

import math

from .sensing import Vec


class FormationError(ValueError):
    """The local geometry admits no line (degenerate edges, or not a convex corner)."""


def _unit(v: Vec, what: str) -> Vec:
    n = math.hypot(v[0], v[1])
    if not (math.isfinite(n) and n > 0.0):
        raise FormationError(f"{what} must be a non-zero finite vector, got {v!r}")
    return (v[0] / n, v[1] / n)


def outward_bisector(incoming: Vec, outgoing: Vec) -> Vec:
    """The outward bisector at a convex corner of a counter-clockwise boundary.

    `incoming`: direction of the edge arriving at the corner, `outgoing`: of the edge leaving it,
    both in boundary (ccw) order. The outward normal of a ccw edge is its right-hand normal.
    """
    a = _unit(incoming, "incoming edge")
    b = _unit(outgoing, "outgoing edge")
    if a[0] * b[1] - a[1] * b[0] < 0.0:
        raise FormationError("the corner is not convex (the boundary turns clockwise there)")
    n = (a[1] + b[1], -a[0] - b[0])
    return _unit(n, "bisector (the edges fold back on each other)")


def line_formation_length(count: int, radius: float, gap: float) -> float:
    """Distance from V to the far edge of the last robot of a line of `count`."""
    if count <= 0:
        return 0.0
    return 3.0 * radius + gap + (count - 1) * (2.0 * radius + gap) + radius


def line_formation_targets(
    vertex: Vec, incoming: Vec, outgoing: Vec, count: int, radius: float, gap: float
) -> tuple[Vec, ...]:
    """The centres of slots 0..count-1 of the line at corner V, relative to me.

    Slot 0 is nearest V. Recommended assignment: the k-th robot to reach V takes slot count-1-k
    (farthest first, so nobody has to pass a robot already standing in the line); when the arrival
    order is not known, rank by id and let the velocity obstacles steer the later ones round.
    Whether the line fits is the caller's check: `line_formation_length` against the free length
    sensed along the bisector; if it does not fit, use the next corner ccw.
    """
    if count < 0:
        raise FormationError(f"count must be >= 0, got {count}")
    if not (math.isfinite(radius) and radius >= 0.0 and math.isfinite(gap) and gap >= 0.0):
        raise FormationError(f"radius and gap must be finite and >= 0, got {radius}, {gap}")
    if not (math.isfinite(vertex[0]) and math.isfinite(vertex[1])):
        raise FormationError(f"vertex must be finite, got {vertex!r}")
    n = outward_bisector(incoming, outgoing)
    first = 3.0 * radius + gap
    pitch = 2.0 * radius + gap
    return tuple(
        (vertex[0] + n[0] * (first + k * pitch), vertex[1] + n[1] * (first + k * pitch))
        for k in range(count)
    )
