"""One control step's velocity for a robot travelling a bitangent (Sec 6.3).

`choose_velocity(situation)` is the whole contract; `decide` also returns the cones and whether the
answer is feasible, for tests and pictures. Only robots moving without contact call it (Sec 6.3
item 1: the velocity obstacles are only active on bitangents); a robot following a boundary keeps
its speed and contact (item 4) and is seen by the others as a `Neighbour` with
`following_boundary=True`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cones import ConeKind, Cones, FloatArray, Row, from_rows, robot_cone
from .params import DEFAULT_PARAMS, AvoidanceParams
from .reflex import reflex_cones, sight_half_planes
from .sensing import Situation, Vec
from .solver import Solver


@dataclass(frozen=True, slots=True)
class Decision:
    """The chosen velocity (my axes, map units/s) and how it was reached."""

    velocity: Vec
    feasible: bool  # outside every cone (else the fallback of solver.py)
    cones: Cones  # in priority order: reflex circles, robots by distance, sight half-planes
    detoured: bool = False  # the stall rule turned the preferred velocity clockwise


def _clip(v: Vec, max_speed: float) -> Vec:
    n = math.hypot(v[0], v[1])
    if n <= max_speed or n == 0.0:
        return (float(v[0]), float(v[1]))
    k = max_speed / n
    return (v[0] * k, v[1] * k)


def _robot_rows(s: Situation, p: AvoidanceParams) -> list[Row]:
    near = []
    for n in s.neighbours:
        x, y = n.position
        d = math.hypot(x, y)
        gap = d - n.radius - s.radius * (1.0 + p.safety_margin)
        if gap <= (s.max_speed + math.hypot(*n.velocity)) * p.horizon:
            near.append((d, n.ident, n))
    # Nearest first, then by id: the order does not depend on how the oracle listed them.
    near.sort(key=lambda e: (e[0], e[1]))
    rows: list[Row] = []
    for _, _, n in near:
        resp = 1.0 if n.following_boundary else p.responsibility
        kind = ConeKind.FOLLOWER if n.following_boundary else ConeKind.ROBOT
        cone = robot_cone(
            s.radius, s.velocity, s.preferred_velocity, n.position, n.velocity, n.radius, resp, p
        )
        if cone is not None:
            rows.append((*cone, kind))
    return rows


def _rows(s: Situation, p: AvoidanceParams) -> list[Row]:
    rows: list[Row] = []
    if s.reflex_vertices:
        centres = [r.position for r in s.reflex_vertices]
        labels = [r.obstacle for r in s.reflex_vertices]
        rows += reflex_cones(
            centres, labels, s.radius * (1.0 + p.static_margin), s.max_speed * p.static_horizon
        )
    rows += _robot_rows(s, p)
    if p.sight and s.destination is not None and s.reflex_vertices:
        rows += sight_half_planes(s.destination, centres, labels, s.control_step, s.max_speed)
    return rows


def build_cones(s: Situation, p: AvoidanceParams = DEFAULT_PARAMS) -> Cones:
    """Every velocity obstacle of this situation, in priority order."""
    return from_rows(_rows(s, p))


def _first(pref: Vec, max_speed: float) -> Vec:
    """The preferred velocity clipped to the speed disc, computed exactly as `solver.solve` does."""
    px, py = pref
    p2 = px * px + py * py
    if p2 < max_speed * max_speed or p2 == 0.0:
        return (float(px), float(py))
    n = math.sqrt(p2)
    return (max_speed * px / n, max_speed * py / n)


def _free(rows: list[Row], v: Vec) -> bool:
    """v lies in no cone (the test of `Cones.contains`, in plain floats for a handful of rows)."""
    vx, vy = v
    for ax, ay, s1x, s1y, s2x, s2y, _ in rows:
        qx, qy = vx - ax, vy - ay
        if s1x * qy - s1y * qx > 0.0 and s2x * qy - s2y * qx < 0.0:
            return False
    return True


def _rotate(v: FloatArray, angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def decide(s: Situation, p: AvoidanceParams = DEFAULT_PARAMS) -> Decision:
    """The velocity for the next control step, with the cones it avoided."""
    return _decide(s, p, from_rows(_rows(s, p)))


def _decide(s: Situation, p: AvoidanceParams, cones: Cones) -> Decision:
    pref = np.asarray(s.preferred_velocity, dtype=float)
    if not len(cones):
        return Decision(_clip(_first(s.preferred_velocity, s.max_speed), s.max_speed), True, cones)
    solver = Solver(cones, s.max_speed)
    v, feasible = solver.solve(pref)
    detoured = False
    pref_speed = min(float(np.hypot(*pref)), s.max_speed)
    speed = float(np.hypot(*v))
    if p.detour and pref_speed > 0.0 and speed < p.stall_fraction * pref_speed:
        # Stalled: turn the preferred velocity clockwise step by step until I can move. Everybody
        # turns right, so a symmetric jam becomes a roundabout, and a robot caught in the pocket
        # between two that will not move backs out round the right one instead of waiting.
        for k in range(1, p.detour_steps + 1):
            v2, feasible2 = solver.solve(_rotate(pref, -k * p.detour_angle))
            # Only a free velocity: a faster way into a cone is no way out of a jam.
            if feasible2 and float(np.hypot(*v2)) > speed:
                v, feasible, detoured, speed = v2, True, True, float(np.hypot(*v2))
            if speed >= p.stall_fraction * pref_speed:
                break
    vx, vy = _clip((float(v[0]), float(v[1])), s.max_speed)  # circle points carry rounding
    return Decision((vx, vy), feasible, cones, detoured)


def choose_velocity(s: Situation, p: AvoidanceParams = DEFAULT_PARAMS) -> Vec:
    """The velocity (my axes, map units/s, norm <= s.max_speed) for the next control step.

    Equal to `decide(s, p).velocity`. When the clipped preferred velocity is free (nobody near, or
    nobody in the way) it is the answer, found in plain floats without building the candidates.
    """
    first = _first(s.preferred_velocity, s.max_speed)
    if not s.neighbours and not s.reflex_vertices:
        return _clip(first, s.max_speed)
    rows = _rows(s, p)
    if _free(rows, first):
        return _clip(first, s.max_speed)
    return _decide(s, p, from_rows(rows)).velocity
