"""The frontier planner's vectorised parts against plain implementations on random grids: the
grid-path search (a heap Dijkstra written out cell by cell), the goal choice (the loop over
goals and claims it replaced), the pulled waypoints (the line-by-line loop) and the dilation
(scipy.ndimage's)."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy import ndimage

from circumnav.agents.strategies.frontier.grid import OccupancyGrid
from circumnav.agents.strategies.frontier.planner import (
    _clear,
    _dilate,
    choose,
    distances,
    path_to,
    waypoints,
)

SQRT2 = math.sqrt(2.0)


def plain_distances(ok: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """Dijkstra with a heap over 8-connected ``ok`` cells; a diagonal step needs both cells
    beside it (no corner cutting); the source counts as ``ok``."""
    ok = ok.copy()
    ok[source] = True
    ny, nx = ok.shape
    dist = np.full(ok.shape, np.inf)
    dist[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        d, (i, j) = heapq.heappop(heap)
        if d > dist[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di, dj) == (0, 0) or not (0 <= a < ny and 0 <= b < nx) or not ok[a, b]:
                    continue
                if di and dj and not (ok[i + di, j] and ok[i, j + dj]):
                    continue
                nd = d + (SQRT2 if di and dj else 1.0)
                if nd < dist[a, b]:
                    dist[a, b] = nd
                    heapq.heappush(heap, (nd, (a, b)))
    return dist


def step_cost(a: tuple[int, int], b: tuple[int, int]) -> float:
    return SQRT2 if a[0] != b[0] and a[1] != b[1] else 1.0


grids = st.integers(1, 24).flatmap(
    lambda ny: st.integers(1, 24).flatmap(
        lambda nx: st.tuples(
            hnp.arrays(np.bool_, (ny, nx), elements=st.booleans()),
            st.integers(0, ny - 1),
            st.integers(0, nx - 1),
        )
    )
)


@settings(max_examples=300, deadline=None)
@given(grids, st.floats(0.0, 1.0))
def test_grid_paths_are_those_of_a_plain_dijkstra(case, fill: float) -> None:
    ok, i, j = case
    # Bias some grids towards open space (long paths), others towards walls (many pockets).
    rng = np.random.default_rng(int(ok.sum()) + ok.size)
    ok = ok | (rng.random(ok.shape) < fill)
    dist, pred = distances(ok, (i, j))
    expected = plain_distances(ok, (i, j))
    assert np.array_equal(np.isfinite(dist), np.isfinite(expected))
    finite = np.isfinite(expected)
    assert np.allclose(dist[finite], expected[finite], rtol=0, atol=1e-9)
    # Every reachable cell's path is legal (steps between ok cells, no corner cutting) and
    # costs its distance.
    legal = ok.copy()
    legal[i, j] = True
    for a, b in zip(*np.nonzero(finite), strict=True):
        cells = path_to(pred, (i, j), (int(a), int(b)))
        assert cells[0] == (i, j) and cells[-1] == (a, b)
        cost = 0.0
        for p, q in itertools.pairwise(cells):
            assert max(abs(p[0] - q[0]), abs(p[1] - q[1])) == 1 and legal[q]
            if p[0] != q[0] and p[1] != q[1]:
                assert legal[q[0], p[1]] and legal[p[0], q[1]]
            cost += step_cost(p, q)
        assert math.isclose(cost, dist[a, b], abs_tol=1e-9)


def plain_choose(grid, goals, claims, claim_radius):
    """The goal choice as a loop (the planner's before it was vectorised)."""
    if not goals:
        return None
    longest = max(c for _, c in goals) or 1.0
    best = None
    for cell, cost in goals:
        x, y = grid.centre(*cell)
        utility = 1.0
        for cx, cy in claims:
            utility -= max(0.0, 1.0 - math.hypot(x - cx, y - cy) / claim_radius)
        score = (max(utility, 0.0) - cost / longest, -cost, cell)
        if best is None or score > best[0]:
            best = (score, (cell, cost))
    assert best is not None
    return best[1]


cells = st.tuples(st.integers(0, 30), st.integers(0, 30))
costs = st.one_of(st.sampled_from([0.0, 1.0, 2.0, SQRT2, 1 + SQRT2]), st.floats(0, 60))


@settings(max_examples=400, deadline=None)
@given(
    st.lists(st.tuples(cells, costs), max_size=30),
    st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), max_size=12),
    st.floats(0.5, 8.0),
)
def test_the_goal_choice_is_the_plain_loops(goals, claims, radius: float) -> None:
    grid = OccupancyGrid(0.25, half=16)
    assert choose(grid, goals, claims, radius) == plain_choose(grid, goals, claims, radius)


def plain_waypoints(grid, ok, start, cells, leg):
    """Pull the whole path straight, one line at a time from the far end, then cut it to
    ``leg`` (the planner's before it pulled in batches and stopped at the leg's end)."""
    pts = [grid.centre(i, j) for i, j in cells[1:]]
    if not pts:
        return []
    pulled = []
    here = start
    k = 0
    while k < len(pts):
        far = k
        for m in range(len(pts) - 1, k, -1):
            if _clear(grid, ok, here, pts[m]):
                far = m
                break
        pulled.append(pts[far])
        here = pts[far]
        k = far + 1
    out = []
    left = leg
    here = start
    for p in pulled:
        d = math.dist(here, p)
        if d >= left:
            f = left / d if d > 0 else 1.0
            out.append((here[0] + f * (p[0] - here[0]), here[1] + f * (p[1] - here[1])))
            return out
        out.append(p)
        left -= d
        here = p
    return out


@settings(max_examples=200, deadline=None)
@given(grids, st.floats(0.0, 1.0), st.sampled_from([0.1, 0.25, 1.0]), st.floats(0.5, 40.0))
def test_pulled_paths_are_the_plain_ones(case, fill: float, cell: float, leg: float) -> None:
    ok, i, j = case
    rng = np.random.default_rng(int(ok.sum()) + 7 * ok.size)
    ok = ok | (rng.random(ok.shape) < fill)
    grid = OccupancyGrid(cell, half=1)
    grid.ensure(0.0, 0.0, (ok.shape[1] - 1) * cell, (ok.shape[0] - 1) * cell, margin=0)
    grid.origin = np.array([0.0, 0.0])
    grid.cells = np.zeros(ok.shape, dtype=np.int8)
    dist, pred = distances(ok, (i, j))
    reach = np.argwhere(np.isfinite(dist))
    a, b = (int(v) for v in reach[rng.integers(len(reach))])
    cells = path_to(pred, (i, j), (a, b))
    start = grid.centre(i, j)
    start = (start[0] + rng.uniform(-0.4, 0.4) * cell, start[1] + rng.uniform(-0.4, 0.4) * cell)
    assert waypoints(grid, ok, start, cells, leg) == plain_waypoints(grid, ok, start, cells, leg)


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(np.bool_, hnp.array_shapes(min_dims=2, max_dims=2, max_side=20)), st.booleans())
def test_the_dilation_is_ndimages(mask: np.ndarray, eight: bool) -> None:
    structure = np.ones((3, 3), bool) if eight else ndimage.generate_binary_structure(2, 1)
    expected = ndimage.binary_dilation(mask, structure=structure)
    assert np.array_equal(_dilate(mask, eight), expected)
