"""The disc tick's shortcuts give the answers of the full computations (world/motion/disc/).

``Walls.sight`` and ``Walls.reflex_near`` test only the wall edges whose bounding box meets the
sight line's: checked equal, bit for bit, to the plain test of every edge. ``clearance_floor``
is checked below the distance shapely measures (an independent implementation). ``Nearby``
(everyone's neighbours at once) is checked equal to ``neighbours_of`` one body at a time, and
``resolve``'s wall shortcut equal to the full wall test, and ``blockers``' axis prefilter to
``swept_apart`` on every body.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.world.geometry.layout import build_layout
from circumnav.world.maps.generators import generate
from circumnav.world.motion.disc.bodies import Body
from circumnav.world.motion.disc.give_way import BLOCKS, blockers
from circumnav.world.motion.disc.resolve import SLACK, Proposal, _clear, swept_apart
from circumnav.world.motion.disc.sensing import Nearby, neighbours_of
from circumnav.world.motion.disc.walls import Walls, segments_cross


def _walls(kind: str, n: int, seed: int) -> Walls:
    m = generate(kind, obstacles=n, seed=seed)
    return Walls(build_layout(m.obstacles, m.boundary))


MAPS = [_walls("grid", 16, 0), _walls("random", 12, 3), _walls("courtyard", 4, 1)]
unit = st.floats(0.0, 1.0, allow_nan=False)
angle = st.tuples(st.integers(-1800, 1800), st.floats(0.0, 1.0)).map(
    lambda t: (t[0] + 0.5 * t[1]) * math.pi / 1800.0
)


def _at(w: Walls, u: float, v: float, pad: float = 1.0) -> tuple[float, float]:
    lo, hi = w.p.min(axis=0) - pad, w.p.max(axis=0) + pad
    return (float(lo[0] + u * (hi[0] - lo[0])), float(lo[1] + v * (hi[1] - lo[1])))


def _vertex_or_point(w: Walls, k: int, u: float, v: float) -> tuple[float, float]:
    """A wall vertex (sight lines through corners are the hard cases) or a random point."""
    if k % 3 == 0:
        p = w.p[k % len(w.p)]
        return (float(p[0]), float(p[1]))
    return _at(w, u, v)


@given(
    st.sampled_from(range(len(MAPS))),
    st.lists(st.tuples(st.integers(0, 10_000), unit, unit, unit, unit), min_size=1, max_size=8),
)
@settings(max_examples=300, deadline=None)
def test_sight_is_the_test_of_every_edge(which, lines):
    w = MAPS[which]
    a = np.array([_vertex_or_point(w, k, u, v) for k, u, v, _, _ in lines])
    b = np.array([_at(w, x, y) for _, _, _, x, y in lines])
    want = ~segments_cross(a, b, w.p, w.q).any(axis=1)
    assert w.sight(a, b).tolist() == want.tolist()


def _reflex_reference(w: Walls, x: tuple[float, float], radius: float) -> list[int]:
    idx = sorted(w._tree.query_ball_point(x, radius)) if w._tree is not None else []
    keep = []
    for k in idx:
        v = int(w.reflex_ids[k])
        mask = np.ones(len(w.p), dtype=bool)
        mask[v] = mask[int(w.prv[v])] = False
        src = np.asarray([x], dtype=np.float64)
        if not segments_cross(src, w.reflex_points[k][None, :], w.p[mask], w.q[mask]).any():
            keep.append(v)
    return keep


@given(st.sampled_from(range(len(MAPS))), unit, unit, st.floats(0.1, 6.0))
@settings(max_examples=300, deadline=None)
def test_reflex_near_is_the_test_of_every_edge(which, u, v, radius):
    w = MAPS[which]
    x = _at(w, u, v)
    assert w.reflex_near(x, radius) == _reflex_reference(w, x, radius)


@given(st.sampled_from(range(len(MAPS))), unit, unit)
@settings(max_examples=500, deadline=None)
def test_clearance_floor_is_below_the_distance_to_the_walls(which, u, v):
    w = MAPS[which]
    x = _at(w, u, v, pad=3.0)
    edges = shapely.MultiLineString([[tuple(p), tuple(q)] for p, q in zip(w.p, w.q, strict=True)])
    true = shapely.Point(x).distance(edges)
    floor = w.clearance_floor(x)
    assert floor <= true
    assert floor <= float(w.clearance(np.array([x]))[0])
    if math.isfinite(floor):  # inside the grid: a useful bound, within a cell's diagonal
        assert floor >= true - 0.5


def _bodies(w: Walls, spots: list[tuple[float, float]]) -> dict[int, Body]:
    return {i: Body(i, *_at(w, u, v)) for i, (u, v) in enumerate(spots)}


@given(
    st.sampled_from(range(len(MAPS))),
    st.lists(st.tuples(unit, unit), min_size=2, max_size=30),
    st.lists(st.tuples(st.integers(0, 29), st.floats(0.5, 8.0)), min_size=1, max_size=10),
)
@settings(max_examples=200, deadline=None)
def test_nearby_is_neighbours_of_each_body(which, spots, asks):
    w = MAPS[which]
    bodies = _bodies(w, spots)
    for k, attention in asks:
        bodies[k % len(bodies)].attention = attention
    asked = sorted({bodies[k % len(bodies)].rid for k, _ in asks})
    nearby = Nearby(w)
    for shift in (0.0, 0.7):
        for b in bodies.values():
            b.x += shift
        ids = sorted(bodies)
        pos = np.array([bodies[i].pos for i in ids])
        want = {i: neighbours_of(bodies[i], ids, pos, bodies[i].attention, w) for i in asked}
        nearby.moved()
        nearby.prepare([bodies[i] for i in asked[: len(asked) // 2]], bodies)
        for i in asked:
            assert nearby.of(bodies[i], bodies) == want[i]


def _walls_clear_reference(start, end, radius: float, w: Walls) -> bool:
    """resolve's wall test as it was, computed in full."""
    a, b = np.array([start]), np.array([end])
    c0 = float(w.clearance(a)[0])
    return not float(w.segment_clearance(a, b)[0]) < min(radius, c0) * (1.0 - SLACK)


