"""Robots that stand still step aside for a robot they block (Sec 6.3 item 4).

"Others give way": the paper's followers keep their speed and contact, and travellers give way
to them by their velocity obstacles. A robot that only stands (it waits for its team, or has
finished) and found no slot off the boundary would otherwise block a follower's lane or a
station for good, and the mover jams. So, after each control step, every standing robot that
stopped a mover short sidesteps: it moves up to one step's distance across the mover's way
(either side, whichever keeps a diameter from every other body and R from the walls; straight
away from the mover if neither does). It moves as a bumper-equipped robot would when touched,
and is never put where it would overlap anything, so this cannot cause a collision.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from circumnav.world.motion.disc.bodies import Body
from circumnav.world.motion.disc.resolve import swept_apart
from circumnav.world.motion.disc.walls import Walls

Point = tuple[float, float]

#: A standing body blocks a mover when it is within this many R of the mover's intended sweep:
#: more than the robots' own avoidance margin (2 R + 0.3 R, agents/avoidance/params.py).
BLOCKS = 2.6
#: A remembered sidestep direction is kept while its component along the mover's way is below
#: this (cosine): it still takes the body across the way, not along it.
ACROSS = 0.5


def blockers(start: Point, way: Point, standing: Iterable[Body], radius: float) -> list[Body]:
    """The standing bodies that a mover going straight ``start -> way`` would run into."""
    limit = BLOCKS * radius
    # A body farther than the limit plus the sweep's length along either axis cannot block:
    # only the others are put to the exact test.
    reach = (limit + math.hypot(way[0] - start[0], way[1] - start[1])) * (1.0 + 1e-9)
    sx, sy = start
    out = [
        b
        for b in standing
        if abs(b.x - sx) <= reach
        and abs(b.y - sy) <= reach
        and not swept_apart(start, way, b.pos, b.pos, limit)
    ]
    return sorted(out, key=lambda b: b.rid)


def sidestep(
    body: Body,
    start: Point,
    way: Point,
    step: float,
    others: list[Point],
    radius: float,
    walls: Walls,
) -> Point | None:
    """Where ``body`` goes to let a mover going ``start -> way`` pass, or None if it cannot
    move without coming within a diameter of another body or R of a wall.

    A body keeps stepping the way it stepped last (``body.give_dir``) while that is still
    across the mover's way: choosing its side afresh each step, a body whose own side was
    blocked stepped to the other side, found its own side free again from there, and went back
    and forth on the spot (the mover jammed behind it)."""
    mx, my = way[0] - start[0], way[1] - start[1]
    n = math.hypot(mx, my)
    if n == 0.0:
        return None
    ux, uy = mx / n, my / n
    ax, ay = body.x - start[0], body.y - start[1]
    side = 1.0 if (ux * ay - uy * ax) >= 0.0 else -1.0  # the side of the way it stands on
    away = math.hypot(ax, ay) or 1.0
    tries = [
        (-uy * side, ux * side),  # across the way, on its own side
        (uy * side, -ux * side),  # across, the other side
        (ax / away, ay / away),  # straight away from the mover
    ]
    last = body.give_dir
    if last is not None and abs(last[0] * ux + last[1] * uy) < ACROSS:
        tries.insert(0, last)
    pts = np.asarray(others, dtype=np.float64).reshape(-1, 2)
    for dx, dy in tries:
        p = (body.x + step * dx, body.y + step * dy)
        near = pts[np.hypot(pts[:, 0] - body.x, pts[:, 1] - body.y) < 2.0 * radius + 2.0 * step]
        if any(
            not swept_apart(body.pos, p, (q[0], q[1]), (q[0], q[1]), 2.0 * radius) for q in near
        ):
            continue
        a = np.array([body.pos], dtype=np.float64)
        b = np.array([p], dtype=np.float64)
        if float(walls.segment_clearance(a, b)[0]) < radius:
            continue
        body.give_dir = (dx, dy)
        return p
    return None
