"""The free configuration space: its boundary, its components, reachability, the start."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from cspace_reference import free_space, random_convex_map
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from circumnav.protocol.errors import UserError
from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.cspace.curves import Arc, Curve
from circumnav.world.geometry.cspace.draw import loop_path
from circumnav.world.geometry.cspace.environment import DiscEnvironment
from circumnav.world.geometry.cspace.space import (
    CSpace,
    StartNotFree,
    build_cspace,
    cspace_components,
    obstacles_reachable,
)
from circumnav.world.maps.generators import COURTYARD_GAP, generate
from circumnav.world.maps.model import Map
from circumnav.world.maps.validate import validate_map

PROPERTY = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def walls(m: Map) -> list:  # type: ignore[type-arg]
    out: list = [Polygon(r) for r in m.obstacles]  # type: ignore[type-arg]
    if m.boundary is not None:
        out.append(Polygon(m.boundary).exterior)
    return out


def distance_to_walls(m: Map, p: tuple[float, float]) -> float:
    pt = Point(p)
    d = min(g.distance(pt) for g in walls(m))
    if m.boundary is not None and not Polygon(m.boundary).contains(pt):
        return -d
    return d


def curve_points(curve: Curve, count: int) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Points strictly inside a curve with the unit direction of travel there."""
    out = []
    for i in range(1, count + 1):
        p = curve.point_at(curve.length * i / (count + 1))
        if isinstance(curve, Arc):
            cx, cy = curve.centre
            sign = 1.0 if curve.sweep > 0 else -1.0
            d = (-sign * (p[1] - cy), sign * (p[0] - cx))
        else:
            d = (curve.end[0] - curve.start[0], curve.end[1] - curve.start[1])
        norm = math.hypot(*d)
        out.append((p, (d[0] / norm, d[1] / norm)))
    return out


def check_boundary(m: Map, cs: CSpace) -> None:
    """Every loop point is at the contact radius from the walls; a hair to the free side (right
    of the walk around a C-obstacle, left along an enclosing loop) is farther, to the other
    side nearer."""
    rc = cs.contact
    h = 1e-4 * rc
    for k in range(len(cs.loops.loops)):
        sign = 1.0 if cs.walks[k].forward else -1.0
        path = loop_path(cs, k)
        for a, b in zip(path, path[1:] + path[:1], strict=True):
            assert math.dist(a.end, b.start) < 1e-9  # closed and continuous
        for curve in path:
            if isinstance(curve, Arc):
                cx, cy = curve.centre
                a1 = curve.start_angle + curve.sweep
                assert math.dist(curve.end, (cx + rc * math.cos(a1), cy + rc * math.sin(a1))) < 1e-9
            assert abs(distance_to_walls(m, curve.start) - rc) < 1e-7 * max(1.0, rc)
            if curve.length < 1e-2 * rc:
                continue
            for p, (dx, dy) in curve_points(curve, 3):
                assert abs(distance_to_walls(m, p) - rc) < 1e-7 * max(1.0, rc)
                free = (p[0] + sign * h * dy, p[1] - sign * h * dx)
                solid = (p[0] - sign * h * dy, p[1] + sign * h * dx)
                assert distance_to_walls(m, free) > rc
                assert distance_to_walls(m, solid) < rc


@st.composite
def convex_maps(draw: st.DrawFn) -> tuple[Map, float]:
    seed = draw(st.integers(0, 10**6))
    k = draw(st.integers(2, 6))
    rings = random_convex_map(seed, k, span=draw(st.sampled_from([4.0, 6.0, 9.0])))
    radius = draw(st.floats(0.05, 1.4))
    boxed = draw(st.booleans())
    boundary = None
    if boxed:
        x0, y0, x1, y1 = shapely.unary_union([Polygon(r) for r in rings]).bounds
        pad = draw(st.floats(0.2, 3.0))
        boundary = (
            (x0 - pad, y0 - pad),
            (x1 + pad, y0 - pad),
            (x1 + pad, y1 + pad),
            (x0 - pad, y1 + pad),
        )
    m = Map(obstacles=tuple(tuple(r) for r in rings), boundary=boundary)
    validate_map(m)
    return m, radius