@given(
    st.sampled_from(range(len(MAPS))),
    st.integers(0, 10_000),
    unit,
    angle,
    angle,
    st.one_of(st.just(0.0), st.floats(1e-6, 0.3)),
    st.floats(0.05, 0.4),
)
@settings(max_examples=1000, deadline=None)
def test_resolve_wall_shortcut_changes_nothing(which, k, gap, heading, course, length, radius):
    w = MAPS[which]
    # Starts just over R from a wall corner, where the shortcut must not pass a sweep that
    # comes closer than R, moving up to 0.3 in any direction. (Angles on a grid of 0.1 degree
    # plus a bounded offset, lengths 0 or at least 1e-6: hypothesis found starts and sweeps
    # 1e-214 and 1e-313 off the line of a far edge, where the full test's orientation products
    # underflow to 0 and it reports the far edge crossed, a rounding accident the shortcut does
    # not repeat.)
    c = w.p[k % len(w.p)]
    start = (
        float(c[0]) + (radius + 0.3 * gap) * math.cos(heading),
        float(c[1]) + (radius + 0.3 * gap) * math.sin(heading),
    )
    end = (start[0] + length * math.cos(course), start[1] + length * math.sin(course))
    pr = Proposal(0, start, lambda f: end, length, True)
    got = _clear(pr, end, [], {}, 2.0 * radius, radius, w, {})
    assert got == _walls_clear_reference(start, end, radius, w)


@given(
    st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    st.lists(st.tuples(st.floats(-4, 4), st.floats(-4, 4)), max_size=30),
    st.floats(0.05, 0.5),
)
@settings(max_examples=500, deadline=None)
def test_blockers_are_those_swept_apart_finds(start, way, spots, radius):
    standing = [Body(i, x, y) for i, (x, y) in enumerate(spots)]
    want = [b for b in standing if not swept_apart(start, way, b.pos, b.pos, BLOCKS * radius)]
    assert blockers(start, way, standing, radius) == sorted(want, key=lambda b: b.rid)
