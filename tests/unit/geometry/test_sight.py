"""Clear lines of sight (world/geometry/sight.py): the grazing rules by example, and a property
test against an independent reference (tests/helpers/sight_reference.py: GEOS for what is far,
exact rational splitting for what is near) over random maps and placements that hit the
borderline cases on purpose: vertices, points exactly on edges, reflections through vertices
(whose rounding leaves lines that clip a corner by 1e-15), points on the lines of edges."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from circumnav.world.geometry.layout import VertexLayout, build_layout
from circumnav.world.geometry.predicates import orient_exact
from circumnav.world.geometry.sight import NO_EDGE, LineOfSight
from circumnav.world.geometry.visibility import free_region
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from tests.helpers.sight_reference import ReferenceSight

Pt = tuple[float, float]


def square(x: float, y: float, s: float = 1.0) -> tuple[Pt, ...]:
    return ((x, y), (x + s, y), (x + s, y + s), (x, y + s))


TWO = LineOfSight(build_layout([square(0, 0), square(3, 0)], None))
U = ((0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (2.0, 3.0), (2.0, 1.0), (1.0, 1.0), (1.0, 3.0), (0.0, 3.0))
PLUS = (
    (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (3.0, 1.0), (3.0, 2.0), (2.0, 2.0),
    (2.0, 3.0), (1.0, 3.0), (1.0, 2.0), (0.0, 2.0), (0.0, 1.0), (1.0, 1.0),
)  # fmt: skip
ROOM = ((-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (0.0, 1.0), (-5.0, 5.0))


@pytest.mark.parametrize(
    ("a", "b", "clear", "why"),
    [
        ((-1, 0.5), (2, 0.5), False, "crosses the square"),
        ((0, 0), (1, 1), False, "a diagonal runs inside"),
        ((0, 0), (1, 0), True, "along an edge, vertex to vertex"),
        ((-1, 0), (5, 0), True, "along the bottom edges of both squares"),
        ((-1, 1), (2, 1), True, "along the top edge"),
        ((-1, -1), (2, 2), False, "through two corners, across the inside"),
        ((2, 1), (0, -1), True, "grazes corner (1, 0)"),
        ((2, -1), (-1, 2), False, "through corners (1, 0) and (0, 1): the diagonal"),
        ((1, -1), (-1, 1), True, "grazes vertex (0, 0)"),
        ((0.5, 0), (0.5, -1), True, "from inside an edge, away from the square"),
        ((0.5, 0), (0.5, 1), False, "from inside an edge, into the square"),
        ((1, 0.5), (3, 0.5), True, "edge to edge across the gap"),
        ((2, 2), (2, -1), True, "between the squares"),
        ((2, 2), (0.5, 1.5), True, "above the first square"),
        ((2, 2), (0.5, 0.5), False, "into the first square"),
        ((0, 0), (0, 0), True, "a point sees itself"),
    ],
)
def test_the_rule_by_example(a: Pt, b: Pt, clear: bool, why: str) -> None:
    assert TWO.clear(a, b) is clear, why
    assert TWO.clear(b, a) is clear, why  # symmetric
    assert ReferenceSight([square(0, 0), square(3, 0)], None).clear(a, b) is clear, why


def test_reflex_vertex_and_boundary() -> None:
    u = LineOfSight(build_layout([U], None))
    assert u.clear((1.0, 3.0), (2.0, 3.0))  # across the mouth of the U
    assert u.clear((1.0, 1.0), (2.0, 1.0))  # along the bottom of the notch
    assert u.clear((0.5, 3.0), (2.5, 3.0))  # along the tops of both arms, across the mouth
    assert not u.clear((1.0, 2.0), (2.5, 2.0))  # from the notch's side wall into the right arm
    assert not u.clear((1.0, 1.0), (3.0, 3.0))  # from the reflex corner into the arm
    # A plus: its inner corners are reflex, and a chord between two of them runs inside it
    # along the lines of edges (only the reflex-corner rule sees it enter).
    plus = LineOfSight(build_layout([PLUS], None))
    assert not plus.clear((1.0, 1.0), (2.0, 1.0))
    assert not plus.clear((1.0, 1.0), (1.0, 2.0))
    assert not plus.clear((1.0, 1.0), (2.0, 2.0))
    assert plus.clear((0.0, 1.0), (1.0, 1.0))  # along an arm's edge to the corner
    assert plus.clear((1.0, 0.0), (0.0, 1.0))  # across the corner's notch, outside
    room = LineOfSight(build_layout([], ROOM))
    assert room.clear((-4.0, 0.0), (4.0, 0.0))
    assert room.clear((-5.0, 5.0), (5.0, 5.0)) is False  # outside, past the reflex corner
    assert room.clear((-5.0, 5.0), (0.0, 1.0))  # along a boundary edge
    assert room.clear((-2.5, 3.0), (2.5, 3.0)) is False  # leaves the room over (0, 1)
    assert room.clear((-2.5, 1.0), (2.5, 1.0))  # grazes the reflex corner (0, 1) from below


def test_points_walking_an_edge_use_the_edge() -> None:
    """A walking point's float position is off its edge's line by a rounding error; told the
    edge, the test is the one of the exact point on it."""
    tilted = ((0.0, 0.0), (3.0, 1.0), (2.0, 4.0))
    lay = build_layout([tilted], None)
    sight = LineOfSight(lay)
    p, q = np.array(tilted[0]), np.array(tilted[1])
    outside, inside = np.array([2.0, -3.0]), np.array([1.5, 1.5])
    wrong = 0
    for f in np.linspace(0.01, 0.99, 99):
        x = p + f * (q - p)  # the interpolation PointMotion does
        side = orient_exact(*p, *q, *x)
        on = np.array([0])
        for other, want in ((outside, False), (inside, True)):
            got = sight.blocked(x[None], other[None], on, np.array([NO_EDGE]))[0]
            assert got == want, (f, side)
            wrong += int(sight.blocked(x[None], other[None])[0] != want)
    assert wrong > 0  # without the edge, rounding does block some lines (the test means it)


def test_an_edge_end_is_its_vertex() -> None:
    lay = build_layout([square(0, 0)], None)
    sight = LineOfSight(lay)
    # (0, 0) is the start of edge 0 ((0, 0) -> (1, 0)); seen from there, (-1, 0.5) is clear even
    # though it lies on the square's solid side of edge 3's line... and on the free side of edge 0.
    a = np.array([[0.0, 0.0]])
    assert not sight.blocked(a, np.array([[-1.0, 0.5]]), np.array([0]))[0]
    assert not sight.blocked(a, np.array([[0.5, -1.0]]), np.array([0]))[0]
    assert sight.blocked(a, np.array([[0.5, 0.5]]), np.array([0]))[0]


# --- property test against the reference -----------------------------------------------------

KINDS = [("grid", 9), ("random", 8), ("room", 4), ("few", 5), ("chain", 4), ("courtyard", None)]


def _exact_edge_points(lay: VertexLayout) -> list[Pt]:
    """Points exactly on edges: midpoints and quarter points that round onto the line."""
    out = []
    for v in range(lay.n_vertices):
        p, q = lay.points[v], lay.points[lay.nxt[v]]
        for f in (0.25, 0.5, 0.75):
            x = p + f * (q - p)
            if orient_exact(*p, *q, *x) == 0:
                out.append((float(x[0]), float(x[1])))
    return out


def _placements(m: Map, lay: VertexLayout, rng: np.random.Generator) -> list[Pt]:
    free = free_region(lay)
    minx, miny, maxx, maxy = free.bounds
    vertices = [(float(x), float(y)) for x, y in lay.points]
    edges = _exact_edge_points(lay)
    random: list[Pt] = []
    while len(random) < 25:
        p = (float(rng.uniform(minx, maxx)), float(rng.uniform(miny, maxy)))
        if free.covers(Point(p)):
            random.append(p)
    # Grazes on purpose: a point reflected through a vertex (b = 2v - a), and points on the
    # line of an edge beyond its ends; kept when they are free.
    crafted: list[Pt] = []
    for _ in range(25):
        v = vertices[rng.integers(len(vertices))]
        a = (vertices + random)[rng.integers(len(vertices) + len(random))]
        crafted.append((2 * v[0] - a[0], 2 * v[1] - a[1]))
        k = int(rng.integers(lay.n_vertices))
        p, q = lay.points[k], lay.points[lay.nxt[k]]
        crafted.append((float(2 * q[0] - p[0]), float(2 * q[1] - p[1])))
    crafted = [c for c in crafted if free.covers(Point(c))]
    return vertices + edges + random + crafted


def _agree(name: str, n: int | None, map_seed: int, seed: int, pairs: int) -> None:
    m = generate(name, obstacles=n, seed=map_seed) if n else generate(name, seed=map_seed)
    lay = build_layout(m.obstacles, m.boundary)
    sight = LineOfSight(lay)
    ref = ReferenceSight(m.obstacles, m.boundary)
    rng = np.random.default_rng(seed)
    pts = _placements(m, lay, rng)
    ij = rng.integers(0, len(pts), size=(pairs, 2))
    a = np.array([pts[i] for i in ij[:, 0]])
    b = np.array([pts[j] for j in ij[:, 1]])
    got = ~sight.blocked(a, b)
    for k in range(len(a)):
        want = ref.clear((float(a[k, 0]), float(a[k, 1])), (float(b[k, 0]), float(b[k, 1])))
        assert got[k] == want, (name, map_seed, tuple(a[k]), tuple(b[k]), want)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(KINDS),
    map_seed=st.integers(0, 50),
    seed=st.integers(0, 2**32 - 1),
)
def test_clear_lines_agree_with_the_reference(
    kind: tuple[str, int | None], seed: int, map_seed: int
) -> None:
    _agree(*kind, map_seed, seed, pairs=300)


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k[0])
def test_clear_lines_agree_with_the_reference_at_length(kind: tuple[str, int | None]) -> None:
    for i in range(25):  # 25 maps x 400 segments per family: 60,000 in all
        _agree(*kind, map_seed=i, seed=1000 + i, pairs=400)
