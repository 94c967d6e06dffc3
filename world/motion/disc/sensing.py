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


class Nearby:
    """:func:`neighbours_of` for many bodies at one set of positions, computed together.

    A control step asks who is near each robot on a free leg twice (does it steer? whom does
    its Steer list?), and one body at a time that was a distance row and a sight test per
    body and question. Here the distances are one matrix and the sight lines of every body
    asked about one test, kept until the bodies move (:meth:`moved`). The lists are those of
    :func:`neighbours_of`, element for element: the same rows, the same stable order and the
    same crossing test of each sight line.
    """

    def __init__(self, walls: Walls):
        self.walls = walls
        self._ids: list[int] = []
        self._row: dict[int, int] = {}
        self._pos = np.zeros((0, 2))
        self._dist = np.zeros((0, 0))
        self._lists: dict[tuple[int, float], list[int]] = {}

    def moved(self) -> None:
        """The bodies have moved: forget everything."""
        self._ids = []
        self._lists.clear()

    def _snapshot(self, bodies: dict[int, Body]) -> None:
        self._ids = sorted(bodies)
        self._row = {rid: k for k, rid in enumerate(self._ids)}
        pos = np.array([bodies[i].pos for i in self._ids], dtype=np.float64).reshape(-1, 2)
        self._pos = pos
        # Row k is neighbours_of's distance row for body k (the same subtractions).
        self._dist = np.hypot(pos[None, :, 0] - pos[:, None, 0], pos[None, :, 1] - pos[:, None, 1])

    def of(self, body: Body, bodies: dict[int, Body]) -> list[int]:
        """``neighbours_of(body, ...)`` within ``body.attention``, at the bodies' positions."""
        key = (body.rid, body.attention)
        out = self._lists.get(key)
        if out is None:
            self.prepare([body], bodies)
            out = self._lists[key]
        return out

    def prepare(self, want: list[Body], bodies: dict[int, Body]) -> None:
        """Work out the lists of ``want`` in one go (those not known yet)."""
        if not self._ids:
            self._snapshot(bodies)
        todo = [b for b in want if (b.rid, b.attention) not in self._lists]
        if not todo:
            return
        rows: list[tuple[tuple[int, float], int, list[int]]] = []
        for b in todo:
            r = self._row[b.rid]
            d = self._dist[r]
            cand = [k for k in np.argsort(d, kind="stable").tolist() if d[k] <= b.attention]
            rows.append(((b.rid, b.attention), r, [k for k in cand if self._ids[k] != b.rid]))
        src = [r for _, r, cand in rows for _ in cand]
        dst = [k for _, _, cand in rows for k in cand]
        if src:
            seen = self.walls.sight(self._pos[src], self._pos[dst])
        at = 0
        for key, _, cand in rows:
            ok = seen[at : at + len(cand)].tolist() if cand else []
            at += len(cand)
            self._lists[key] = [self._ids[k] for k, s in zip(cand, ok, strict=True) if s]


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
