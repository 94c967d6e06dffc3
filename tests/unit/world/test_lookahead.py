"""The fast lookahead test (distinct vertices, blockers in chunks) gives exactly the plain
pairwise answer."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.world.clock.lookahead import (
    METRIC_CHUNK,
    PREFILTER,
    StraightLineBound,
    releasable,
    releasable_metric,
)


def pairwise(times: np.ndarray, vertices: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Brute force, one pair at a time: j is blocked by any earlier i that reaches it in time."""
    k = len(times)
    ok = np.ones(k, dtype=bool)
    for j in range(k):
        for i in range(k):
            if times[i] < times[j] and times[i] + dist[vertices[i], vertices[j]] <= times[j]:
                ok[j] = False
                break
    return ok


@st.composite
def events(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = draw(st.integers(1, 30))
    # Mostly more events than the first stage tests, so that the second stage has work.
    k = draw(st.one_of(st.integers(0, PREFILTER), st.integers(PREFILTER + 1, 5 * PREFILTER)))
    # Coarse values make ties in time and exact reach == time cases common; times spread less
    # than the distances, so that the first stage leaves survivors for the second.
    raw = draw(st.lists(st.integers(1, 12), min_size=n * n, max_size=n * n))
    dist = np.asarray(raw, dtype=np.float32).reshape(n, n) / 4
    if draw(st.integers(0, 9)):  # a real bound's d(v, v) is 0; the rare other case too
        np.fill_diagonal(dist, 0.0)
    times = np.sort(np.asarray(draw(st.lists(st.integers(0, 8), min_size=k, max_size=k))) / 4)
    # Few vertices now and then: many events share one, as robots crowd a rendezvous.
    top = draw(st.sampled_from([n - 1, min(n - 1, 2)]))
    verts = np.asarray(draw(st.lists(st.integers(0, top), min_size=k, max_size=k)), dtype=np.int64)
    return times.astype(np.float64), verts, dist


@settings(max_examples=400, deadline=None)
@given(events())
def test_two_stage_equals_pairwise(case: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    times, verts, dist = case
    got = releasable(times, verts, dist)
    assert got.dtype == np.bool_
    assert got.tolist() == pairwise(times, verts, dist).tolist()
    if len(times):
        assert got[0]  # the earliest event is always released


@st.composite
def straight_line_events(
    draw: st.DrawFn,
) -> tuple[np.ndarray, np.ndarray, StraightLineBound, np.ndarray]:
    """Events on vertices with coordinates, many of them exactly on the reach boundary (and
    one ulp either side), where a rounding difference in the distance would show."""
    n = draw(st.integers(1, 25))
    cells = st.tuples(st.integers(0, 20), st.integers(0, 20))
    coords = draw(st.lists(cells, min_size=n, max_size=n, unique=True))
    xy = np.asarray(coords, dtype=np.float64) * draw(st.sampled_from([1.0, 0.1, 3.7, 1e4]))
    bound = StraightLineBound(xy, draw(st.sampled_from([1.0, 0.3, 2.5])))
    x, y = bound._dist.x, bound._dist.y
    # The plain straight-line matrix, pair by pair, as the bound defines it.
    dist = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    k = draw(st.integers(0, 40))
    verts = np.asarray(draw(st.lists(st.integers(0, n - 1), min_size=k, max_size=k)))
    times = np.asarray(draw(st.lists(st.integers(0, 40), min_size=k, max_size=k)), float) / 4
    times *= float(xy.max(initial=1.0)) / 20
    for j in range(k):
        if j and draw(st.booleans()):  # on the boundary of an earlier event's reach
            i = draw(st.integers(0, j - 1))
            edge = times[i] + dist[verts[i], verts[j]]
            times[j] = draw(
                st.sampled_from([edge, np.nextafter(edge, 0), np.nextafter(edge, 2 * edge + 1)])
            )
    order = np.argsort(times, kind="stable")
    return times[order], verts[order].astype(np.int64), bound, dist


@settings(max_examples=600, deadline=None)
@given(straight_line_events())
def test_straight_line_bound_equals_pairwise(
    case: tuple[np.ndarray, np.ndarray, StraightLineBound, np.ndarray],
) -> None:
    times, verts, bound, dist = case
    got = bound.releasable(times, verts)
    assert got.tolist() == pairwise(times, verts, dist).tolist()


@st.composite
def metric_chains(
    draw: st.DrawFn,
) -> tuple[np.ndarray, np.ndarray, StraightLineBound, np.ndarray]:
    """Enough events for several chunks of the transitive test, on few collinear-prone grid
    points, with times built as chains of exact reaches (one ulp either side now and then):
    where rounding may break the triangle inequality that the transitive test relies on."""
    n = draw(st.integers(2, 12))
    cells = st.tuples(st.integers(0, 6), st.integers(0, 6))
    coords = draw(st.lists(cells, min_size=n, max_size=n, unique=True))
    xy = np.asarray(coords, dtype=np.float64) * draw(st.sampled_from([1.0, 0.1, 3.7, 1e3]))
    bound = StraightLineBound(xy, draw(st.sampled_from([1.0, 0.3])))
    x, y = bound._dist.x, bound._dist.y
    dist = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    k = draw(st.integers(METRIC_CHUNK, 6 * METRIC_CHUNK))
    verts = draw(st.lists(st.integers(0, n - 1), min_size=k, max_size=k))
    times = [float(draw(st.integers(0, 3))) * float(xy.max(initial=1.0)) / 7]
    for j in range(1, k):
        i = draw(st.integers(0, j - 1))
        edge = times[i] + dist[verts[i], verts[j]]
        nudge = draw(st.sampled_from([0, 0, 0, -1, 1, 2]))
        if nudge == 2:  # not on a boundary: somewhere later
            edge += float(draw(st.integers(0, 3))) * float(xy.max(initial=1.0)) / 7
        elif nudge:
            edge = float(np.nextafter(edge, edge + nudge * (abs(edge) + 1.0)))
        times.append(edge)
    t = np.asarray(times)
    order = np.argsort(t, kind="stable")
    return t[order], np.asarray(verts, dtype=np.int64)[order], bound, dist


@settings(max_examples=400, deadline=None)
@given(metric_chains())
def test_transitive_test_equals_pairwise_on_chains(
    case: tuple[np.ndarray, np.ndarray, StraightLineBound, np.ndarray],
) -> None:
    times, verts, bound, dist = case
    got = releasable_metric(times, verts, bound._dist)
    assert got.tolist() == pairwise(times, verts, dist).tolist()


def test_transitive_test_survives_rounding_that_breaks_the_triangle_inequality() -> None:
    """Three collinear events f -> i -> j, each exactly on the previous one's reach boundary,
    where the rounded distances make f miss j by an ulp although i (blocked by f) blocks j: the
    transitive test must still find j blocked (the doubt path)."""
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(2000):
        a = rng.integers(0, 7, 2)
        step = rng.integers(-3, 4, 2)
        if not step.any():
            continue
        far = (500, 500)  # where the padding stands: out of reach of the three
        line = [a, a + step, a + int(rng.integers(2, 4)) * step]
        xy = np.array([*line, far], dtype=np.float64)
        bound = StraightLineBound(xy * rng.choice([0.1, 3.7, 1e3]), float(rng.choice([1.0, 0.3])))
        x, y = bound._dist.x, bound._dist.y
        dist = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
        tf = float(rng.integers(0, 4))
        ti = tf + dist[0, 1]
        tj = ti + dist[1, 2]
        if tf + dist[0, 2] <= tj:
            continue  # rounding kept the triangle inequality here
        found += 1
        # Padding tied with f, far away, so that f and i fill the first chunk and j comes in
        # the next one: only f (released) is then tested against j, and it misses by an ulp.
        pad = METRIC_CHUNK - 2
        times = np.array([*([tf] * pad), tf, ti, tj])
        verts = np.array([*([3] * pad), 0, 1, 2], dtype=np.int64)
        got = releasable_metric(times, verts, bound._dist)
        assert got.tolist() == pairwise(times, verts, dist).tolist()
        assert not got[-1]
    assert found > 20  # the case this test is about did occur
