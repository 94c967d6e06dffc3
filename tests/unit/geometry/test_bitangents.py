"""Bitangents: known cases, Propositions 1 and 2, and a cross-check against the definition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bitangent_reference import reference_bitangents
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps import shapes
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.maps.validate import validate_map

Ring = list[tuple[float, float]]


def square(x: float, y: float, s: float = 1.0) -> Ring:
    return [(x, y), (x + s, y), (x + s, y + s), (x, y + s)]


def fast_sets(m: Map) -> tuple[set[frozenset], set[frozenset]]:
    env = build_environment(m)
    bit, corner = set(), set()
    for u, w, kind in env.bitangent_pairs():
        key = frozenset({env.position(u), env.position(w)})
        (corner if kind == "corner" else bit).add(key)
    return bit, corner


def check_against_reference(m: Map) -> None:
    fast = fast_sets(m)
    ref = reference_bitangents(
        [list(r) for r in m.obstacles], list(m.boundary) if m.boundary else None
    )
    assert fast[0] == ref[0], (fast[0] ^ ref[0], m)
    assert fast[1] == ref[1], (fast[1] ^ ref[1], m)


# --- known cases ------------------------------------------------------------------------------


def test_two_separated_squares_have_exactly_four_bitangents() -> None:
    env = build_environment(Map(obstacles=(tuple(square(0, 0)), tuple(square(3, 0.5)))))
    assert len(env.bitangent_pairs()) == 4
    env = build_environment(Map(obstacles=(tuple(square(0, 0)), tuple(square(3, 0)))))
    assert len(env.bitangent_pairs()) == 4  # collinear bottom and top edges: still 4


def test_u_shape_has_a_bitangent_across_its_mouth() -> None:
    u = ((0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3))
    env = build_environment(Map(obstacles=(u,)))
    pairs = {frozenset({env.position(a), env.position(b)}) for a, b, _ in env.bitangent_pairs()}
    assert frozenset({(1.0, 3.0), (2.0, 3.0)}) in pairs


def test_grazing_a_third_obstacle_vertex_splits_the_segment() -> None:
    # The triangle's apex touches the line y = 0 through the squares' bottom edges from below:
    # (1,0)-(5,0) grazes it and is no bitangent; it splits into (1,0)-(3,0) and (3,0)-(5,0).
    spike = ((2.5, -2), (3.5, -2), (3, 0))
    m = Map(obstacles=(tuple(square(0, 0)), spike, tuple(square(5, 0))))
    bit, _ = fast_sets(m)
    assert frozenset({(1.0, 0.0), (5.0, 0.0)}) not in bit
    assert frozenset({(1.0, 0.0), (3.0, 0.0)}) in bit
    assert frozenset({(3.0, 0.0), (5.0, 0.0)}) in bit
    check_against_reference(m)


def test_sorted_by_angle_and_rank_back() -> None:
    m = Map(obstacles=(tuple(square(0, 0)), tuple(square(3, 0)), tuple(square(0, 3))))
    env = build_environment(m)
    for v in range(env.n_vertices):
        bs = env.bitangents_at(v)
        assert [b.rank for b in bs] == list(range(len(bs)))
        assert all(0 <= b.angle < 2 * math.pi for b in bs)
        assert [b.angle for b in bs] == sorted(b.angle for b in bs)
        for b in bs:
            back = env.bitangents_at(b.target)[env.rank_back(v, b.target)]
            assert back.target == v and math.isclose(back.length, b.length)


def test_room_corner_segments_reach_inner_obstacles() -> None:
    room = ((-5, -5), (10, -5), (10, 10), (-5, 10))
    m = Map(obstacles=(tuple(square(0, 0)),), boundary=room, start=(BOUNDARY, 0))
    env = build_environment(m)
    kinds = {k for _, _, k in env.bitangent_pairs()}
    assert kinds == {"corner"}
    corner_vertex = env.start_vertex
    assert env.is_convex(corner_vertex)
    assert all(b.kind == "corner" for b in env.bitangents_at(corner_vertex))
    assert env.bitangents_at(corner_vertex)
    check_against_reference(m)


# --- Propositions 1 and 2 ---------------------------------------------------------------------


@st.composite
def triangle(draw: st.DrawFn, cx: float) -> Ring:
    pts = draw(
        st.lists(st.tuples(st.floats(cx - 1, cx + 1), st.floats(-1, 1)), min_size=3, max_size=3)
    )
    (ax, ay), (bx, by), (qx, qy) = pts
    area = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax)
    if abs(area) < 1e-3:
        pts = [(cx - 1, -1), (cx + 1, -1), (cx, 1)]
    return pts


@given(triangle(0.0), triangle(3.0))
@settings(max_examples=60, deadline=None)
def test_proposition_1_two_triangles_have_two_bitangents(a: Ring, b: Ring) -> None:
    """Two separated convex polygons have exactly four common tangents (two separating, two
    not), each touching at one vertex per polygon (a tangent along an edge keeps the shorter
    segment), so exactly four bitangents: Proposition 1's two, and two more."""
    m = Map(obstacles=(tuple(a), tuple(b)))
    env = build_environment(m)
    between = [p for p in env.bitangent_pairs() if env.obstacle_of(p[0]) != env.obstacle_of(p[1])]
    assert len(between) == 4
    assert len(env.bitangent_pairs()) == 4  # a triangle has no bitangent to itself
    check_against_reference(m)


