"""Visibility polygons against ray sampling; coverage reaches 1 (Lemma 2 / Theorem 2)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from circumnav.world.geometry.coverage import CoverageTracker
from circumnav.world.geometry.environment import GeometricEnvironment, build_environment
from circumnav.world.geometry.visibility import VisibilityIndex, frame, free_region
from circumnav.world.maps import shapes
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map


def first_hit(walls, x: np.ndarray, d: np.ndarray, far: float) -> float:  # type: ignore[no-untyped-def]
    ray = LineString([tuple(x), tuple(x + d * far)])
    hit = ray.intersection(walls)
    return float(Point(x).distance(hit)) if not hit.is_empty else far


@pytest.mark.parametrize("kind", ["random", "room", "few"])
def test_visibility_matches_ray_sampling(kind: str) -> None:
    m = generate(kind, obstacles=6, seed=11)
    env = build_environment(m)
    free = free_region(env.layout)
    walls = free.boundary
    index = VisibilityIndex(env.layout)
    rng = np.random.default_rng(0)
    xmin, ymin, xmax, ymax = free.bounds
    far = 4 * math.hypot(xmax - xmin, ymax - ymin)
    checked = 0
    while checked < 8:
        x = np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)])
        if not free.contains(Point(x)):
            continue
        checked += 1
        vis = index.polygon((float(x[0]), float(x[1])))
        for a in rng.uniform(0, 2 * math.pi, 20):
            d = np.array([math.cos(a), math.sin(a)])
            assert first_hit(walls, x, d, far) == pytest.approx(
                first_hit(vis.exterior, x, d, far), abs=1e-6
            )


def first_hit_beyond(walls, x: np.ndarray, d: np.ndarray, far: float) -> float:  # type: ignore[no-untyped-def]
    """Distance along the ray to the first wall point that is not ``x`` itself (a vertex)."""
    hit = LineString([tuple(x), tuple(x + d * far)]).intersection(walls)
    parts = getattr(hit, "geoms", [hit])
    dists = [Point(x).distance(g) for g in parts if not g.is_empty]
    return min((t for t in dists if t > 1e-9), default=far)


def check_vertex_rays(env: GeometricEnvironment, vertices: list[int], rays: int, seed: int) -> int:
    """Rays cast from each vertex into free space stop where its visibility polygon ends."""
    free = free_region(env.layout)
    walls = free.boundary
    index = VisibilityIndex(env.layout)
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = free.bounds
    far = 4 * math.hypot(xmax - xmin, ymax - ymin)
    cast = 0
    for v in vertices:
        x = np.array(env.position(v))
        vis = index.polygon((float(x[0]), float(x[1])), vertex=v)
        assert vis.is_valid and vis.area > 0
        for a in rng.uniform(0, 2 * math.pi, rays):
            d = np.array([math.cos(a), math.sin(a)])
            if not free.contains(Point(x + 1e-6 * d)):
                continue  # into the obstacle (or out of the boundary): nothing to see there
            cast += 1
            assert first_hit_beyond(walls, x, d, far) == pytest.approx(
                first_hit_beyond(vis.boundary, x, d, far), abs=1e-6
            ), (v, a)
    return cast


VERTEX_MAPS = [("grid", 16, 2), ("grid", 36, 0), ("random", 8, 11), ("room", 6, 4), ("few", 6, 3)]


@pytest.mark.parametrize(("kind", "obstacles", "seed"), VERTEX_MAPS)
def test_vertex_visibility_matches_ray_sampling(kind: str, obstacles: int, seed: int) -> None:
    """What coverage uses: the visibility polygon of a vertex (the cone of free directions at it,
    collinear lattice vertices on grid maps), against rays cast from that vertex into free space
    and stopped at the first wall beyond it."""
    env = build_environment(generate(kind, obstacles=obstacles, seed=seed))
    rng = np.random.default_rng(seed)
    vertices = rng.choice(env.n_vertices, size=min(12, env.n_vertices), replace=False).tolist()
    assert check_vertex_rays(env, vertices, 24, seed) >= 5 * len(vertices)


@pytest.mark.parametrize("turn", [0.0, 0.3, 1.1, 2.9])
def test_vertex_visibility_past_a_u_mouth_in_line_with_its_arms(turn: float) -> None:
    """Regression: a U's mouth lies on the line of its arms' tops; once rotated, rounding puts
    the far arm's top a hair off the ray from the near arm's tip, which used to stop that ray
    (room-6-4 lost a sliver of about 4% of a vertex's view)."""
    u = shapes.place(shapes.rotate(shapes.you(), turn), 0.0, 0.0, 3.0)
    square = ((6.0, -1.0), (7.0, -1.0), (7.0, 0.0), (6.0, 0.0))
    env = build_environment(Map(obstacles=(tuple(u), square)))
    assert check_vertex_rays(env, list(range(len(u))), 200, 7) > 100 * len(u)


@pytest.mark.parametrize("kind", ["grid", "few", "chain", "random", "world"])
def test_coverage_is_complete_once_every_vertex_is_visited(kind: str) -> None:
    env = build_environment(generate(kind, obstacles=10, seed=1))
    # The geometry itself, without the Theorem 2 short cut.
    tracker = CoverageTracker(env, theorem2=False)
    values = []
    for v in range(env.n_vertices):
        tracker.visit(v)
        if v % 7 == 0:
            values.append(tracker.coverage())
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(values))  # monotone
    assert tracker.coverage() == pytest.approx(1.0, abs=1e-6)
    assert not tracker.everything_seen