@st.composite
def walled_maps(draw: st.DrawFn) -> tuple[Map, float]:
    """A square wall ring (thickness 1) with one gap of random width, random convex obstacles
    inside and outside it: some radii close the gap and cut the inner obstacles off."""
    size = 10.0
    g = draw(st.floats(0.3, 2.5))
    x = draw(st.floats(2.0, size - 2.0 - g))
    c_wall = (
        (0.0, 0.0),
        (x, 0.0),
        (x, 1.0),
        (1.0, 1.0),
        (1.0, size - 1),
        (size - 1, size - 1),
        (size - 1, 1.0),
        (x + g, 1.0),
        (x + g, 0.0),
        (size, 0.0),
        (size, size),
        (0.0, size),
    )
    inner = random_convex_map(draw(st.integers(0, 10**6)), draw(st.integers(1, 4)), span=4.0)
    inner = [[(px + 3.0, py + 3.0) for px, py in r] for r in inner]
    inner = [r for r in inner if Polygon(r).distance(Polygon(c_wall)) > 0.05]
    outside = [(-3.0, 4.0), (-1.5, 4.5), (-2.0, 6.0)]
    m = Map(obstacles=(c_wall, tuple(outside), *(tuple(r) for r in inner)), start=(1, 0))
    validate_map(m)
    return m, draw(st.floats(0.1, 1.6))


def components_by_shapely(m: Map, radius: float) -> tuple[int, list[float]] | None:
    """(component count, sorted bounded areas) by buffering, or None when radii 0.3% apart
    disagree (a gap or pocket within rounding of closing)."""
    obs = [list(r) for r in m.obstacles]
    bd = list(m.boundary) if m.boundary else None
    tiny = 1e-3 * radius * radius

    def summary(r: float) -> tuple[int, list[float]]:
        f = free_space(obs, bd, r)
        areas = sorted(p.area for k, p in enumerate(f.parts) if k != f.unbounded and p.area > tiny)
        return len(areas) + (f.unbounded >= 0), areas

    lo, mid, hi = summary(radius * 0.997), summary(radius), summary(radius * 1.003)
    if lo[0] != hi[0] or lo[0] != mid[0]:
        return None
    return mid


@given(st.one_of(convex_maps(), walled_maps()))
@PROPERTY
def test_components_agree_with_shapely_buffers(case: tuple[Map, float]) -> None:
    m, radius = case
    ref = components_by_shapely(m, radius)
    assume(ref is not None)
    assert ref is not None
    try:
        cs = build_cspace(m, radius)
    except StartNotFree:
        assume(False)
        return
    check_boundary(m, cs)
    mine = sorted(cs.free_area(c) for c in range(cs.n_components) if cs.enclosing[c] >= 0)
    assume(all(a > 1e-2 * radius**2 for a in mine))
    assert cspace_components(cs) == ref[0]
    # Exact areas; the buffers' chords leave slightly more free space.
    for a, b in zip(mine, ref[1], strict=True):
        assert b - 1e-3 * max(b, 1.0) <= a <= b + 1e-9


@given(st.one_of(convex_maps(), walled_maps()))
@PROPERTY
def test_start_component_and_reachable_agree_with_shapely(case: tuple[Map, float]) -> None:
    m, radius = case
    assume(components_by_shapely(m, radius) is not None)
    try:
        cs = build_cspace(m, radius)
    except StartNotFree:
        assume(False)
        return
    free = free_space(
        [list(r) for r in m.obstacles], list(m.boundary) if m.boundary else None, radius
    )
    start = Point(cs.stations[cs.start].point)
    assert distance_to_walls(m, cs.stations[cs.start].point) == pytest.approx(cs.contact)
    part = min(free.parts, key=lambda p: p.distance(start))
    assert part.distance(start) < 1e-3 * radius
    for k, ring in enumerate(m.obstacles):
        # Touching the start component (at the radius, less the buffer's chords), or clearly
        # farther away.
        gap = part.distance(Polygon(ring)) - radius
        assume(gap < 1e-3 * radius or gap > 1e-2 * radius)
        assert (k in obstacles_reachable(cs)) == (gap < 1e-3 * radius), k


