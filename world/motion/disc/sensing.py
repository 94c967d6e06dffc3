"""The steering message: what a disc robot senses in one control step, in its own frame.

Built from the oracle's truth, sent as relative vectors turned into the robot's private axes
(:mod:`.frames`): robots within the robot's declared attention and in line of sight, the
reflex vertices near it that it sees, the point of its path it steers for, and the vertex its
bitangent leads to (Sec 6.3 item 1: keep it in sight).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from circumnav.protocol import messages as m
from circumnav.world.motion.disc.bodies import Body
from circumnav.world.motion.disc.frames import Frames
from circumnav.world.motion.disc.walls import Walls

Point = tuple[float, float]


def neighbours_of(
    body: Body, ids: list[int], pos: NDArray[np.float64], attention: float, walls: Walls
) -> list[int]:
    """Ids of the bodies within ``attention`` of ``body`` that it sees (nearest first)."""
    d = np.hypot(pos[:, 0] - body.x, pos[:, 1] - body.y)
    cand = [k for k in np.argsort(d, kind="stable").tolist() if d[k] <= attention]
    cand = [k for k in cand if ids[k] != body.rid]
    if not cand:
        return []
    a = np.repeat(np.array([[body.x, body.y]]), len(cand), axis=0)
    seen = walls.sight(a, pos[cand])
    return [ids[k] for k, ok in zip(cand, seen.tolist(), strict=True) if ok]


def build_steer(
    body: Body,
    goal: Point,
    destination: Point | None,
    others: list[Body],
    keeps: list[bool],
    radius: float,
    reflex: list[tuple[Point, int]],
    frames: Frames,
) -> m.Steer:
    """The :class:`~circumnav.protocol.messages.Steer` for ``body`` (see the module doc)."""
    rid = body.rid
    to = frames.to_robot
    g = to(rid, (goal[0] - body.x, goal[1] - body.y))
    v = to(rid, (body.vx, body.vy))
    dest: tuple[float, ...] = ()
    if destination is not None:
        dest = to(rid, (destination[0] - body.x, destination[1] - body.y))
    rel = [to(rid, (o.x - body.x, o.y - body.y)) for o in others]
    vel = [to(rid, (o.vx, o.vy)) for o in others]
    labels: dict[int, int] = {}
    rpos = [to(rid, (p[0] - body.x, p[1] - body.y)) for p, _ in reflex]
    rlab = [labels.setdefault(o, len(labels)) for _, o in reflex]
    return m.Steer(
        goal=g,
        velocity=v,
        destination=dest,
        nx=tuple(p[0] for p in rel),
        ny=tuple(p[1] for p in rel),
        nvx=tuple(p[0] for p in vel),
        nvy=tuple(p[1] for p in vel),
        nradius=tuple(radius for _ in others),
        nkeeps=tuple(keeps),
        nid=tuple(o.rid for o in others),
        rx=tuple(p[0] for p in rpos),
        ry=tuple(p[1] for p in rpos),
        rlabel=tuple(rlab),
    )
