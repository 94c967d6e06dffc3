"""Disc bitangents: tangency and clearance measured directly, a brute-force reference, the
pruning, the equal-circle formulas, grazes, corner segments (Fig 21) and the exact paths."""

from __future__ import annotations

import itertools
import math

import pytest
from cspace_reference import Ambiguous, disc_bitangents, key, random_convex_map
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.cspace.curves import Arc, Segment
from circumnav.world.geometry.cspace.environment import DiscEnvironment
from circumnav.world.geometry.cspace.space import StartNotFree
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.maps.validate import validate_map

PROPERTY = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def segment_of(env: DiscEnvironment, v: int, rank: int) -> Segment:
    return next(c for c in env.bitangent_path(v, rank) if isinstance(c, Segment))


def walls(m: Map) -> list:  # type: ignore[type-arg]
    out: list = [Polygon(r) for r in m.obstacles]  # type: ignore[type-arg]
    if m.boundary is not None:
        out.append(Polygon(m.boundary).exterior)
    return out


def check_sound(env: DiscEnvironment) -> None:
    """Every bitangent, measured against the original polygons with shapely: the segment keeps
    at least the contact radius from every wall, its ends exactly that (touching), it is
    tangent to the circles of the vertices it touches, and its path runs from station to
    station, each curve starting where the last ended, rolls on those circles."""
    m, rc = env.map, env.contact_radius
    gs = walls(m)
    pts = env.layout.points
    for v in range(env.n_vertices):
        bs = env.bitangents_at(v)
        assert [b.rank for b in bs] == list(range(len(bs)))
        assert [b.angle for b in bs] == sorted(b.angle for b in bs)
        for b in bs:
            path = env.bitangent_path(v, b.rank)
            assert path[0].start == env.position(v) and path[-1].end == env.position(b.target)
            for a, c in itertools.pairwise(path):
                assert math.dist(a.end, c.start) < 1e-9
            assert sum(c.length for c in path) == pytest.approx(b.length, rel=1e-12)
            seg = segment_of(env, v, b.rank)
            line = LineString([seg.start, seg.end])
            assert min(g.distance(line) for g in gs) >= rc * (1 - 1e-9) - 1e-12
            d = (seg.end[0] - seg.start[0], seg.end[1] - seg.start[1])
            for end, station in ((seg.start, v), (seg.end, b.target)):
                assert min(g.distance(Point(end)) for g in gs) == pytest.approx(rc, abs=1e-9)
                if env.is_convex(station):  # a corner station: the segment starts there
                    assert end == env.position(station)
                    continue
                c = pts[env.touched_vertex(station)]
                radial = (end[0] - c[0], end[1] - c[1])
                assert math.hypot(*radial) == pytest.approx(rc, rel=1e-9)
                cos = (radial[0] * d[0] + radial[1] * d[1]) / (rc * math.hypot(*d))
                assert abs(cos) < 1e-9  # tangent
            for curve in path:
                if isinstance(curve, Arc):
                    check_arc(curve)
                    assert curve.radius == rc
                    assert tuple(curve.centre) in {
                        tuple(pts[env.touched_vertex(v)]),
                        tuple(pts[env.touched_vertex(b.target)]),
                    }
            back = env.bitangents_at(b.target)[env.rank_back(v, b.target)]
            assert back.target == v and back.length == pytest.approx(b.length, rel=1e-12)


def check_arc(arc: Arc) -> None:
    """The stored end points are where the angles say."""
    cx, cy = arc.centre
    for p, a in ((arc.start, arc.start_angle), (arc.end, arc.start_angle + arc.sweep)):
        assert math.dist(p, (cx + arc.radius * math.cos(a), cy + arc.radius * math.sin(a))) < 1e-9


def vertex_key(env: DiscEnvironment, station: int) -> tuple[int, int]:
    g = env.touched_vertex(station)
    k = int(env.layout.owner[g])
    return (k, g - env.layout.offsets[k])