def test_two_squares_merge_at_twice_the_radius() -> None:
    sq = lambda x: ((x, 0.0), (x + 1, 0.0), (x + 1, 1.0), (x, 1.0))  # noqa: E731
    m = Map(obstacles=(sq(0.0), sq(3.0)))
    apart = build_cspace(m, 0.999)
    assert len(apart.loops.loops) == 2
    # A gap of exactly 2R is closed: one C-obstacle, and each square still counts.
    merged = build_cspace(m, 1.0)
    assert len(merged.loops.loops) == 1 and merged.loops.area[0] > 0
    assert obstacles_reachable(merged) == {0, 1}
    env = DiscEnvironment(m, 1.0)
    assert {env.obstacle_of(v) for v in range(env.n_vertices)} == {0, 1}
    assert env.obstacle_steps(0) and env.obstacle_steps(1)


def test_grown_square_perimeter_and_steps() -> None:
    m = Map(obstacles=(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)),))
    env = DiscEnvironment(m, 0.5)
    rc = env.contact_radius
    assert env.perimeter(0) == pytest.approx(8.0 + 2 * math.pi * rc, rel=1e-12)
    assert env.n_vertices == 4
    assert env.position(env.start_vertex) == pytest.approx((-rc, 0.0))  # touches (0, 0)
    assert sum(env.edge_length(v) for v in range(4)) == pytest.approx(env.perimeter(0))
    for v in range(4):
        path = env.boundary_path(v)
        assert path[0].start == env.position(v)
        assert path[-1].end == env.position(env.next_vertex(v))
        for a, b in itertools.pairwise(path):
            assert a.end == pytest.approx(b.start, abs=1e-12)


@pytest.mark.parametrize("n", [1, 4, 8, 20])
def test_courtyard_gaps_split_the_configuration_space(n: int) -> None:
    m = generate("courtyard", obstacles=n)
    walls_ids = set(range(min(n, 4)))
    inner = set(range(min(n, 4), n))
    closed = build_cspace(m, 0.7)
    assert cspace_components(closed) == 2
    assert obstacles_reachable(closed) == walls_ids
    check_boundary(m, closed)
    env = DiscEnvironment(m, 0.7)
    assert env.reachable_obstacles() == walls_ids
    assert all(env.obstacle_of(v) in walls_ids for v in range(env.n_vertices))
    assert all(not env.obstacle_vertices(k) for k in inner)
    # The courtyard is a component of its own, holding every inner obstacle.
    court = [c for c in range(closed.n_components) if c != closed.start_component]
    assert closed.owners_in(court[0]) == walls_ids | inner
    opened = build_cspace(m, COURTYARD_GAP / 2 - 0.05)
    assert cspace_components(opened) == 1
    assert obstacles_reachable(opened) == walls_ids | inner


def test_start_not_in_free_space_is_a_one_line_user_error() -> None:
    # A bar 0.2 below and left of the start corner: no disc of radius 0.5 touches (0, 0).
    square = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    bar = ((-2.0, -1.2), (3.0, -1.2), (3.0, -0.2), (-2.0, -0.2))
    m = Map(obstacles=(square, bar))
    validate_map(m)
    build_cspace(m, 0.09)
    with pytest.raises(StartNotFree) as err:
        build_cspace(m, 0.5)
    assert isinstance(err.value, UserError)
    assert "\n" not in str(err.value) and "radius 0.5" in str(err.value)
    room = ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))
    in_room = Map(
        obstacles=(((1.0, 1.0), (2.0, 1.0), (2.0, 2.0)),), boundary=room, start=(BOUNDARY, 0)
    )
    build_cspace(in_room, 0.3)
    with pytest.raises(StartNotFree):
        build_cspace(in_room, 2.5)  # nothing of the room is left


def test_bad_radius_is_refused() -> None:
    m = generate("grid", obstacles=4)
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError):
            build_cspace(m, bad)


def test_room_corner_is_a_convex_corner_station() -> None:
    # Fig 21: the start is a convex corner of the outer boundary; for discs it is the corner
    # point where the disc touches both walls, a convex corner of free space.
    m = generate("room", obstacles=5, seed=1)
    env = DiscEnvironment(m, 0.4)
    rc = env.contact_radius
    s = env.start_vertex
    assert env.obstacle_of(s) == BOUNDARY and env.is_convex(s)
    corner = np.asarray(m.boundary[0])
    assert env.position(s) == pytest.approx(tuple(corner + rc), abs=1e-12)  # square corner
    check_boundary(m, env.cspace)