@pytest.mark.parametrize("kind", ["grid", "random", "world"])
def test_theorem2_short_cut_agrees_with_the_geometry(kind: str) -> None:
    env = build_environment(generate(kind, obstacles=10, seed=3))
    fast, exact = CoverageTracker(env), CoverageTracker(env, theorem2=False)
    for v in range(env.n_vertices - 1):
        fast.visit(v)
        exact.visit(v)
    # One vertex short: no short cut, the same geometry.
    assert not fast.everything_seen
    assert fast.coverage() == exact.coverage()
    fast.visit(env.n_vertices - 1)
    exact.visit(env.n_vertices - 1)
    assert fast.everything_seen
    assert fast.coverage() == 1.0
    assert exact.coverage() == pytest.approx(1.0, abs=1e-6)
    # With a bounded sensor, Theorem 2 does not apply.
    ranged = CoverageTracker(env, sensor_range=0.5)
    for v in range(env.n_vertices):
        ranged.visit(v)
    assert not ranged.everything_seen and ranged.coverage() < 1.0


def test_sensor_range_limits_coverage() -> None:
    env = build_environment(generate("random", obstacles=4, seed=2))
    tracker = CoverageTracker(env, sensor_range=1.0)
    tracker.visit(env.start_vertex)
    assert 0 < tracker.coverage() <= math.pi * 1.0 / tracker.free_area + 1e-9


def test_frame_is_bbox_grown_by_ten_percent() -> None:
    env = build_environment(generate("grid", obstacles=4, seed=0))
    f = frame(env.layout)
    assert f.min(axis=0).tolist() == pytest.approx([-1 - 0.6, -1 - 0.6])


@pytest.mark.parametrize("seed", [5, 8])
def test_coverage_survives_degenerate_clipping(seed: int) -> None:
    # Regression: these maps, with the vertices visited in a real run's order, made GEOS raise
    # "Invalid number of points in LinearRing" while clipping a visibility polygon.
    from circumnav.deploy.sim import simulate

    metrics = simulate(
        generate("random", obstacles=10, seed=seed), "indistinguishable", 20, seed=seed
    )
    assert metrics["coverage"] == pytest.approx(1.0, abs=1e-6)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from([("grid", 16), ("random", 12), ("world", 10), ("chain", 6), ("room", 8)]),
    st.integers(0, 50),
    st.lists(st.integers(0, 10**6), min_size=1, max_size=25),
)
def test_incremental_coverage_equals_the_union_of_what_was_seen(
    spec: tuple[str, int], seed: int, picks: list[int]
) -> None:
    # Reference, computed independently of the tracker's piecewise bookkeeping: the free area
    # minus the union of every visited vertex's visibility polygon, in one go.
    kind, obstacles = spec
    env = build_environment(generate(kind, obstacles=obstacles, seed=seed))
    tracker = CoverageTracker(env, theorem2=False)
    visited = []
    for i, pick in enumerate(picks):
        v = pick % env.n_vertices
        tracker.visit(v)
        visited.append(v)
        if i % 5 == 4 or i == len(picks) - 1:
            seen = shapely.union_all([tracker.visibility(u) for u in visited])
            expected = seen.intersection(tracker.free).area / tracker.free_area
            assert tracker.coverage() == pytest.approx(expected, rel=1e-9, abs=1e-12)