def by_vertex_pair(env: DiscEnvironment) -> dict:  # type: ignore[type-arg]
    out: dict = {}  # type: ignore[type-arg]
    for v in range(env.n_vertices):
        for b in env.bitangents_at(v):
            if v < b.target:
                seg = segment_of(env, v, b.rank)
                pair = tuple(sorted((vertex_key(env, v), vertex_key(env, b.target))))
                out.setdefault(pair, set()).add(key(seg.start, seg.end))
    return out


@st.composite
def convex_cases(draw: st.DrawFn) -> tuple[Map, float]:
    rings = random_convex_map(draw(st.integers(0, 10**6)), draw(st.integers(2, 5)), span=7.0)
    m = Map(obstacles=tuple(tuple(r) for r in rings))
    validate_map(m)
    return m, draw(st.floats(0.02, 1.5))


@given(convex_cases())
@PROPERTY
def test_bitangents_agree_with_brute_force_reference(case: tuple[Map, float]) -> None:
    m, radius = case
    try:
        env = DiscEnvironment(m, radius)
        ref = disc_bitangents([list(r) for r in m.obstacles], env.contact_radius)
    except (StartNotFree, Ambiguous):
        assume(False)
        return
    assume(env.cspace.n_components == 1)
    assume(len({env.touched_vertex(v) for v in range(env.n_vertices)}) == env.n_vertices)
    mine = by_vertex_pair(env)
    assert set(mine) == set(ref)
    for pair, found in mine.items():
        # Of two tangents between the same stations the environment keeps one.
        assert len(found) == 1 and found <= ref[pair], pair
    check_sound(env)


@given(convex_cases())
@PROPERTY
def test_pruned_candidates_lose_nothing(case: tuple[Map, float]) -> None:
    m, radius = case
    try:
        fast = DiscEnvironment(m, radius)
    except StartNotFree:
        assume(False)
        return
    slow = DiscEnvironment(m, radius, all_pairs=True)
    assert sorted(fast.bitangent_pairs()) == sorted(slow.bitangent_pairs())
    for v in range(fast.n_vertices):
        assert fast.bitangents_at(v) == slow.bitangents_at(v)


@pytest.mark.parametrize(
    ("kind", "n", "radius", "seed"),
    [
        ("grid", 16, 0.3, 2),
        ("grid", 16, 1.0, 2),  # gaps of exactly 2R: closed; diamond arcs split in two
        ("grid", 12, 0.25, 1),  # tangent points exactly at stations (collinear rows)
        ("random", 8, 0.4, 2),
        ("random", 12, 0.25, 0),
        ("room", 6, 0.5, 2),  # corner segments
        ("few", 5, 0.6, 2),
        ("chain", 6, 0.45, 2),
        ("world", 11, 0.8, 2),
        ("courtyard", 8, 0.3, 2),
        ("courtyard", 8, 0.7, 2),
    ],
)
def test_bitangents_are_tangent_and_clear_on_generated_maps(
    kind: str, n: int, radius: float, seed: int
) -> None:
    m = generate(kind, obstacles=n, seed=seed)
    env = DiscEnvironment(m, radius)
    check_sound(env)
    slow = DiscEnvironment(m, radius, all_pairs=True)
    assert sorted(env.bitangent_pairs()) == sorted(slow.bitangent_pairs())


def square(x: float, y: float) -> tuple[tuple[float, float], ...]:
    return ((x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0))


