"""Where a disc robot stands while it waits: a clearance grid and the line formation's slots.

A robot that stops for a while at a vertex (it waits or finishes) steps off the boundary so that
robots circumnavigating the obstacle can pass and the vertex stays free for arrivals (Sec 6.3
item 3, docs/algorithms.md). Its *slot* is the free spot nearest the station, measured along
free space, that keeps a lane of one diameter between it and the walls and one gap between it
and every other standing robot; the walk there follows free space.

The grid: cells of ``R / 2`` over the map (grown by room for the crowd), each with its distance
to the nearest wall (scipy's exact Euclidean distance transform of the rasterised obstacles, so
within half a cell). Slots are searched breadth-first from the station over cells a disc can
stand on; in a corridor that gives a line along the corridor, in the open a tight cluster.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt
from shapely.geometry import Polygon

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.layout import VertexLayout
from circumnav.world.motion.disc.walls import Walls, point_segment_distance

Point = tuple[float, float]

#: Cells of the grid at most (the cell grows beyond R / 2 on very large maps).
MAX_CELLS = 400_000
#: Cells a slot search may visit before giving up.
MAX_VISITS = 60_000
#: ... when it also asks for sight of the whole team, which may be impossible (mates on two
#: sides of a corner): then the search settles for sight of the station.
TEAM_SIGHT_VISITS = 4_000


#: Segments (starts (n, 2), ends (n, 2)) that robots walk to leave their slots.
Lanes = tuple[NDArray[np.float64], NDArray[np.float64]]


def _off_lanes(p: Point, lanes: Lanes | None, gap: float) -> bool:
    """``p`` is at least ``gap`` from every lane segment: a robot standing there leaves the
    walks of the others free (a real team does not park in someone's way out)."""
    if lanes is None or len(lanes[0]) == 0:
        return True
    d = point_segment_distance(np.asarray([p], dtype=np.float64), lanes[0], lanes[1])
    return bool(d.min() >= gap)


class NoRoom(Exception):
    """No slot is free near a station (the map is too crowded for the team)."""


class SlotField:
    """Clearance grid and slot search for discs of radius ``radius``.

    ``gap``: free space left between a standing robot and others (and, beyond one diameter,
    the walls); ``robots`` sizes the margin around maps without an outer boundary.
    """

    def __init__(self, layout: VertexLayout, radius: float, gap: float, robots: int):
        self.radius = radius
        self.gap = gap
        pts = layout.points
        lo = pts.min(axis=0)
        hi = pts.max(axis=0)
        size = float(max(hi[0] - lo[0], hi[1] - lo[1], 1.0))
        pitch = 2.0 * radius + gap
        margin = 0.1 * size + pitch * (2.0 + math.sqrt(robots))
        if layout.has_boundary:
            margin = 2.0 * radius
        lo = lo - margin
        hi = hi + margin
        cell = radius / 2.0
        while ((hi[0] - lo[0]) / cell + 1) * ((hi[1] - lo[1]) / cell + 1) > MAX_CELLS:
            cell *= 1.25
        self.cell = cell
        self.origin = (float(lo[0]), float(lo[1]))
        nx = math.ceil((hi[0] - lo[0]) / cell) + 1
        ny = math.ceil((hi[1] - lo[1]) / cell) + 1
        self.shape = (nx, ny)
        xs = lo[0] + cell * np.arange(nx)
        ys = lo[1] + cell * np.arange(ny)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        solid = np.zeros((nx, ny), dtype=bool)
        for o in range(layout.n_obstacles):
            ring = pts[list(layout.polygon_vertices(o))]
            solid |= shapely.contains_xy(Polygon(ring), gx, gy)
        if layout.has_boundary:
            ring = pts[list(layout.polygon_vertices(BOUNDARY))]
            solid |= ~shapely.contains_xy(Polygon(ring), gx, gy)
        # Distance from each free cell to the nearest solid cell, less half a cell: a lower
        # bound (within a cell) of the distance to the walls.
        if solid.any():
            dist = distance_transform_edt(~solid) * cell - 0.5 * cell
        else:
            dist = np.full((nx, ny), np.inf)
        self.clear = np.where(solid, -1.0, dist)
        self.walls = Walls(layout)

    # ------------------------------------------------------------------ cells

    def cell_of(self, p: Point) -> tuple[int, int]:
        i = round((p[0] - self.origin[0]) / self.cell)
        j = round((p[1] - self.origin[1]) / self.cell)
        return min(max(i, 0), self.shape[0] - 1), min(max(j, 0), self.shape[1] - 1)

    def centre(self, c: tuple[int, int]) -> Point:
        return (self.origin[0] + c[0] * self.cell, self.origin[1] + c[1] * self.cell)

    def clear_line(
        self, a: Point, b: Point, need: float, bodies: NDArray[np.float64] | None = None
    ) -> bool:
        """The segment ``a -> b`` keeps R from the walls, exactly, and every grid sample along it
        has at least ``need`` clearance (and keeps a diameter from ``bodies``). The exact test
        matters at the ends: a station is exactly R from its corner, closer than the grid can
        tell, and a walk that arrives at it at a slant cut the corner."""
        ends = (np.array([a], dtype=np.float64), np.array([b], dtype=np.float64))
        if float(self.walls.segment_clearance(*ends)[0]) < self.radius * (1.0 - 1e-9):
            return False
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        n = max(1, math.ceil(length / (0.5 * self.cell)))
        for k in range(1, n):
            f = k / n
            p = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
            if self.clear[self.cell_of(p)] < need and not self._near_end(p, a, b):
                return False
            if bodies is not None and not self._apart(p, bodies, 2.0 * self.radius):
                return False
        return True

    def _near_end(self, p: Point, a: Point, b: Point) -> bool:
        # Within a cell of an end the grid cannot tell; the exact wall test above decides.
        return min(math.dist(p, a), math.dist(p, b)) <= 2.0 * self.cell

    # ------------------------------------------------------------------ slots

    def find_slot(
        self,
        station: Point,
        normal: Point,
        taken: Iterable[Point],
        *,
        start: Point | None = None,
        avoid: Iterable[Point] = (),
        relaxed: bool = False,
        lanes: Lanes | None = None,
        see: NDArray[np.float64] | None = None,
        through: Iterable[Point] = (),
        budget: int = MAX_VISITS,
    ) -> tuple[Point, list[Point]]:
        """The nearest free slot from ``station`` and the walk there (station excluded).

        ``normal``: the outward direction at the station (the search starts just off the
        boundary that way). ``taken``: centres of standing robots and reserved slots.
        ``start``/``avoid``: plan from this point, round these bodies too (a blocked walk
        planned again). ``relaxed``: a spot just out of the boundary lane, touching others,
        when no proper slot is free. ``lanes``: segments (starts, ends) other robots will walk
        to leave their slots; a slot keeps a pitch from them (ignored when ``relaxed``).
        ``see``: points a slot must have a clear line to (the station and the team waiting
        there: the line-of-sight radio reaches only along such lines). ``through``: bodies
        the walk may pass (they step aside for it) but a slot keeps a pitch from. ``budget``:
        cells visited at most.
        Raises :class:`NoRoom` when no slot is found.
        """
        r = self.radius
        pitch = 2.0 * r + self.gap
        stand = 3.0 * r + 0.5 * self.gap  # a lane of one diameter to the walls, plus half a gap
        if relaxed:  # boxed in: any spot just out of the followers' lane will do
            pitch, stand = 2.0 * r, 3.0 * r
        walk = r + 0.5 * self.cell
        others = np.asarray(list(taken), dtype=np.float64).reshape(-1, 2)
        # Bodies the walk must pass (moving ones too, when a blocked walk is planned again).
        passing = np.vstack([others, np.asarray(list(avoid), dtype=np.float64).reshape(-1, 2)])
        apart = np.vstack([passing, np.asarray(list(through), dtype=np.float64).reshape(-1, 2)])
        seed = self._seed(station, normal, walk) if start is None else self.cell_of(start)
        origin = station if start is None else start
        if seed is None:
            raise NoRoom("no free cell next to the station")
        parent: dict[tuple[int, int], tuple[int, int] | None] = {seed: None}
        queue = deque([seed])
        visits = 0
        blocked = self._blocked(passing, 2.0 * r)
        # The cells that pass the cheap tests wait, in the order they are visited, to be
        # tested against the bodies, the lanes and the sight lines in batches: the first of a
        # batch that passes is the answer the search one cell at a time gives (the search
        # goes on meanwhile, which sets no parent of a cell visited before).
        batch: list[tuple[int, int]] = []
        size = 8
        while queue and visits < budget:
            c = queue.popleft()
            visits += 1
            p = self.centre(c)
            away = math.hypot(p[0] - station[0], p[1] - station[1]) >= pitch + r
            if self.clear[c] >= stand and away:
                batch.append(c)
            if len(batch) >= size:
                found = self._first_slot(batch, apart, pitch, None if relaxed else lanes, see)
                if found is not None:
                    return self.centre(found), self._walk(origin, found, parent, walk, passing)
                batch, size = [], min(2 * size, 256)
            for n in self._open_neighbours(c, parent, walk):
                if n not in blocked:
                    parent[n] = c
                    queue.append(n)
        found = self._first_slot(batch, apart, pitch, None if relaxed else lanes, see)
        if found is not None:
            return self.centre(found), self._walk(origin, found, parent, walk, passing)
        raise NoRoom(f"no slot within {visits} cells of the station")

    def _blocked(self, bodies: NDArray[np.float64], gap: float) -> set[tuple[int, int]]:
        """The cells whose centre is nearer than ``gap`` to one of ``bodies``: those where
        ``_apart(centre, bodies, gap)`` fails (the same distances, worked out for the cells
        round each body at once; a cell farther than ``gap`` along an axis cannot fail)."""
        if bodies.shape[0] == 0:
            return set()
        k = math.ceil(gap / self.cell) + 1
        offs = np.arange(-k, k + 1)
        ci = np.rint((bodies[:, 0] - self.origin[0]) / self.cell).astype(np.int64)
        cj = np.rint((bodies[:, 1] - self.origin[1]) / self.cell).astype(np.int64)
        ii = (ci[:, None, None] + offs[None, :, None]) + 0 * offs[None, None, :]
        jj = (cj[:, None, None] + offs[None, None, :]) + 0 * offs[None, :, None]
        ok = (ii >= 0) & (ii < self.shape[0]) & (jj >= 0) & (jj < self.shape[1])
        x = self.origin[0] + ii * self.cell
        y = self.origin[1] + jj * self.cell
        d = np.hypot(bodies[:, 0, None, None] - x, bodies[:, 1, None, None] - y)
        hit = ok & (d < gap)
        return set(zip(ii[hit].tolist(), jj[hit].tolist(), strict=True))

    def _first_slot(
        self,
        cells: list[tuple[int, int]],
        apart: NDArray[np.float64],
        pitch: float,
        lanes: Lanes | None,
        see: NDArray[np.float64] | None,
    ) -> tuple[int, int] | None:
        """The first of ``cells`` a pitch from ``apart`` and the ``lanes`` that sees ``see``
        (the tests of ``_apart``, ``_off_lanes`` and ``_sees``, for many cells at once).

        The cheap tests go first, for the whole batch; the sight lines (to the whole team,
        often dozens per cell) are tested for the survivors in order, a few cells at a time
        and more each round, since the first cell that passes ends the search."""
        if not cells:
            return None
        pts = np.array([self.centre(c) for c in cells], dtype=np.float64)
        ok = np.ones(len(cells), dtype=np.bool_)
        if apart.shape[0]:
            d = np.hypot(apart[None, :, 0] - pts[:, 0, None], apart[None, :, 1] - pts[:, 1, None])
            ok &= d.min(axis=1) >= pitch
        idx = np.flatnonzero(ok)
        if len(idx) and lanes is not None and len(lanes[0]):
            # _off_lanes for every remaining cell in one distance matrix (row k is the row
            # _off_lanes computes for cell k alone, element for element).
            d = point_segment_distance(pts[idx], lanes[0], lanes[1])
            idx = idx[d.min(axis=1) >= pitch]
        if see is None or len(see) == 0:
            return cells[int(idx[0])] if len(idx) else None
        at, size = 0, 4
        while at < len(idx):
            part = idx[at : at + size]
            a = np.repeat(pts[part], len(see), axis=0)
            b = np.tile(see, (len(part), 1))
            good = self.walls.sight(a, b).reshape(len(part), len(see)).all(axis=1)
            if good.any():
                return cells[int(part[int(np.argmax(good))])]
            at, size = at + size, size * 4
        return None

    def detour(self, start: Point, goal: Point, budget: int = MAX_VISITS) -> list[Point]:
        """A walk from ``start`` to ``goal`` through free space (breadth first over the grid,
        shortcut where a straight line keeps the clearance), ``goal`` last; ``[goal]`` when
        the straight line is clear. A body pushed round the wrong side of an obstacle retraces
        its way so (a straight line back went into the wall, and it jammed there again).
        Raises :class:`NoRoom` when the grid does not connect the two within ``budget``."""
        walk = self.radius + 0.5 * self.cell
        if self.clear_line(start, goal, walk):
            return [goal]
        # A body stands R from a wall, nearer than the walk's clearance: the search starts
        # from the cells around it that it can reach in a straight line.
        parent: dict[tuple[int, int], tuple[int, int] | None] = {}
        ci, cj = self.cell_of(start)
        k = math.ceil(2.0 * self.radius / self.cell)
        around = [
            (math.hypot(i - ci, j - cj), (i, j))
            for i in range(max(ci - k, 0), min(ci + k + 1, self.shape[0]))
            for j in range(max(cj - k, 0), min(cj + k + 1, self.shape[1]))
            if self.clear[i, j] >= walk
        ]
        for _, c in sorted(around):
            if self.clear_line(start, self.centre(c), self.radius):
                parent[c] = None
        queue = deque(parent)
        visits = 0
        while queue and visits < budget:
            c = queue.popleft()
            visits += 1
            p = self.centre(c)
            near = math.hypot(p[0] - goal[0], p[1] - goal[1]) <= self.radius
            if near and self.clear_line(p, goal, walk):
                none = np.zeros((0, 2), dtype=np.float64)
                return [*self._walk(start, c, parent, walk, none), goal]
            for n in self._open_neighbours(c, parent, walk):
                parent[n] = c
                queue.append(n)
        raise NoRoom(f"no way back within {visits} cells")

    def start_formation(
        self, station: Point, normal: Point, robots: int, pitch: float, sight: int = 2
    ) -> list[tuple[Point, list[Point]]]:
        """Slots for the whole team at the start, nearest first, and each one's walk there.

        The team is deployed, not walked in, so the search ignores the bodies it has placed
        (a slot search that walks round them walls itself in after a ring of six). Slots are
        ``pitch`` apart; with ``pitch`` above ``4 R`` every two neighbours leave a lane for a
        third disc, so a robot further out can walk to the station through the formation.
        Every slot sees the station and every other slot: the team hears its scout, and each
        other, by line of sight (slots round a corner missed the scout's report, and their
        robots went on as if it had crashed). ``sight``: 2 asks for all of that, 1 for sight of
        the station only, 0 for neither (the fallbacks when the team does not fit so).
        Raises :class:`NoRoom` when fewer than ``robots`` slots are found.
        """
        r = self.radius
        stand = 3.0 * r + 0.5 * self.gap
        walk = r + 0.5 * self.cell
        seed = self._seed(station, normal, walk)
        if seed is None:
            raise NoRoom("no free cell next to the station")
        parent: dict[tuple[int, int], tuple[int, int] | None] = {seed: None}
        queue = deque([seed])
        chosen: list[tuple[int, int]] = []
        placed = np.zeros((0, 2), dtype=np.float64)
        visits = 0
        while queue and len(chosen) < robots and visits < MAX_VISITS * 4:
            c = queue.popleft()
            visits += 1
            p = self.centre(c)
            away = math.hypot(p[0] - station[0], p[1] - station[1]) >= pitch + r
            if (
                self.clear[c] >= stand
                and away
                and self._apart(p, placed, pitch)
                and (
                    sight == 0
                    or self._sees(
                        p,
                        np.vstack(
                            [
                                np.asarray([station], dtype=np.float64),
                                placed[: len(placed) * (sight - 1)],
                            ]
                        ),
                    )
                )
            ):
                chosen.append(c)
                placed = np.vstack([placed, np.asarray([p], dtype=np.float64)])
            for n in self._open_neighbours(c, parent, walk):
                parent[n] = c
                queue.append(n)
        if len(chosen) < robots:
            raise NoRoom(f"only {len(chosen)} slots within {visits} cells of the start")
        return [(self.centre(c), self._walk(station, c, parent, walk, placed[:0])) for c in chosen]

    def _open_neighbours(
        self, c: tuple[int, int], seen: Mapping[tuple[int, int], object], walk: float
    ) -> list[tuple[int, int]]:
        """The 4-neighbours of cell ``c`` inside the grid, not ``seen`` yet, with ``walk``
        clearance: where a breadth-first search over the field goes next."""
        nx, ny = self.shape
        out = []
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (c[0] + di, c[1] + dj)
            if 0 <= n[0] < nx and 0 <= n[1] < ny and n not in seen and self.clear[n] >= walk:
                out.append(n)
        return out

    def _seed(self, station: Point, normal: Point, walk: float) -> tuple[int, int] | None:
        for k in range(1, 17):
            d = k * 0.25 * self.radius
            c = self.cell_of((station[0] + d * normal[0], station[1] + d * normal[1]))
            if self.clear[c] >= walk:
                return c
        return None

    def _sees(self, p: Point, see: NDArray[np.float64] | None) -> bool:
        if see is None or len(see) == 0:
            return True
        a = np.repeat(np.asarray([p], dtype=np.float64), len(see), axis=0)
        return bool(self.walls.sight(a, see).all())

    @staticmethod
    def _apart(p: Point, others: NDArray[np.float64], gap: float) -> bool:
        if others.shape[0] == 0:
            return True
        d = np.hypot(others[:, 0] - p[0], others[:, 1] - p[1])
        return bool(d.min() >= gap)

    def _walk(
        self,
        station: Point,
        end: tuple[int, int],
        parent: dict[tuple[int, int], tuple[int, int] | None],
        need: float,
        bodies: NDArray[np.float64],
    ) -> list[Point]:
        chain: list[Point] = []
        c: tuple[int, int] | None = end
        while c is not None:
            chain.append(self.centre(c))
            c = parent[c]
        chain.reverse()
        # Shortcut the cell chain where a straight line keeps the clearance.
        out: list[Point] = []
        here = station
        i = 0
        while i < len(chain):
            j = len(chain) - 1
            while j > i and not self.clear_line(here, chain[j], need, bodies):
                j -= 1
            out.append(chain[j])
            here = chain[j]
            i = j + 1
        return out
