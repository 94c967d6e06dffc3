"""What a disc robot senses when it chooses its velocity (Sec 6.3), in its own frame.

Frame: every position is relative to the robot's own centre and every vector is expressed in one
set of axes fixed to the robot (its body frame). No world coordinate appears anywhere. The
avoidance rules are equivariant under rotations and reflections of those axes, so which
orientation the axes have does not matter, as long as all vectors of one `Situation` share it.

Units: map units for lengths, virtual seconds for times, map units per virtual second for
velocities.

The oracle's sensing message is built from these types; `Situation.__post_init__` checks what a
hostile or corrupted message could break (non-finite numbers, negative radii, a non-positive
control step) and raises `SensingError`, which the receiving agent logs and survives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec = tuple[float, float]
"""A 2-vector in the robot's own axes."""


class SensingError(ValueError):
    """A sensing message that no real sensor could produce (NaN, negative radius, ...)."""


def _check_vec(name: str, v: Vec) -> None:
    if len(v) != 2 or not (math.isfinite(v[0]) and math.isfinite(v[1])):
        raise SensingError(f"{name} must be two finite numbers, got {v!r}")


def _check_nonneg(name: str, x: float) -> None:
    if not (math.isfinite(x) and x >= 0.0):
        raise SensingError(f"{name} must be a finite number >= 0, got {x!r}")


@dataclass(frozen=True, slots=True)
class Neighbour:
    """Another robot within sensing range and line of sight.

    `position`: its centre relative to mine (map units, my axes).
    `velocity`: its velocity over the ground, expressed in my axes (map units/s). This is *not*
    relative to my own velocity: a robot that sees a relative velocity adds its own.
    `radius`: its radius (map units).
    `following_boundary`: it is moving in contact with an obstacle (or standing in contact); such a
    robot keeps its speed and contact and never gives way (Sec 6.3 items 2 and 4), so I treat it
    with a non-reciprocal velocity obstacle and take the whole avoidance on myself.
    `ident`: its robot id; only used to order neighbours deterministically.
    """

    position: Vec
    velocity: Vec
    radius: float
    following_boundary: bool = False
    ident: int = -1

    def __post_init__(self) -> None:
        _check_vec("neighbour position", self.position)
        _check_vec("neighbour velocity", self.velocity)
        _check_nonneg("neighbour radius", self.radius)


@dataclass(frozen=True, slots=True)
class ReflexVertex:
    """A visible reflex vertex of the free space near me (a convex corner of an obstacle).

    `position`: the vertex of the real (not grown) obstacle, relative to my centre, in my axes.
    `obstacle`: a label that is equal for the vertices of the same obstacle within one message (a
    sensor tells which boundary a corner belongs to; the label need not be stable across steps).
    The circles of radius R at the vertices of one obstacle form one static velocity cone
    bounded by the tangents to the extremal circles (Fig 18).
    """

    position: Vec
    obstacle: int = 0

    def __post_init__(self) -> None:
        _check_vec("reflex vertex position", self.position)


@dataclass(frozen=True, slots=True)
class Situation:
    """Everything one control step's velocity decision depends on, in the robot's own frame.

    `ident`: my robot id. `radius`: my radius R. `max_speed`: the largest speed I may command.
    `velocity`: my current velocity. `preferred_velocity`: the velocity I would take alone, towards
    my goal along the bitangent (its norm is normally `max_speed`; a longer one is clipped).
    `neighbours`: robots within sensing range and line of sight. `reflex_vertices`: nearby visible
    reflex vertices (Fig 18). `destination`: the destination vertex of my bitangent (a vertex of the
    real obstacle) relative to me, which I must keep in sight (Sec 6.3 item 1); None when there is
    none to keep. `control_step`: the time until the next decision (virtual seconds).
    """

    ident: int
    radius: float
    max_speed: float
    velocity: Vec
    preferred_velocity: Vec
    neighbours: tuple[Neighbour, ...] = ()
    reflex_vertices: tuple[ReflexVertex, ...] = ()
    destination: Vec | None = None
    control_step: float = 0.1

    def __post_init__(self) -> None:
        _check_nonneg("radius", self.radius)
        _check_nonneg("max_speed", self.max_speed)
        _check_vec("velocity", self.velocity)
        _check_vec("preferred_velocity", self.preferred_velocity)
        if self.destination is not None:
            _check_vec("destination", self.destination)
        if not (math.isfinite(self.control_step) and self.control_step > 0.0):
            raise SensingError(f"control_step must be finite and > 0, got {self.control_step!r}")
        for n in self.neighbours:
            if not isinstance(n, Neighbour):
                raise SensingError(f"neighbours must be Neighbour, got {type(n).__name__}")
        for r in self.reflex_vertices:
            if not isinstance(r, ReflexVertex):
                raise SensingError(f"reflex_vertices must be ReflexVertex, got {type(r).__name__}")
