"""The two curves a disc robot's centre follows: straight segments and circular arcs.

A :data:`Path` is a tuple of them, each starting where the previous one ends. Coordinates are map
units in the world frame, angles radians counter-clockwise from the +x axis. These are what a
continuous motion model integrates: boundary steps and bitangent travels are paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Segment:
    """The straight move from ``start`` to ``end``."""

    start: Point
    end: Point

    @property
    def length(self) -> float:
        # numpy's hypot, as the point-robot environment uses: math.hypot rounds differently in
        # the last bit for about 0.6% of inputs, and R = 0 must give today's lengths exactly.
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))

    def point_at(self, s: float) -> Point:
        """The point at arc length ``s`` from the start (clamped to the segment)."""
        length = self.length
        f = 0.0 if length == 0.0 else min(max(s / length, 0.0), 1.0)
        return (
            self.start[0] + f * (self.end[0] - self.start[0]),
            self.start[1] + f * (self.end[1] - self.start[1]),
        )

    def reversed(self) -> Segment:
        return Segment(self.end, self.start)


@dataclass(frozen=True, slots=True)
class Arc:
    """A roll around ``centre`` at distance ``radius``: from angle ``start_angle`` through the
    signed angle ``sweep`` (positive counter-clockwise). ``start`` and ``end`` are stored so that
    consecutive curves meet bit for bit, whatever the rounding of sines and cosines."""

    centre: Point
    radius: float
    start_angle: float
    sweep: float
    start: Point
    end: Point

    @property
    def length(self) -> float:
        return self.radius * abs(self.sweep)

    def point_at(self, s: float) -> Point:
        """The point at arc length ``s`` from the start (clamped to the arc)."""
        if self.length == 0.0:
            return self.start
        f = min(max(s / self.length, 0.0), 1.0)
        if f == 1.0:
            return self.end
        a = self.start_angle + f * self.sweep
        return (
            self.centre[0] + self.radius * math.cos(a),
            self.centre[1] + self.radius * math.sin(a),
        )

    def reversed(self) -> Arc:
        return Arc(
            self.centre,
            self.radius,
            self.start_angle + self.sweep,
            -self.sweep,
            self.end,
            self.start,
        )


Curve = Segment | Arc
Path = tuple[Curve, ...]


def path_length(path: Path) -> float:
    """Total length of a path (exactly rounded sum of its curves' lengths)."""
    return math.fsum(c.length for c in path)


def arc_between(centre: Point, radius: float, a0: float, a1: float) -> Arc:
    """The arc from angle ``a0`` to angle ``a1`` (signed sweep ``a1 - a0``), its end points
    computed from the angles."""
    return Arc(
        centre,
        radius,
        a0,
        a1 - a0,
        (centre[0] + radius * math.cos(a0), centre[1] + radius * math.sin(a0)),
        (centre[0] + radius * math.cos(a1), centre[1] + radius * math.sin(a1)),
    )


def sample(path: Path, step: float) -> list[Point]:
    """Points along a path at most ``step`` apart, both ends included (for drawing and tests)."""
    pts: list[Point] = []
    for c in path:
        n = max(1, math.ceil(c.length / step))
        pts.extend(c.point_at(c.length * i / n) for i in range(n))
    if path:
        pts.append(path[-1].end)
    return pts
