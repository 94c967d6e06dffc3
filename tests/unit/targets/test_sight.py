"""Targets are seen only along a clear line of sight (and within range): the segment test of
:mod:`circumnav.world.targets.sight` against point-in-visibility-polygon, an independent
algorithm (the coverage's ray sweep, :mod:`circumnav.world.geometry.visibility`)."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from circumnav.world.geometry.layout import build_layout
from circumnav.world.geometry.visibility import VisibilityIndex
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.targets.placement import allowed_region, place_targets
from circumnav.world.targets.sight import TargetSight

MAPS = {
    "grid": generate("grid", obstacles=9, seed=1),
    "random": generate("random", obstacles=8, seed=2),
    "room": generate("room", obstacles=4, seed=3),
    "chain": generate("chain", obstacles=4, seed=0),
}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(sorted(MAPS)),
    seed=st.integers(0, 10_000),
    vertex=st.integers(0, 10_000),
    sensor_range=st.one_of(st.none(), st.floats(1.0, 20.0)),
)
def test_seen_targets_are_those_in_the_visibility_polygon(
    kind: str, seed: int, vertex: int, sensor_range: float | None
) -> None:
    m = MAPS[kind]
    layout = build_layout(m.obstacles, m.boundary)
    v = vertex % layout.n_vertices
    point = (float(layout.points[v][0]), float(layout.points[v][1]))
    targets = place_targets(m, 12, seed=seed)
    sight = TargetSight(allowed_region(m, 0.0), targets, sensor_range)
    seen = set(sight.visible(point))
    poly = VisibilityIndex(layout).polygon(point, vertex=v, sensor_range=sensor_range)
    boundary = poly.boundary
    for i, (x, y) in enumerate(targets):
        p = Point(x, y)
        # Within float noise of the polygon's edge (or of the range's 256-gon) the two
        # algorithms may differ; everywhere else they must agree.
        assume(boundary.distance(p) > 1e-6)
        if sensor_range is not None:
            assume(abs(np.hypot(x - point[0], y - point[1]) - sensor_range) > 1e-2)
        assert (i in seen) == poly.contains(p), (kind, v, i)


def test_a_target_behind_an_obstacle_is_hidden_and_one_in_front_is_seen() -> None:
    m = Map(
        obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)), ((3, 0), (4, 0), (4, 1), (3, 1))),
        boundary=((-1, -1), (6, -1), (6, 4), (-1, 4)),
    )
    sight = TargetSight(allowed_region(m, 0.0), [(5.0, 0.5), (2.0, 0.5), (0.5, 3.0)])
    assert sight.visible((1.0, 1.0)) == [1, 2]  # (5, .5) is behind the second square
    assert sight.visible((1.0, 0.0)) == [1]  # and (.5, 3) behind the first
    assert sight.visible((4.0, 0.0)) == [0]  # the square itself hides (2, .5) and (.5, 3)
    assert TargetSight(allowed_region(m, 0.0), [(2.0, 0.5)], 0.9).visible((1.0, 0.0)) == []


def test_placement_is_seeded_free_and_keeps_the_clearance() -> None:
    m = MAPS["grid"]
    a = place_targets(m, 20, seed=4, clearance=0.3)
    assert a == place_targets(m, 20, seed=4, clearance=0.3)
    assert a != place_targets(m, 20, seed=5, clearance=0.3)
    obstacles = shapely.union_all([shapely.Polygon(r) for r in m.obstacles])
    for x, y in a:
        assert obstacles.distance(Point(x, y)) >= 0.3 - 1e-9
