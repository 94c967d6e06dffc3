"""The avoidance module's settings (one frozen record, passed explicitly, no globals)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class ApexRule(Enum):
    """Where the hybrid cone's apex goes when the robot prefers to pass on its right.

    `SNAPE_2011`: the intersection of the RVO's right side with the VO's left side, the mirror
    image of the left-hand construction (Snape et al. 2011, Fig 3). Mirror-symmetric; the default.
    `HRVO_LIBRARY`: the formula of the HRVO library (0.5 beta and 1.x) that navground 0.7.0 wraps:
    it divides by sin 2θ in both branches although the right-hand branch needs det(side2, side1)
    = -sin 2θ, so its right-hand apex is reflected through the VO apex along the VO's left side.
    Only for comparing with navground (docs/algorithms.md, Sec 6.3).
    """

    SNAPE_2011 = "snape-2011"
    HRVO_LIBRARY = "hrvo-library"


@dataclass(frozen=True, slots=True)
class AvoidanceParams:
    """How the robot chooses its velocity.

    `responsibility`: my share of avoiding a robot that also avoids me (0.5: reciprocal, HRVO).
    Robots following a boundary get 1.0 (non-reciprocal: I give way fully).
    `safety_margin`: added to the sum of the radii of two robots, as a fraction of my radius
    (navground's absolute `safety_margin` is this times R). It absorbs what the discrete control
    step and imperfect reciprocity cost among more than two robots: without it a 20-robot swap
    overlaps by 22% of R; over 104 crowd scenes 0.2 overlapped by up to 9% and 0.3 kept the
    discs at least 15% of R apart (tests/unit/avoidance/crowd_sweep.py; docs/algorithms.md).
    `contact_epsilon`: a neighbour closer than this gap is treated as if exactly this far
    (navground's push-away, 2e-3): the cone stays a cone at contact.
    `horizon`: seconds ahead that count for robots. A neighbour whose gap exceeds (my max speed +
    its speed) x horizon is ignored; this is what keeps a decision cheap when nobody is near.
    `math.inf` considers everything sensed.
    `static_horizon`: the same for obstacles (seconds at `max_speed`): an obstacle counts, whole,
    when one of its reflex circles is that near. Shorter, since a wall only needs avoiding when it
    is about to be reached, and a far one must not bend the path.
    `static_margin`: the reflex circles' radius is R (1 + static_margin) (Fig 18: R).
    `sight`: keep the destination vertex in sight (Sec 6.3 item 1).
    `detour`: when stalled (speed below `stall_fraction` of the preferred speed with something
    near), try the preferred velocity turned clockwise by `detour_angle`, then twice that, ... up
    to `detour_steps` times, until the robot can move: everybody turns right, so a jam becomes a
    roundabout instead of a deadlock.
    `apex_rule`: see `ApexRule`.
    """

    responsibility: float = 0.5
    safety_margin: float = 0.3
    contact_epsilon: float = 2e-3
    horizon: float = 4.0
    static_horizon: float = 1.0
    static_margin: float = 0.0
    sight: bool = True
    detour: bool = True
    stall_fraction: float = 0.1
    detour_angle: float = math.pi / 4
    detour_steps: int = 3
    apex_rule: ApexRule = ApexRule.SNAPE_2011

    def __post_init__(self) -> None:
        if not 0.0 < self.responsibility <= 1.0:
            raise ValueError(f"responsibility must be in (0, 1], got {self.responsibility}")
        for name in ("safety_margin", "contact_epsilon", "static_margin", "stall_fraction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if not (self.horizon > 0.0 and self.static_horizon > 0.0):
            raise ValueError(f"horizons must be > 0, got {self.horizon}, {self.static_horizon}")
        if self.detour_steps < 0 or not math.isfinite(self.detour_angle):
            raise ValueError(f"bad detour: {self.detour_steps} steps of {self.detour_angle}")


DEFAULT_PARAMS = AvoidanceParams()
