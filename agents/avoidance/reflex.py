"""Static velocity obstacles from the visible reflex vertices (Sec 6.3 item 1, Fig 18).

A circle of radius R (plus `static_margin`) is centred at each visible reflex vertex. The circles
of one obstacle give one velocity cone with its apex at the origin (obstacles do not move), bounded
by the tangent lines from my centre to the extremal circles: the yellow region of Fig 18, which
also covers the edges between the circles. If the circles of one obstacle span half the turn or
more as seen from me (I am in contact with it, or inside a pocket of a non-convex obstacle) no
single cone covers them and each circle gets its own cone.

Sight: I must keep the destination vertex D in sight. An obstacle hides D from the points beyond
it, the shadow bounded by the rays from D through the obstacle's extremal vertices (as seen from
D). When I am beyond one of those vertices and within one control step of its ray, the half-plane
that would carry me across the ray into the shadow becomes a velocity obstacle (apex D/dt, the
velocities that land on the ray's line after one step).
"""

from __future__ import annotations

import math

import numpy as np

from .cones import EMPTY, ConeKind, Cones, FloatArray, _det, _unit

_HALF_TURN = math.pi - 1e-9


def _spans(angles: FloatArray, half: FloatArray) -> tuple[float, float, float]:
    """Reference angle and the lowest and highest offsets of intervals angle ± half from it."""
    ref = float(angles[0])
    rel = np.mod(angles - ref + math.pi, 2.0 * math.pi) - math.pi
    return ref, float(np.min(rel - half)), float(np.max(rel + half))


def reflex_cones(
    centres: FloatArray, labels: list[int], circle_radius: float, reach: float, eps: float
) -> Cones:
    """One static cone per obstacle label (Fig 18), or one per circle when they span >= pi.

    `reach`: circles whose gap is larger are ignored (they cannot be reached within the horizon).
    """
    dist = np.hypot(centres[:, 0], centres[:, 1])
    keep = dist - circle_radius <= reach
    if not keep.any():
        return EMPTY
    angle = np.arctan2(centres[:, 1], centres[:, 0])
    # At contact or closer the circle's cone is the half-plane facing it (opening pi/2), clamped so
    # that a velocity along the tangent is on the side, not inside.
    half = np.arcsin(np.minimum(circle_radius / np.maximum(dist, eps), 1.0))
    order = np.lexsort((dist, np.asarray(labels)))
    lo: list[float] = []
    hi: list[float] = []
    groups: dict[int, list[int]] = {}
    for k in order:
        if keep[k]:
            groups.setdefault(labels[k], []).append(int(k))
    for members in groups.values():
        idx = np.asarray(members)  # nearest first, so the reference angle is the nearest circle's
        ref, a, b = _spans(angle[idx], half[idx])
        if b - a < _HALF_TURN:
            lo.append(ref + a)
            hi.append(ref + b)
        else:
            lo.extend((angle[idx] - half[idx]).tolist())
            hi.extend((angle[idx] + half[idx]).tolist())
    n = len(lo)
    return Cones(
        np.zeros((n, 2)),
        _unit(np.asarray(lo)),
        _unit(np.asarray(hi)),
        np.full(n, ConeKind.REFLEX, dtype=np.int8),
    )


def sight_half_planes(
    destination: FloatArray,
    centres: FloatArray,
    labels: list[int],
    step: float,
    max_speed: float,
) -> Cones:
    """Half-planes that keep D in sight for one more step, from the obstacles' extremal vertices."""
    rel = centres - destination[None, :]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    scale = max(1.0, float(np.hypot(*destination)))
    groups: dict[int, list[int]] = {}
    for k in np.argsort(dist, kind="stable"):
        if dist[k] > 1e-9 * scale:  # D itself is not its own occluder
            groups.setdefault(labels[k], []).append(int(k))
    me = -destination  # my position as seen from D
    apex, side, reach = [], [], max_speed * step
    for members in groups.values():
        idx = np.asarray(members)
        ang = np.arctan2(rel[idx, 1], rel[idx, 0])
        ref, a, b = _spans(ang, np.zeros(len(idx)))
        if b - a >= _HALF_TURN:
            continue  # D is surrounded by this obstacle's corners: no shadow boundary to keep to
        for offset, shadow_side in ((a, 1.0), (b, -1.0)):
            u = _unit(np.asarray(ref + offset))
            k = idx[
                int(np.argmin(np.abs(np.mod(ang - ref - offset + math.pi, 2 * math.pi) - math.pi)))
            ]
            along = float(me @ u)
            across = float(_det(u, me))
            # Only the ray beyond the vertex bounds the shadow; only a nearby ray can be crossed in
            # one step; and if I am already on the shadow side there is nothing left to keep.
            if along <= dist[k] or abs(across) >= reach or across * shadow_side > 0.0:
                continue
            apex.append(destination / step)
            side.append(u * shadow_side)
    if not apex:
        return EMPTY
    s1 = np.asarray(side)
    return Cones(np.asarray(apex), s1, -s1, np.full(len(apex), ConeKind.SIGHT, dtype=np.int8))