def test_equal_circles_outer_and_inner_tangents() -> None:
    # Two unit squares 3 apart: the outer tangents are the point bitangents (1,0)-(3,0) and
    # (1,1)-(3,1) moved out by R, same length; the inner ones cross at the middle, of length
    # sqrt(d^2 - 4R^2), where d is the distance between the vertices.
    m = Map(obstacles=(square(0.0, 0.0), square(3.0, 0.0)))
    env = DiscEnvironment(m, 0.25)
    rc = env.contact_radius
    segs = {
        key(s.start, s.end): s
        for v in range(env.n_vertices)
        for b in env.bitangents_at(v)
        for s in [segment_of(env, v, b.rank)]
    }
    assert key((1.0, -rc), (3.0, -rc)) in segs
    assert key((1.0, 1 + rc), (3.0, 1 + rc)) in segs
    inner = [s for s in segs.values() if abs(s.start[1] - s.end[1]) > 0.1]
    assert len(inner) == 2
    for s in inner:
        mid = ((s.start[0] + s.end[0]) / 2, (s.start[1] + s.end[1]) / 2)
        assert mid == pytest.approx((2.0, 0.5))
        assert s.length == pytest.approx(math.sqrt(5.0 - 4 * rc * rc))
    assert len(env.bitangent_pairs()) == 4


def test_graze_along_a_third_obstacles_offset_splits_the_bitangent() -> None:
    # Three squares in a row: the outer tangent under all of them runs along the middle one's
    # offset edge, at exactly R: a graze, as for points. It splits into 0-1 and 1-2.
    m = Map(obstacles=(square(0.0, 0.0), square(3.0, 0.0), square(6.0, 0.0)))
    for all_pairs in (False, True):  # the pruning already drops it: check the test itself too
        env = DiscEnvironment(m, 0.3, all_pairs=all_pairs)
        rc = env.contact_radius
        segs = {
            key(segment_of(env, v, b.rank).start, segment_of(env, v, b.rank).end)
            for v in range(env.n_vertices)
            for b in env.bitangents_at(v)
        }
        assert key((1.0, -rc), (3.0, -rc)) in segs
        assert key((4.0, -rc), (6.0, -rc)) in segs
        assert key((1.0, -rc), (6.0, -rc)) not in segs
        check_sound(env)


def test_facing_spikes_get_inner_tangents_that_points_lack() -> None:
    # Two thin spikes tip to tip on one axis: the line between the tips runs inside both, so
    # points have no bitangent between them; the inner disc tangents turn by asin(2R/d) = 37
    # degrees, more than the spikes' half angles, and support both (derived in tangents.py).
    left = ((0.0, -0.02), (4.0, 0.0), (0.0, 0.02))
    right = ((5.0, 0.0), (9.0, -0.02), (9.0, 0.02))
    m = Map(obstacles=(left, right))
    tips = {1, 3}
    points = DiscEnvironment(m, 0.0)
    assert all({a, b} != tips for a, b, _ in points.bitangent_pairs())
    env = DiscEnvironment(m, 0.3)
    check_sound(env)
    between = [
        (a, b)
        for a, b, _ in env.bitangent_pairs()
        if {env.touched_vertex(a), env.touched_vertex(b)} == tips
    ]
    assert len(between) == 1  # two inner tangents join the same stations: the shorter is kept
    a, b = between[0]
    rank = next(x.rank for x in env.bitangents_at(a) if x.target == b)
    seg = segment_of(env, a, rank)
    mid = ((seg.start[0] + seg.end[0]) / 2, (seg.start[1] + seg.end[1]) / 2)
    assert mid == pytest.approx((4.5, 0.0))
    assert seg.length == pytest.approx(math.sqrt(1.0 - 4 * env.contact_radius**2))


def test_room_corner_segments_for_discs() -> None:
    # Fig 21: robots starting on a convex corner of the outer boundary reach the obstacles by
    # corner segments, which start at the corner point itself (no roll).
    m = generate("room", obstacles=5, seed=1)
    env = DiscEnvironment(m, 0.4)
    s = env.start_vertex
    assert env.obstacle_of(s) == BOUNDARY and env.is_convex(s)
    out = env.bitangents_at(s)
    assert out and all(b.kind == "corner" for b in out)
    assert all(env.obstacle_of(b.target) >= 0 for b in out)
    for b in out:
        first = env.bitangent_path(s, b.rank)[0]
        assert isinstance(first, Segment) and first.start == env.position(s)
    check_sound(env)
