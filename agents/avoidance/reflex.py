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

from .cones import ConeKind, Row

_HALF_TURN = math.pi - 1e-9
_TWO_PI = 2.0 * math.pi

Point = tuple[float, float]


def _wrap(a: float) -> float:
    """a mapped into [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


def _spans(angles: list[float], half: list[float]) -> tuple[float, float, float]:
    """Reference angle (the first) and the lowest and highest offsets of angle ± half from it."""
    ref = angles[0]
    rel = [_wrap(a - ref) for a in angles]
    return (
        ref,
        min(r - h for r, h in zip(rel, half, strict=True)),
        max(r + h for r, h in zip(rel, half, strict=True)),
    )


def _groups(keys: list[tuple[float, int]], labels: list[int]) -> list[list[int]]:
    """Indices grouped by label, groups and members nearest first (ties by listing order)."""
    groups: dict[int, list[int]] = {}
    for _, k in sorted(keys):
        groups.setdefault(labels[k], []).append(k)
    return list(groups.values())


def _cone_row(lo: float, hi: float) -> Row:
    return (0.0, 0.0, math.cos(lo), math.sin(lo), math.cos(hi), math.sin(hi), ConeKind.REFLEX)


def reflex_cones(
    centres: list[Point], labels: list[int], circle_radius: float, reach: float
) -> list[Row]:
    """One static cone per obstacle label (Fig 18), or one per circle when they span >= pi.

    `reach`: an obstacle none of whose circles is nearer (gap) is ignored: it cannot be reached
    within the horizon. An obstacle with one circle in reach counts whole, so that the edge to a
    farther corner is covered too.
    """
    dist = [math.hypot(x, y) for x, y in centres]
    near = {labels[k] for k, d in enumerate(dist) if d - circle_radius <= reach}
    keys = [(d, k) for k, d in enumerate(dist) if labels[k] in near]
    rows: list[Row] = []
    for members in _groups(keys, labels):
        angle = [math.atan2(centres[k][1], centres[k][0]) for k in members]
        # At contact or closer a circle's cone is the half-plane facing it (opening pi/2), so that
        # a velocity along the tangent lies on the side, not inside.
        half = [
            math.asin(min(circle_radius / dist[k], 1.0)) if dist[k] > 0.0 else math.pi / 2
            for k in members
        ]
        ref, a, b = _spans(angle, half)
        if b - a < _HALF_TURN:
            rows.append(_cone_row(ref + a, ref + b))
        else:
            rows.extend(_cone_row(g - h, g + h) for g, h in zip(angle, half, strict=True))
    return rows


def sight_half_planes(
    destination: Point, centres: list[Point], labels: list[int], step: float, max_speed: float
) -> list[Row]:
    """Half-planes that keep D in sight for one more step, from the obstacles' extremal vertices."""
    dx, dy = destination
    rel = [(x - dx, y - dy) for x, y in centres]
    dist = [math.hypot(x, y) for x, y in rel]
    tiny = 1e-9 * max(1.0, math.hypot(dx, dy))
    keys = [(d, k) for k, d in enumerate(dist) if d > tiny]  # D is not its own occluder
    mx, my = -dx, -dy  # my position as seen from D
    reach = max_speed * step
    rows: list[Row] = []
    for members in _groups(keys, labels):
        ang = [math.atan2(rel[k][1], rel[k][0]) for k in members]
        ref, a, b = _spans(ang, [0.0] * len(ang))
        if b - a >= _HALF_TURN:
            continue  # D is surrounded by this obstacle's corners: no shadow boundary to keep to
        for offset, shadow_side in ((a, 1.0), (b, -1.0)):
            ux, uy = math.cos(ref + offset), math.sin(ref + offset)
            k = members[min(range(len(ang)), key=lambda i: abs(_wrap(ang[i] - ref - offset)))]
            along = mx * ux + my * uy
            across = ux * my - uy * mx
            # Only the ray beyond the vertex bounds the shadow; only a nearby ray can be crossed in
            # one step; and if I am already on the shadow side there is nothing left to keep.
            if along <= dist[k] or abs(across) >= reach or across * shadow_side > 0.0:
                continue
            sx, sy = ux * shadow_side, uy * shadow_side
            rows.append((dx / step, dy / step, sx, sy, -sx, -sy, ConeKind.SIGHT))
    return rows
