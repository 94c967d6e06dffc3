"""Velocity obstacles as cones: an apex and two unit sides, in the robot's velocity space.

A velocity v lies inside cone i when det(side1_i, v - apex_i) > 0 and det(side2_i, v - apex_i)
< 0: left of the right-hand side `side1` and right of the left-hand side `side2`. The cones are
open, so a velocity on a side is outside (a robot moving along a tangent grazes, it does not
collide). A half-plane is the cone with side2 = -side1. This is the HRVO library's form, which
keeps the candidate construction of `solver.py` identical to navground's.
"""

from __future__ import annotations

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


def concat(parts: list[Cones]) -> Cones:
    """The cones of several groups, in the given order."""
    parts = [p for p in parts if len(p)]
    if not parts:
        return EMPTY
    if len(parts) == 1:
        return parts[0]
    return Cones(
        np.concatenate([p.apex for p in parts]),
        np.concatenate([p.side1 for p in parts]),
        np.concatenate([p.side2 for p in parts]),
        np.concatenate([p.kind for p in parts]),
    )


EMPTY = Cones(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=np.int8))


def _unit(angle: FloatArray) -> FloatArray:
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def _det(a: FloatArray, b: FloatArray) -> FloatArray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def robot_cones(
    radius: float,
    velocity: FloatArray,
    preferred: FloatArray,
    positions: FloatArray,
    velocities: FloatArray,
    radii: FloatArray,
    responsibility: FloatArray,
    params: AvoidanceParams,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Hybrid reciprocal cones against robots (apex, side1, side2), one per row of `positions`.

    With responsibility r for a neighbour B (my share of the avoidance), the reciprocal cone has
    its apex at v_B + (1 - r)(v_A - v_B): r = 0.5 is the RVO, r = 1 the plain VO (non-reciprocal).
    The hybrid cone keeps the reciprocal side on the side I prefer to pass (where my preferred
    velocity relative to B's velocity lies; an exact tie counts as passing on the right) and the
    plain VO's side on the other, so that crossing over to the other side is not encouraged.
    """
    margin = radii + radius + params.safety_margin
    dist = np.hypot(positions[:, 0], positions[:, 1])
    # navground's push-away: a neighbour closer than contact_epsilon is treated as exactly that far,
    # which keeps the opening angle below pi/2. Two coincident centres get my +x axis (they never
    # occur: the oracle enforces non-penetration).
    close = dist - margin < params.contact_epsilon
    if close.any():
        safe = np.where(dist > 0.0, dist, 1.0)
        direction = np.where(dist[:, None] > 0.0, positions / safe[:, None], [1.0, 0.0])
        positions = np.where(
            close[:, None], direction * (margin + params.contact_epsilon)[:, None], positions
        )
        dist = np.where(close, margin + params.contact_epsilon, dist)
    angle = np.arctan2(positions[:, 1], positions[:, 0])
    opening = np.arcsin(margin / dist)
    side1 = _unit(angle - opening)
    side2 = _unit(angle + opening)
    sin2 = 2.0 * np.sin(opening) * np.cos(opening)
    w = (1.0 - responsibility)[:, None] * (velocity[None, :] - velocities)
    left = _det(positions, preferred[None, :] - velocities) > 0.0
    s_left = _det(w, side2) / sin2
    s_right = _det(w, side1) / sin2
    if params.apex_rule is ApexRule.SNAPE_2011:
        s_right = -s_right
    apex = velocities + np.where(left[:, None], s_left[:, None] * side1, s_right[:, None] * side2)
    return apex, side1, side2