@given(st.integers(0, 2**32 - 1), st.integers(0, 5), st.integers(0, 5))
@settings(max_examples=60, deadline=None)
def test_proposition_2_two_polygons_have_two_bitangents(seed: int, ka: int, kb: int) -> None:
    rng = np.random.default_rng(seed)
    makers = [shapes.ell, shapes.you, shapes.tee, shapes.comb, shapes.square, shapes.bar]
    a = shapes.place(shapes.rotate(makers[ka](), rng.uniform(0, 6.3)), 0, 0, 1.0)
    b = shapes.place(shapes.rotate(makers[kb](), rng.uniform(0, 6.3)), 3.2, rng.uniform(-2, 2), 1.0)
    m = Map(obstacles=(tuple(a), tuple(b)))
    env = build_environment(m)
    between = [p for p in env.bitangent_pairs() if env.obstacle_of(p[0]) != env.obstacle_of(p[1])]
    assert len(between) >= 2
    check_against_reference(m)


# --- cross-check against the brute-force definition -------------------------------------------


@st.composite
def lattice_map(draw: st.DrawFn) -> Map:
    """1-5 integer polygons in 4x4 cells of a 3x3 board: collinearity everywhere."""
    cells = draw(st.lists(st.integers(0, 8), min_size=1, max_size=5, unique=True))
    obstacles = []
    for c in cells:
        ox, oy = 4 * (c % 3), 4 * (c // 3)
        kind = draw(st.sampled_from(["rect", "tri", "ell", "you", "diamond"]))
        if kind == "rect":
            x0 = draw(st.integers(0, 2))
            y0 = draw(st.integers(0, 2))
            x1 = draw(st.integers(x0 + 1, 3))
            y1 = draw(st.integers(y0 + 1, 3))
            ring = square(0, 0)
            ring = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        elif kind == "tri":
            pts = draw(
                st.lists(
                    st.tuples(st.integers(0, 3), st.integers(0, 3)),
                    min_size=3,
                    max_size=3,
                    unique=True,
                )
            )
            (ax, ay), (bx, by), (qx, qy) = pts
            if (bx - ax) * (qy - ay) - (by - ay) * (qx - ax) == 0:
                pts = [(0, 0), (3, 0), (0, 3)]
            ring = pts
        elif kind == "ell":
            ring = [(0, 0), (3, 0), (3, 1), (1, 1), (1, 3), (0, 3)]
        elif kind == "you":
            ring = [(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)]
        else:
            ring = [(1, 0), (2, 1), (1, 2), (0, 1)]
        turns = draw(st.integers(0, 3))
        for _ in range(turns):
            ring = [(3 - y, x) for x, y in ring]
        obstacles.append(tuple((float(x + ox), float(y + oy)) for x, y in ring))
    boundary = None
    if draw(st.booleans()):
        boundary = draw(
            st.sampled_from(
                [
                    ((-1, -1), (12, -1), (12, 12), (-1, 12)),
                    ((-1, -1), (12, -1), (12, 7), (7, 7), (7, 12), (-1, 12)),  # L: reflex corner
                ]
            )
        )
    start = (BOUNDARY, 0) if boundary else (0, 0)
    m = Map(obstacles=tuple(obstacles), boundary=boundary, start=start)
    if boundary is not None:
        # The L-shaped room cuts the top-right cell: drop obstacles that leave it.
        from shapely.geometry import Polygon

        room = Polygon(boundary)
        kept = tuple(o for o in obstacles if room.contains_properly(Polygon(o)))
        m = Map(obstacles=kept, boundary=boundary, start=start)
    validate_map(m)
    return m


@st.composite
def float_map(draw: st.DrawFn) -> Map:
    """1-5 random convex and non-convex polygons, random rotations, in 10x10 cells."""
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(1, 5))
    rng = np.random.default_rng(seed)
    makers = [
        lambda: shapes.random_convex(rng),
        lambda: shapes.random_convex(rng),
        shapes.ell,
        shapes.you,
        shapes.tee,
        shapes.comb,
    ]
    obstacles = []
    for k in range(n):
        shape = makers[int(rng.integers(len(makers)))]()
        shape = shapes.rotate(shape, float(rng.uniform(0, 2 * math.pi)))
        cx = 10 * (k % 3) + float(rng.uniform(-1, 1))
        cy = 10 * (k // 3) + float(rng.uniform(-1, 1))
        obstacles.append(tuple(shapes.place(shape, cx, cy, float(rng.uniform(1.5, 3.0)))))
    boundary = None
    if draw(st.booleans()):
        boundary = ((-6.0, -6.0), (27.0, -5.0), (26.0, 17.0), (10.0, 9.5), (-5.0, 16.0))
        from shapely.geometry import Polygon

        room = Polygon(boundary)
        obstacles = [o for o in obstacles if room.contains_properly(Polygon(o).buffer(1e-6))]
    m = Map(
        obstacles=tuple(obstacles), boundary=boundary, start=(BOUNDARY, 0) if boundary else (0, 0)
    )
    validate_map(m)
    return m


def _rect(x0: float, y0: float, x1: float, y1: float) -> Ring:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


GAPS = [1e-3, 1e-2, 0.05, 0.2]


@st.composite
def pocket_map(draw: st.DrawFn) -> Map:
    """A U (arm thickness t) with something in its pocket, and neighbours a narrow gap away.

    In the pocket: a block filling it but for a gap to both arms and the floor, a small random
    convex polygon, or a post standing in it and sticking out of the mouth. Around it: a wall
    beside an arm (tops in line), a lid over the mouth, a second U upside down above it. Then
    everything is rotated together: a quarter turn (exact), or any angle (rounding). Gaps from
    1e-3 to 0.2 of the U's half-width.
    """
    t = draw(st.sampled_from([0.2, 0.3, 0.45]))
    gap = draw(st.sampled_from(GAPS))
    lo, hi = -1.0 + t, 1.0 - t  # the pocket: lo < x < hi, lo < y (open at the top, y = 1)
    obstacles: list[Ring] = [shapes.you(t)]
    inside = draw(st.sampled_from(["block", "convex", "post", "empty"]))
    top = 1.0  # the highest point so far
    if inside == "block":
        obstacles.append(_rect(lo + gap, lo + gap, hi - gap, lo + gap + 0.3))
    elif inside == "convex":
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        size = draw(st.floats(0.05, (hi - lo) / 2 - 0.02))
        cx = draw(st.floats(lo + size + 0.01, hi - size - 0.01))
        cy = draw(st.floats(lo + size + 0.01, 1.0 + 0.5 * size))
        obstacles.append(shapes.place(shapes.random_convex(rng), cx, cy, size))
        top = max(top, cy + size)
    elif inside == "post":
        w = draw(st.floats(0.02, (hi - lo) / 2 - gap))
        obstacles.append(_rect(-w, lo + gap, w, 1.5))
        top = 1.5
    around = draw(st.sets(st.sampled_from(["wall", "lid", "twin"]), max_size=3))
    if "wall" in around:
        obstacles.append(_rect(1.0 + gap, -1.0, 1.6, 1.0))
    if "lid" in around:
        obstacles.append(_rect(-1.2, top + gap, 1.2, top + gap + 0.2))
        top += gap + 0.2
    if "twin" in around:
        g2 = draw(st.sampled_from(GAPS))
        obstacles.append([(x, 2 * top + g2 - y) for x, y in shapes.you(t)][::-1])
    if draw(st.booleans()):
        turns = draw(st.integers(0, 3))
        obstacles = [shapes.rotate_quarter(o, turns) for o in obstacles]
    else:
        angle = draw(st.floats(0, 2 * math.pi))
        obstacles = [shapes.rotate(o, angle) for o in obstacles]
    scale = draw(st.sampled_from([1.0, 2.5]))
    m = Map(obstacles=tuple(tuple(shapes.place(o, 0.0, 0.0, scale)) for o in obstacles))
    validate_map(m)
    return m


@given(pocket_map())
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_matches_reference_on_pockets_and_narrow_gaps(m: Map) -> None:
    check_against_reference(m)


@given(lattice_map())
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_matches_reference_on_lattice_maps(m: Map) -> None:
    check_against_reference(m)


@given(float_map())
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_matches_reference_on_random_maps(m: Map) -> None:
    check_against_reference(m)


@pytest.mark.parametrize(("kind", "n"), [("grid", 36), ("random", 50), ("few", 10)])
def test_matches_reference_on_the_golden_maps(kind: str, n: int) -> None:
    """The maps whose bitangent sets test_bitangent_golden.py pins (by digest) are right, too:
    670, 1916 and 51 bitangents, every one checked against the definition (about 2 s)."""
    check_against_reference(generate(kind, obstacles=n, seed=0))


def test_matches_reference_on_a_dense_lattice() -> None:
    obstacles = tuple(
        tuple((float(x), float(y)) for x, y in square(3 * i, 3 * j, 1 + (i + j) % 2))
        for i in range(4)
        for j in range(4)
    )
    check_against_reference(Map(obstacles=obstacles))
