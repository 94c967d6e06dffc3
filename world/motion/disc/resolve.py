"""Non-penetration: how far each body may really go in one control step.

Every body that moves proposes where it would be after the step (its commanded velocity, or its
progress along its path). The bodies are then taken one after another in a fixed order -- those
that never give way first (boundary followers, robots walking to a slot), then the steered ones,
each by id -- and each goes the largest of 1, 1/2, 1/4, 1/8 or 0 of its proposal for which its
straight sweep keeps a diameter from every other body (the ones already settled along their
settled sweep, the others where they stand) and, for free-space moves, R from every wall.
Standing still is always allowed, so the settled positions never overlap: a robot whose
velocity would make it enter another disc or a grown obstacle stops short, at the last safe
fraction (a bumper, not a collision).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from circumnav.world.motion.disc.walls import Walls

Point = tuple[float, float]

FRACTIONS = (1.0, 0.5, 0.25, 0.125, 0.0)
#: Distances are compared with this relative slack, so that bodies exactly in contact may stay.
SLACK = 1e-9


@dataclass
class Proposal:
    """One body's wish for the step: ``end(f)`` is where it is after fraction ``f``."""

    rid: int
    start: Point
    end: Callable[[float], Point]
    reach: float
    #: Check the walls (free-space moves); contact moves follow the grown boundary exactly.
    walls: bool
    #: The straight velocity (map units per step) of a free-space move, if it is one: a move
    #: the walls stop short slides along them instead (:func:`slide`).
    velocity: Point | None = None


def swept_apart(a0: Point, a1: Point, b0: Point, b1: Point, limit: float) -> bool:
    """Two centres moving straight ``a0 -> a1`` and ``b0 -> b1`` over the same interval stay
    at least ``limit`` apart (or, if closer at the start, never get closer than that)."""
    rx, ry = a0[0] - b0[0], a0[1] - b0[1]
    dx = (a1[0] - a0[0]) - (b1[0] - b0[0])
    dy = (a1[1] - a0[1]) - (b1[1] - b0[1])
    dd = dx * dx + dy * dy
    s = 0.0 if dd == 0.0 else min(1.0, max(0.0, -(rx * dx + ry * dy) / dd))
    closest = math.hypot(rx + s * dx, ry + s * dy)
    start = math.hypot(rx, ry)
    return closest >= min(limit, start) * (1.0 - SLACK)


def resolve(
    proposals: list[Proposal],
    standing: dict[int, Point],
    radius: float,
    walls: Walls,
) -> dict[int, tuple[float, Point]]:
    """Settle every proposal in order; return ``rid -> (fraction, end point)``.

    ``standing``: where every other body is (bodies that do not move this step).
    """
    limit = 2.0 * radius
    where: dict[int, tuple[Point, Point]] = {rid: (p, p) for rid, p in standing.items()}
    for pr in proposals:
        where[pr.rid] = (pr.start, pr.start)
    out: dict[int, tuple[float, Point]] = {}
    ids = list(where)
    starts = np.array([where[i][0] for i in ids], dtype=np.float64).reshape(-1, 2)
    reach = {pr.rid: pr.reach for pr in proposals}
    clear0: dict[int, float] = {}  # the wall clearance of each start, once asked for
    for pr in proposals:
        near_mask = np.hypot(starts[:, 0] - pr.start[0], starts[:, 1] - pr.start[1]) < (
            limit + 2.0 * pr.reach + max(reach.values(), default=0.0)
        )
        near = [ids[k] for k in np.flatnonzero(near_mask).tolist() if ids[k] != pr.rid]
        chosen = _settle(pr, near, where, limit, radius, walls, clear0)
        if chosen[0] < 1.0 and pr.velocity is not None:
            along = slide(pr, walls)
            if along is not None:
                alt = _settle(along, near, where, limit, radius, walls, clear0)
                if _gone(alt[1], pr.start) > _gone(chosen[1], pr.start):
                    chosen = alt
        out[pr.rid] = chosen
        where[pr.rid] = (pr.start, chosen[1])
    return out


def _settle(
    pr: Proposal,
    near: list[int],
    where: dict[int, tuple[Point, Point]],
    limit: float,
    radius: float,
    walls: Walls,
    clear0: dict[int, float],
) -> tuple[float, Point]:
    for f in FRACTIONS:
        end = pr.end(f) if f > 0.0 else pr.start
        if f > 0.0 and not _clear(pr, end, near, where, limit, radius, walls, clear0):
            continue
        return f, end
    return 0.0, pr.start


def _gone(a: Point, b: Point) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def slide(pr: Proposal, walls: Walls) -> Proposal | None:
    """The part of a free move's velocity along the nearest wall, if the move pushes into it:
    a robot that drives into a wall slides along it (a frictionless bumper) instead of stopping.
    The slid move is settled by the same rules, so it never comes closer than R to a wall."""
    assert pr.velocity is not None
    foot = walls.nearest(pr.start)
    if foot is None:
        return None
    nx, ny = pr.start[0] - foot[0], pr.start[1] - foot[1]
    n = math.hypot(nx, ny)
    if n == 0.0:
        return None
    nx, ny = nx / n, ny / n
    vx, vy = pr.velocity
    into = vx * nx + vy * ny
    if into >= 0.0:
        return None
    sx, sy = vx - into * nx, vy - into * ny
    x0, y0 = pr.start
    return Proposal(
        pr.rid, pr.start, lambda f: (x0 + f * sx, y0 + f * sy), math.hypot(sx, sy), True
    )


def _clear(
    pr: Proposal,
    end: Point,
    near: list[int],
    where: dict[int, tuple[Point, Point]],
    limit: float,
    radius: float,
    walls: Walls,
    clear0: dict[int, float],
) -> bool:
    for j in near:
        b0, b1 = where[j]
        if not swept_apart(pr.start, end, b0, b1, limit):
            return False
    if pr.walls:
        # A sweep of length L from a start c0 from the walls stays at least c0 - L from them:
        # when that is R or more, the test below passes (so it is not made).
        need = (radius + _gone(end, pr.start)) * (1.0 + SLACK)
        if walls.clearance_floor(pr.start) >= need:
            return True
        a = np.array([pr.start], dtype=np.float64)
        c0 = clear0.get(pr.rid)
        if c0 is None:
            c0 = clear0[pr.rid] = float(walls.clearance(a)[0])
        if c0 >= need:
            return True
        b = np.array([end], dtype=np.float64)
        c = float(walls.segment_clearance(a, b)[0])
        if c < min(radius, c0) * (1.0 - SLACK):
            return False
    return True
