"""The culled, sparse ray sweep against testing every edge along every ray (brute force).

``VisibilityIndex._sweep`` tests most edges only against the rays inside their angular extent.
With ``_NEAR_EDGES`` raised above the number of edges it takes the brute-force path instead: every
ray against every edge. The two must give the same polygon to the last bit, on lattice maps
(collinear vertices everywhere) as on random ones.
"""

from __future__ import annotations

from functools import cache

import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from circumnav.world.geometry import visibility
from circumnav.world.geometry.environment import GeometricEnvironment, build_environment
from circumnav.world.geometry.visibility import VisibilityIndex, free_region
from circumnav.world.maps.generators import generate


@cache
def _env(kind: str, obstacles: int, seed: int) -> GeometricEnvironment:
    return build_environment(generate(kind, obstacles=obstacles, seed=seed))


def _both(
    env: GeometricEnvironment, point: tuple[float, float], vertex: int | None
) -> tuple[bytes, bytes]:
    index = VisibilityIndex(env.layout)
    fast = shapely.to_wkb(index.polygon(point, vertex=vertex))
    saved = visibility._NEAR_EDGES
    visibility._NEAR_EDGES = 10**9  # every edge in the first (brute-force) pass
    try:
        slow = shapely.to_wkb(index.polygon(point, vertex=vertex))
    finally:
        visibility._NEAR_EDGES = saved
    return fast, slow


MAPS = st.sampled_from(
    [
        ("grid", 36, 0),
        ("grid", 49, 2),
        ("random", 40, 1),
        ("random", 60, 7),
        ("world", 30, 0),
        ("chain", 12, 3),
        ("room", 20, 4),
    ]
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(MAPS, st.integers(min_value=0, max_value=10**6))
def test_sweep_at_a_vertex_equals_every_edge_on_every_ray(
    spec: tuple[str, int, int], pick: int
) -> None:
    env = _env(*spec)
    assert env.layout.edge_endpoints()[0].shape[0] > visibility._NEAR_EDGES  # culling is used
    v = pick % env.n_vertices
    x, y = env.layout.points[v]
    fast, slow = _both(env, (float(x), float(y)), v)
    assert fast == slow


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(MAPS, st.floats(0, 1), st.floats(0, 1))
def test_sweep_at_a_free_point_equals_every_edge_on_every_ray(
    spec: tuple[str, int, int], u: float, w: float
) -> None:
    env = _env(*spec)
    free = free_region(env.layout)
    xmin, ymin, xmax, ymax = free.bounds
    point = (xmin + u * (xmax - xmin), ymin + w * (ymax - ymin))
    assume(free.contains(Point(point)))
    fast, slow = _both(env, point, None)
    assert fast == slow


@pytest.mark.parametrize("kind", ["grid", "random"])
def test_every_vertex_of_a_map(kind: str) -> None:
    env = _env(kind, 25, 5)
    for v in range(env.n_vertices):
        x, y = env.layout.points[v]
        fast, slow = _both(env, (float(x), float(y)), v)
        assert fast == slow, v
