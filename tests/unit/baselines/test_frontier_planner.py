"""The frontier planner's vectorised parts against plain implementations on random grids: the
grid-path search (a heap Dijkstra written out cell by cell) and the goal choice (the loop over
goals and claims it replaced)."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from circumnav.agents.strategies.frontier.grid import OccupancyGrid
from circumnav.agents.strategies.frontier.planner import choose, distances, path_to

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
