"""Velocity obstacles as cones: an apex and two unit sides, in the robot's velocity space.

A velocity v lies inside cone i when det(side1_i, v - apex_i) > 0 and det(side2_i, v - apex_i)
< 0: left of the right-hand side `side1` and right of the left-hand side `side2`. The cones are
open, so a velocity on a side is outside (a robot moving along a tangent grazes, it does not
collide). A half-plane is the cone with side2 = -side1. This is the HRVO library's form, which
keeps the candidate construction of `solver.py` identical to navground's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from .params import ApexRule, AvoidanceParams

FloatArray = NDArray[np.float64]


class ConeKind(IntEnum):
    """What a cone stands for (kept beside the cones for tests and pictures)."""

    REFLEX = 0  # static: circles at the reflex vertices of one obstacle (Fig 18)
    ROBOT = 1  # a robot travelling a bitangent: hybrid reciprocal (HRVO)
    FOLLOWER = 2  # a robot following a boundary: non-reciprocal (plain VO)
    SIGHT = 3  # a half-plane that keeps the destination vertex in sight


@dataclass(frozen=True, slots=True)
class Cones:
    """n cones, in priority order (the fallback satisfies the first ones first)."""

    apex: FloatArray  # (n, 2)
    side1: FloatArray  # (n, 2) right-hand side, unit
    side2: FloatArray  # (n, 2) left-hand side, unit
    kind: NDArray[np.int8]  # (n,) ConeKind

    def __len__(self) -> int:
        return len(self.apex)

    def contains(self, v: FloatArray) -> NDArray[np.bool_]:
        """For points v (m, 2): (m, n) whether point k lies inside cone i (strictly)."""
        q = np.asarray(v, dtype=float)[:, None, :] - self.apex[None, :, :]
        d1 = self.side1[None, :, 0] * q[..., 1] - self.side1[None, :, 1] * q[..., 0]
        d2 = self.side2[None, :, 0] * q[..., 1] - self.side2[None, :, 1] * q[..., 0]
        return (d1 > 0.0) & (d2 < 0.0)


Row = tuple[float, float, float, float, float, float, int]
"""One cone as plain floats: apex x, y, side1 x, y, side2 x, y, kind (cheap to build in Python)."""


def from_rows(rows: list[Row]) -> Cones:
    """The cones of rows, in the given order."""
    if not rows:
        return EMPTY
    a = np.array(rows, dtype=float)
    return Cones(a[:, 0:2], a[:, 2:4], a[:, 4:6], a[:, 6].astype(np.int8))


EMPTY = Cones(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=np.int8))


def _det(a: FloatArray, b: FloatArray) -> FloatArray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def robot_cone(
    radius: float,
    velocity: tuple[float, float],
    preferred: tuple[float, float],
    position: tuple[float, float],
    their_velocity: tuple[float, float],
    their_radius: float,
    responsibility: float,
    params: AvoidanceParams,
) -> tuple[float, float, float, float, float, float] | None:
    """The hybrid reciprocal cone against one robot B: apex, side1, side2 (plain floats).

    None when there is nothing to avoid: two points (radii and margin all 0) never collide.

    With responsibility r for B (my share of the avoidance), the reciprocal cone has its apex at
    v_B + (1 - r)(v_A - v_B): r = 0.5 is the RVO, r = 1 the plain VO (non-reciprocal). The hybrid
    cone keeps the reciprocal side on the side I prefer to pass (where my preferred velocity
    relative to B's velocity lies; an exact tie counts as passing on the right) and the plain VO's
    side on the other, so that crossing over to the other side is not encouraged.
    """
    px, py = position
    bx, by = their_velocity
    margin = their_radius + radius * (1.0 + params.safety_margin)
    dist = math.hypot(px, py)
    # navground's push-away: a neighbour closer than contact_epsilon is treated as exactly that far,
    # which keeps the opening angle below pi/2. Coincident centres get my +x axis (they never occur:
    # the oracle enforces non-penetration).
    if dist - margin < params.contact_epsilon:
        if dist > 0.0:
            k = (margin + params.contact_epsilon) / dist
            px, py = px * k, py * k
        else:
            px, py = margin + params.contact_epsilon, 0.0
        dist = margin + params.contact_epsilon
    angle = math.atan2(py, px)
    opening = math.asin(margin / dist)
    s1x, s1y = math.cos(angle - opening), math.sin(angle - opening)
    s2x, s2y = math.cos(angle + opening), math.sin(angle + opening)
    sin2 = 2.0 * math.sin(opening) * math.cos(opening)
    if sin2 <= 0.0:
        return None
    share = 1.0 - responsibility
    wx, wy = share * (velocity[0] - bx), share * (velocity[1] - by)
    if px * (preferred[1] - by) - py * (preferred[0] - bx) > 0.0:
        t = (wx * s2y - wy * s2x) / sin2
        return bx + t * s1x, by + t * s1y, s1x, s1y, s2x, s2y
    t = (wx * s1y - wy * s1x) / sin2
    if params.apex_rule is ApexRule.SNAPE_2011:
        t = -t  # det(side2, side1) = -sin 2θ
    return bx + t * s2x, by + t * s2y, s1x, s1y, s2x, s2y
