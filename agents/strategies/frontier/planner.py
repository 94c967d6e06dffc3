"""Frontier goals on the occupancy grid (Yamauchi), assigned among robots that talk (Burgard
et al.), and the grid paths to them.

* *Traversable* cells are free cells not next to an occupied one (one cell of clearance).
* *Frontier* cells are free cells next to an unknown one; 8-connected frontier cells form a
  frontier, and frontiers of fewer than ``min_frontier`` cells are ignored (sensor noise in a
  real robot; slivers between view polygons here).
* Each frontier's goal is the traversable cell within two cells of it nearest to the robot by
  grid path (Dijkstra over 8-connected traversable cells, no corner cutting).
* Coordination: a frontier's utility starts at 1 and is lowered by every goal a team mate
  announced recently, by ``1 - d / claim_radius`` for one at distance ``d`` (Burgard et al.'s
  reduction of utilities near assigned targets); the robot picks the goal with the highest
  ``utility - cost / longest cost``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from circumnav.agents.strategies.frontier.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class Goal:
    """The chosen frontier goal: its cell, the grid path to it (cells) and its cost."""

    cell: tuple[int, int]
    path: list[tuple[int, int]]
    cost: float


def _dilate(mask: NDArray[np.bool_], eight: bool) -> NDArray[np.bool_]:
    """``mask`` grown by one cell (8- or 4-connected), nothing beyond the border: what
    ``ndimage.binary_dilation`` gives, as a few ORs of shifted slices (several times faster on
    the large, mostly unknown grids of the report's maps)."""
    ny, nx = mask.shape
    pad = np.zeros((ny + 2, nx + 2), dtype=np.bool_)
    pad[1:-1, 1:-1] = mask
    out = mask.copy()
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if (di or dj) and (eight or not (di and dj)):
                out |= pad[1 + di : 1 + di + ny, 1 + dj : 1 + dj + nx]
    return out


def traversable(grid: OccupancyGrid) -> NDArray[np.bool_]:
    """Free cells with one cell of clearance from every occupied cell."""
    near = _dilate(grid.cells == OCCUPIED, eight=True)
    return np.asarray((grid.cells == FREE) & ~near, dtype=np.bool_)


def with_escape(
    grid: OccupancyGrid, ok: NDArray[np.bool_], here: tuple[int, int], reach: int = 2
) -> NDArray[np.bool_]:
    """``ok`` plus the free cells within ``reach`` of ``here``: a robot standing at a wall (it
    starts on a vertex) may leave through cells that lack the clearance."""
    out = ok.copy()
    i, j = here
    i0, j0 = max(0, i - reach), max(0, j - reach)
    win = grid.cells[i0 : i + reach + 1, j0 : j + reach + 1] == FREE
    out[i0 : i0 + win.shape[0], j0 : j0 + win.shape[1]] |= win
    return out


def distances(
    ok: NDArray[np.bool_], source: tuple[int, int]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Grid-path distances (in cells) and predecessors (flat cell indices, -9999 for the source
    and unreached cells) from ``source`` over ``ok`` cells.

    The search runs on the smallest box holding every ``ok`` cell and the source (most of a
    grid is unknown); the answers are for the whole grid (infinite outside the box)."""
    full = ok.shape
    rows = np.flatnonzero(ok.any(axis=1))
    cols = np.flatnonzero(ok.any(axis=0))
    r0 = min(int(rows[0]) if rows.size else source[0], source[0])
    r1 = max(int(rows[-1]) if rows.size else source[0], source[0]) + 1
    c0 = min(int(cols[0]) if cols.size else source[1], source[1])
    c1 = max(int(cols[-1]) if cols.size else source[1], source[1]) + 1
    cells, dist_c, pred_c = _box_search(ok[r0:r1, c0:c1], (source[0] - r0, source[1] - c0))
    at = (cells // (c1 - c0) + r0) * full[1] + (cells % (c1 - c0) + c0)
    dist = np.full(full[0] * full[1], np.inf)
    dist[at] = dist_c
    pred = np.full(full[0] * full[1], -9999, dtype=np.int64)
    pred[at] = np.where(pred_c >= 0, at[np.maximum(pred_c, 0)], -9999)
    return dist.reshape(full), pred.reshape(full)


#: The eight steps in the order of their flat offsets (so each row of the graph is sorted).
_STEPS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
_WEIGHTS = np.array([math.sqrt(2.0) if di and dj else 1.0 for di, dj in _STEPS])
#: Adds up the eight 0/1 bytes of a uint64 into its top byte (a count of the set ones).
_BYTE_SUM = np.uint64(0x0101010101010101)


def _box_search(
    ok: NDArray[np.bool_], source: tuple[int, int]
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int32]]:
    """Dijkstra over the ``ok`` cells of a box, 8-connected without corner cutting: the ``ok``
    cells (flat box indices, row-major), their distances and their predecessors (positions in
    that list, negative for none).

    The graph holds only the ``ok`` cells, numbered in row-major order, and is written in CSR
    form directly from shifted views of the box: a cell's edges are its steps in the order of
    ``_STEPS``, which is the order of their flat indices, so the rows come out sorted and no
    conversion or sort is needed. The numbering and the edge order are those of a graph over the
    whole box whose rows are sorted (what this code built before), so scipy's search visits
    cells in the same order and returns the same distances and predecessors."""
    ny, nx = ok.shape
    ok = ok.copy()
    ok[source] = True
    cells = np.flatnonzero(ok)
    pad = np.zeros((ny + 2, nx + 2), dtype=np.bool_)
    pad[1:-1, 1:-1] = ok
    node = np.full((ny + 2, nx + 2), -1, dtype=np.int32)
    node[1:-1, 1:-1][ok] = np.arange(cells.size, dtype=np.int32)

    def shifted(a: NDArray[Any], di: int, dj: int) -> NDArray[Any]:
        return a[1 + di : 1 + di + ny, 1 + dj : 1 + dj + nx]

    step = np.empty((ny, nx, 8), dtype=np.bool_)  # step[i, j, k]: (i, j) may take step k
    towards = np.empty((ny, nx, 8), dtype=np.int32)  # the node that step leads to
    for k, (di, dj) in enumerate(_STEPS):
        can = step[:, :, k]
        np.logical_and(shifted(pad, di, dj), ok, out=can)
        if di and dj:  # a diagonal step needs both orthogonal neighbours (no corner cutting)
            can &= shifted(pad, di, 0)
            can &= shifted(pad, 0, dj)
        towards[:, :, k] = shifted(node, di, dj)
    counts = (step.view(np.uint64).reshape(-1) * _BYTE_SUM) >> np.uint64(56)
    indptr = np.zeros(cells.size + 1, dtype=np.int32)
    np.cumsum(counts[cells], out=indptr[1:])
    weights = np.broadcast_to(_WEIGHTS, step.shape)[step]
    graph = csr_matrix((weights, towards[step], indptr), shape=(cells.size,) * 2)
    start = int(node[source[0] + 1, source[1] + 1])
    dist, pred = dijkstra(graph, indices=start, return_predecessors=True)
    return cells, dist, pred


def frontier_cells(grid: OccupancyGrid, dead: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
    """Free cells next to an unknown one, except those given up (``dead``)."""
    cells = grid.cells
    unknown_near = _dilate(cells == UNKNOWN, eight=False)
    frontier = (cells == FREE) & unknown_near
    if dead is not None and dead.shape == frontier.shape:
        frontier &= ~dead
    return np.asarray(frontier, dtype=np.bool_)


def frontier_goals(
    grid: OccupancyGrid,
    ok: NDArray[np.bool_],
    dist: NDArray[np.float64],
    min_frontier: int,
    dead: NDArray[np.bool_] | None = None,
    frontier: NDArray[np.bool_] | None = None,
) -> list[tuple[tuple[int, int], float]]:
    """Per frontier, its goal cell and cost (reachable frontiers only); ``frontier`` is
    ``frontier_cells(grid, dead)`` if the caller has it already."""
    if frontier is None:
        frontier = frontier_cells(grid, dead)
    labels, n = ndimage.label(frontier, structure=_EIGHT)
    if n == 0:
        return []
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    keep = sizes >= min_frontier
    keep[0] = False
    labels = np.where(keep[labels], labels, 0)
    near = ndimage.grey_dilation(labels, size=(5, 5))
    cand = ok & np.isfinite(dist) & (near > 0)
    ci, cj = np.nonzero(cand)
    if ci.size == 0:
        return []
    lab = near[ci, cj]
    cost = dist[ci, cj]
    order = np.lexsort((cost, lab))
    _, first = np.unique(lab[order], return_index=True)
    pick = order[first]
    return [((int(ci[k]), int(cj[k])), float(cost[k])) for k in pick]


def choose(
    grid: OccupancyGrid,
    goals: list[tuple[tuple[int, int], float]],
    claims: list[tuple[float, float]],
    claim_radius: float,
) -> tuple[tuple[int, int], float] | None:
    """The goal with the highest utility minus normalised cost (see the module doc)."""
    if not goals:
        return None
    longest = max(c for _, c in goals) or 1.0
    ij = np.array([cell for cell, _ in goals], dtype=np.int64).reshape(-1, 2)
    cost = np.array([c for _, c in goals], dtype=np.float64)
    x = grid.origin[0] + (ij[:, 1] + 0.5) * grid.cell
    y = grid.origin[1] + (ij[:, 0] + 0.5) * grid.cell
    # Claim by claim, as the plain loop subtracted them (the same roundings).
    utility = np.ones(len(goals))
    for cx, cy in claims:
        utility -= np.maximum(0.0, 1.0 - np.hypot(x - cx, y - cy) / claim_radius)
    score = np.maximum(utility, 0.0) - cost / longest
    # The largest (score, -cost, cell), the first of equals: the plain loop's tuple order.
    order = np.lexsort((ij[:, 1], ij[:, 0], -cost, score))
    top = order[-1]
    same = (score == score[top]) & (cost == cost[top]) & (ij == ij[top]).all(axis=1)
    k = int(np.flatnonzero(same)[0])
    return goals[k][0], goals[k][1]


def still_a_goal(frontier: NDArray[np.bool_], cell: tuple[int, int], reach: int = 2) -> bool:
    """A frontier cell is still within ``reach`` cells of ``cell``."""
    i, j = cell
    win = frontier[max(0, i - reach) : i + reach + 1, max(0, j - reach) : j + reach + 1]
    return bool(win.any())


def give_up(dead: NDArray[np.bool_], cell: tuple[int, int], reach: int = 3) -> None:
    """Stop counting the frontier cells around ``cell`` (reached, and it stays a frontier:
    what lies beyond cannot be seen from here, e.g. inside a corner of an obstacle)."""
    i, j = cell
    dead[max(0, i - reach) : i + reach + 1, max(0, j - reach) : j + reach + 1] = True


def path_to(
    pred: NDArray[np.int64], source: tuple[int, int], goal: tuple[int, int]
) -> list[tuple[int, int]]:
    """The cells from ``source`` to ``goal`` along the predecessors."""
    nx = pred.shape[1]
    out = [goal]
    s = source[0] * nx + source[1]
    k = goal[0] * nx + goal[1]
    while k != s:
        k = int(pred.flat[k])
        if k < 0:
            return []
        out.append((k // nx, k % nx))
    return out[::-1]


def waypoints(
    grid: OccupancyGrid,
    ok: NDArray[np.bool_],
    start: tuple[float, float],
    cells: list[tuple[int, int]],
    leg: float,
) -> list[tuple[float, float]]:
    """The path's cell centres pulled straight where the grid allows, cut to ``leg`` long.

    From each point the path is pulled to its farthest centre in a straight line over ``ok``
    cells; pulling stops once the leg is used up (what lies beyond would be cut off)."""
    pts = [grid.centre(i, j) for i, j in cells[1:]]
    if not pts:
        return []
    out: list[tuple[float, float]] = []
    left = leg
    here = start
    k = 0
    while k < len(pts):
        far = _farthest_clear(grid, ok, here, pts, k)
        p = pts[far]
        d = math.dist(here, p)
        if d >= left:
            f = left / d if d > 0 else 1.0
            out.append((here[0] + f * (p[0] - here[0]), here[1] + f * (p[1] - here[1])))
            return out
        out.append(p)
        left -= d
        here = p
        k = far + 1
    return out


#: Straight lines tested at once when pulling a path (from the far end back).
_BATCH = 32


def _farthest_clear(
    grid: OccupancyGrid,
    ok: NDArray[np.bool_],
    a: tuple[float, float],
    pts: list[tuple[float, float]],
    k: int,
) -> int:
    """The largest ``m > k`` with a clear line from ``a`` to ``pts[m]``, else ``k``.

    The lines are tested a batch at a time, all samples of a batch in one array: each line is
    sampled every third of a cell, at ``np.linspace(0, 1, n)[1:]`` of the way (the same points
    as a line tested alone)."""
    ax, ay = a
    for hi in range(len(pts), k + 1, -_BATCH):
        m = np.arange(max(k + 1, hi - _BATCH), hi)
        b = np.array([pts[i] for i in m.tolist()], dtype=np.float64).reshape(-1, 2)
        n = np.array([max(2, math.ceil(math.dist(a, pts[i]) / (grid.cell / 3)) + 1) for i in m])
        line = np.repeat(np.arange(m.size), n - 1)
        first = np.cumsum(n - 1) - (n - 1)
        step = np.arange(line.size) - first[line] + 1  # 1 .. n - 1 along each line
        div = (n - 1)[line].astype(np.float64)
        t = step * (1.0 / div)
        t[step == n[line] - 1] = 1.0  # linspace ends exactly at the stop
        x = ax + t * (b[line, 0] - ax)
        y = ay + t * (b[line, 1] - ay)
        j = np.floor((x - grid.origin[0]) / grid.cell).astype(int)
        i = np.floor((y - grid.origin[1]) / grid.cell).astype(int)
        inside = (i >= 0) & (j >= 0) & (i < ok.shape[0]) & (j < ok.shape[1])
        good = inside.copy()
        good[inside] = ok[i[inside], j[inside]]
        blocked = np.bincount(line[~good], minlength=m.size) > 0
        clear = np.flatnonzero(~blocked)
        if clear.size:
            return int(m[clear[-1]])
    return k


def _clear(
    grid: OccupancyGrid, ok: NDArray[np.bool_], a: tuple[float, float], b: tuple[float, float]
) -> bool:
    """A straight line from ``a`` to ``b`` crosses only ``ok`` cells (sampled every third of a
    cell; the plain form of :func:`_farthest_clear`)."""
    n = max(2, math.ceil(math.dist(a, b) / (grid.cell / 3)) + 1)
    t = np.linspace(0.0, 1.0, n)[1:, None]
    pts = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
    j = np.floor((pts[:, 0] - grid.origin[0]) / grid.cell).astype(int)
    i = np.floor((pts[:, 1] - grid.origin[1]) / grid.cell).astype(int)
    inside = (i >= 0) & (j >= 0) & (i < ok.shape[0]) & (j < ok.shape[1])
    return bool(inside.all() and ok[i, j].all())
