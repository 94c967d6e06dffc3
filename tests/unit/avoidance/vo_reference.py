"""An independent statement of which velocities each rule forbids, for the property tests.

Nothing here uses agents/avoidance's cones: the hybrid cone is two half-plane tests against the
original VO and RVO side lines (no apex intersection), the non-reciprocal VO and the reflex
circles are ray casts (a quadratic for a disc, shapely for a grown obstacle), and sight is a
segment test against the obstacle after one step.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Polygon

from circumnav.agents.avoidance import AvoidanceParams, Situation


def tangent_sides(p: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions of the right and left tangents from the origin to the disc (p, r)."""
    d = float(np.hypot(*p))
    sin_t = r / d
    cos_t = math.sqrt(max(0.0, 1.0 - sin_t * sin_t))
    u = p / d
    right = np.array([cos_t * u[0] + sin_t * u[1], -sin_t * u[0] + cos_t * u[1]])
    left = np.array([cos_t * u[0] - sin_t * u[1], sin_t * u[0] + cos_t * u[1]])
    return right, left


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def penetration(s: Situation, v: np.ndarray, params: AvoidanceParams) -> np.ndarray:
    """For velocities v (m, 2): how far each is inside the deepest robot rule (<= 0: none).

    For a hybrid cone, the smaller of its two half-plane depths; for a plain VO likewise with the
    VO's own sides. Positive means inside, in velocity units.
    """
    v = np.atleast_2d(np.asarray(v, dtype=float))
    worst = np.full(len(v), -np.inf)
    va = np.asarray(s.velocity, dtype=float)
    pref = np.asarray(s.preferred_velocity, dtype=float)
    for n in s.neighbours:
        p = np.asarray(n.position, dtype=float)
        vb = np.asarray(n.velocity, dtype=float)
        r = n.radius + s.radius * (1.0 + params.safety_margin)
        right, left = tangent_sides(p, r)
        if n.following_boundary:
            depth = np.minimum(cross(right, v - vb), -cross(left, v - vb))
        else:
            rvo = vb + (1.0 - params.responsibility) * (va - vb)
            if cross(p, pref - vb) > 0.0:  # pass on my left: reciprocal on the left side
                depth = np.minimum(cross(right, v - vb), -cross(left, v - rvo))
            else:
                depth = np.minimum(cross(right, v - rvo), -cross(left, v - vb))
        worst = np.maximum(worst, depth)
    return worst


def grown_obstacles(s: Situation, params: AvoidanceParams) -> list[Polygon]:
    """Each obstacle label's visible vertices, convex hull grown by the circles' radius."""
    rho = s.radius * (1.0 + params.static_margin)
    out = []
    for label in sorted({r.obstacle for r in s.reflex_vertices}):
        pts = [r.position for r in s.reflex_vertices if r.obstacle == label]
        out.append(MultiPoint(pts).convex_hull.buffer(rho, quad_segs=64))
    return out


def hits_static(s: Situation, v: np.ndarray, params: AvoidanceParams, length: float) -> np.ndarray:
    """For velocities v (m, 2): whether moving along each enters a grown obstacle's interior.

    shapely's buffer is inscribed in the true circles, so this under-reports by at most
    rho (1 - cos(pi/256)): a velocity outside the true cone is never reported as a hit.
    """
    v = np.atleast_2d(np.asarray(v, dtype=float))
    speed = np.hypot(v[:, 0], v[:, 1])
    moving = speed > 0.0
    ends = np.zeros_like(v)
    ends[moving] = v[moving] / speed[moving, None] * length
    coords = np.stack([np.zeros_like(v), ends], axis=1)
    rays = shapely.linestrings(coords)
    hit = np.zeros(len(v), dtype=bool)
    for g in grown_obstacles(s, params):
        hit |= shapely.intersects(rays, shapely.buffer(g, -1e-9))
    return hit & moving


def destination_visible(at: np.ndarray, destination: np.ndarray, obstacles: list[Polygon]) -> bool:
    """No obstacle's interior meets the segment from `at` to the destination vertex."""
    seg = LineString([tuple(at), tuple(destination)])
    return not any(seg.relate_pattern(o, "T********") for o in obstacles)
