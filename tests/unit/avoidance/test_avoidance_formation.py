"""Line formation at the corner after the gathering vertex (Sec 6.3 item 3).

Checked with shapely on the corner's own polygon (independent of formation.py's bisector algebra):
the robots' discs are disjoint with the gap to spare, clear of the obstacle, clear of the
corridor a boundary follower sweeps round the corner, and away from the arrival vertex.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from circumnav.agents.avoidance import (
    FormationError,
    line_formation_length,
    line_formation_targets,
)


@st.composite
def corners(draw: st.DrawFn) -> tuple[Polygon, int, tuple[float, float]]:
    """A convex polygon (ccw), the index of the corner V, and my position."""
    k = draw(st.integers(3, 7))
    cuts = sorted(draw(st.lists(st.floats(0.0, 2 * math.pi), min_size=k, max_size=k, unique=True)))
    pts = [(5.0 * math.cos(a), 5.0 * math.sin(a)) for a in cuts]
    poly = Polygon(pts)
    edges = [math.dist(pts[i - 1], pts[i]) for i in range(k)]
    # A map's corners are corners: no edge shorter than 0.1 (maps are validated on loading).
    if not poly.is_valid or poly.area < 1.0 or min(edges) < 0.1:
        poly = Polygon([(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)])
    coords = list(poly.exterior.coords[:-1])
    if not Polygon(coords).exterior.is_ccw:
        coords = coords[::-1]
    v = draw(st.integers(0, len(coords) - 1))
    me = (draw(st.floats(-20.0, 20.0)), draw(st.floats(-20.0, 20.0)))
    return Polygon(coords), v, me


@settings(max_examples=200, deadline=None)
@given(corners(), st.integers(1, 12), st.floats(0.05, 1.0), st.floats(0.0, 0.5))
def test_the_line_leaves_the_corner_the_boundary_and_the_arrival_vertex_free(
    corner: tuple[Polygon, int, tuple[float, float]], count: int, radius: float, gap: float
) -> None:
    poly, i, me = corner
    c = list(poly.exterior.coords[:-1])
    prev, v, nxt = np.array(c[i - 1]), np.array(c[i]), np.array(c[(i + 1) % len(c)])
    mine = np.asarray(me)
    # Everything in my frame: V relative to me, edge directions as they are.
    slots = line_formation_targets(
        tuple(v - mine), tuple(v - prev), tuple(nxt - v), count, radius, gap
    )
    world = [Point(*(np.asarray(s) + mine)) for s in slots]
    assert len(world) == count
    follower_path = poly.buffer(radius, quad_segs=64).exterior  # a follower's centre round it
    for k, p in enumerate(world):
        assert poly.distance(p) >= 3 * radius + gap - 1e-9  # clear of the obstacle...
        assert follower_path.distance(p) >= 2 * radius + gap - 1e-9  # ...and of the followers
        # A robot arriving at G (prev) stands with its centre within R of G: it is not blocked.
        assert Point(*prev).buffer(radius).distance(p) >= 2 * radius + gap - 1e-9
        for q in world[:k]:
            assert p.distance(q) >= 2 * radius + gap - 1e-9
    # A straight line of slots, pointing away from the obstacle.
    if count >= 2:
        line = LineString([(world[0].x, world[0].y), (world[-1].x, world[-1].y)])
        assert all(line.distance(p) < 1e-6 for p in world)
    far = Point(*(np.asarray(slots[-1]) + mine)).distance(Point(*v)) + radius
    assert far == pytest.approx(line_formation_length(count, radius, gap))


def test_square_corner_slots_by_hand() -> None:
    """A unit square's corner (1, 0), seen from (1, 0) itself: the slots lie on (1, -1)/sqrt 2."""
    slots = line_formation_targets((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), 3, 0.5, 0.1)
    d = [1.6, 2.7, 3.8]  # 3R + gap, then + (2R + gap)
    for s, dist in zip(slots, d, strict=True):
        assert s == pytest.approx((dist / math.sqrt(2), -dist / math.sqrt(2)))


def test_rotating_my_frame_rotates_the_slots() -> None:
    a = 0.7
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    args = (np.array([2.0, 1.0]), np.array([1.0, 0.2]), np.array([-0.3, 1.0]))
    base = line_formation_targets(*(tuple(x) for x in args), 4, 0.3, 0.05)
    turned = line_formation_targets(*(tuple(rot @ x) for x in args), 4, 0.3, 0.05)
    for b, t in zip(base, turned, strict=True):
        assert t == pytest.approx(tuple(rot @ np.asarray(b)))


@pytest.mark.parametrize(
    ("incoming", "outgoing", "count", "radius"),
    [
        ((1.0, 0.0), (0.0, -1.0), 2, 0.5),  # turns clockwise: not a convex corner of a ccw boundary
        ((1.0, 0.0), (-1.0, 0.0), 2, 0.5),  # folds back
        ((0.0, 0.0), (0.0, 1.0), 2, 0.5),  # no edge
        ((1.0, 0.0), (0.0, 1.0), -1, 0.5),
        ((1.0, 0.0), (0.0, 1.0), 2, math.nan),
    ],
)
def test_degenerate_corners_are_refused(
    incoming: tuple[float, float], outgoing: tuple[float, float], count: int, radius: float
) -> None:
    with pytest.raises(FormationError):
        line_formation_targets((0.0, 0.0), incoming, outgoing, count, radius, 0.1)
