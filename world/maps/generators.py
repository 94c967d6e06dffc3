"""Map generators, one per family of maps in the paper's experiments (Sec 6).

``generate(kind, obstacles=N, seed=S)`` returns a validated :class:`Map`; the same arguments give
the same map (each generator draws from ``numpy.random.default_rng(SeedSequence(seed))``, never
from a global generator). :data:`GENERATORS` is the registry; :func:`register` adds to it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from importlib import resources

import numpy as np

from circumnav.protocol.errors import UserError
from circumnav.world.environment import BOUNDARY
from circumnav.world.maps import shapes
from circumnav.world.maps.model import Map, Ring
from circumnav.world.maps.validate import validate_map

Generator = Callable[[int, np.random.Generator], Map]
GENERATORS: dict[str, Generator] = {}
DEFAULT_OBSTACLES: dict[str, int] = {}


def register(name: str, default_obstacles: int) -> Callable[[Generator], Generator]:
    """Add a generator to the registry under ``name`` (decorator)."""

    def deco(fn: Generator) -> Generator:
        GENERATORS[name] = fn
        DEFAULT_OBSTACLES[name] = default_obstacles
        return fn

    return deco


def generate(kind: str, obstacles: int | None = None, seed: int = 0) -> Map:
    """Generate a map of the named kind with about ``obstacles`` obstacles (exact for every kind
    except ``world`` and ``continents`` below their land-mass count, which keep the N largest)."""
    if kind not in GENERATORS:
        raise UserError(f"unknown map kind {kind!r} (known: {', '.join(sorted(GENERATORS))})")
    n = DEFAULT_OBSTACLES[kind] if obstacles is None else obstacles
    if n < 1:
        raise UserError(f"--obstacles must be at least 1, got {n}")
    if seed < 0:
        raise UserError(f"--seed must be non-negative, got {seed}")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    m = GENERATORS[kind](n, rng)
    validate_map(m, source=f"generated {kind} map")
    return m


def _ring(points: shapes.Shape) -> Ring:
    return tuple((float(x), float(y)) for x, y in points)


@register("grid", 144)
def grid(n: int, rng: np.random.Generator) -> Map:
    """Lattice of small squares and diamonds with many bitangents (Fig 8a; 144 = 12x12 and
    225 = 15x15 in the paper). ``ceil(sqrt(n))`` columns, integer coordinates, so rows and
    diagonals are exactly collinear on purpose. Guarantees: every obstacle has a bitangent to
    each of its lattice neighbours (right, up)."""
    cols = math.ceil(math.sqrt(n))
    diamonds = rng.random(n) < 0.5
    obstacles = []
    for k in range(n):
        cx, cy = 4 * (k % cols), 4 * (k // cols)
        shape = shapes.diamond() if diamonds[k] else shapes.square()
        obstacles.append(_ring(shapes.place(shape, cx, cy, 1.0)))
    return Map(obstacles=tuple(obstacles), start=(0, 0), name=f"grid-{n}")


#: ``few``: cell pitch, width of the corridors between cells, and the sites' jitter (of the pitch).
FEW_PITCH, FEW_GAP, FEW_JITTER = 26.0, 2.0, 0.3


@register("few", 16)
def few(n: int, rng: np.random.Generator) -> Map:
    """Large convex obstacles separated by narrow corridors, so that each sees only a few of its
    neighbours: few bitangents per obstacle and long perimeters (Fig 8b). The obstacles are the
    Voronoi cells of a jittered square lattice of sites (pitch ``FEW_PITCH``, each site moved
    by up to ``FEW_JITTER`` of the pitch), clipped to the lattice's frame and shrunk by half the
    corridor width ``FEW_GAP``; corners rounded to 0.01. Measured (seeds 0-2): about 5.6
    bitangents per obstacle at 30 obstacles, 5.2 at 16, against 33.5 on the 144-obstacle grid;
    total perimeter about 2,840 at 30 (the grid's: 1,000). Guarantees: convex obstacles, every
    two at least ``FEW_GAP`` apart less the rounding, at most a third of the grid's bitangents
    per obstacle."""
    import shapely
    from shapely.geometry import MultiPoint, Point, box

    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    jitter = rng.uniform(-FEW_JITTER, FEW_JITTER, size=(n, 2)) * FEW_PITCH
    sites = [
        (
            FEW_PITCH * (k % cols) + float(jitter[k, 0]),
            FEW_PITCH * (k // cols) + float(jitter[k, 1]),
        )
        for k in range(n)
    ]
    half = FEW_PITCH / 2
    frame = box(-half, -half, FEW_PITCH * cols - half, FEW_PITCH * rows - half)
    if n == 1:
        cells = [frame]
    else:
        cells = list(shapely.voronoi_polygons(MultiPoint(sites), extend_to=frame).geoms)
    obstacles = []
    for site in sites:  # the cells in the sites' order, so the map does not depend on GEOS's
        cell = next(c for c in cells if c.contains(Point(site)))
        shrunk = cell.intersection(frame).buffer(-FEW_GAP / 2, join_style="mitre")
        shrunk = shapely.set_precision(shrunk, 0.01)
        obstacles.append(_ring(list(shrunk.exterior.coords)[:-1]))
    return Map(obstacles=tuple(obstacles), start=(0, 0), name=f"few-{n}")


def _spine_block(rng: np.random.Generator, x0: int, width: int, height: int) -> Ring:
    """A polygon in ``[x0, x0 + width] x [0, height]`` containing the full-height column
    ``[col - 1, col + 1] x [0, height]``, with optional notches cut from the bottom left of the
    column and from the top right of it (ccw order)."""
    col = x0 + int(rng.integers(2, width - 1))
    pts: list[tuple[float, float]] = [(x0, 0)]
    if col - 1 > x0 + 1 and rng.random() < 0.7:
        depth = int(rng.integers(1, height // 2))
        pts += [(x0 + 1, 0), (x0 + 1, depth), (col - 1, depth), (col - 1, 0)]
    pts += [(x0 + width, 0), (x0 + width, height)]
    if col + 1 < x0 + width - 1 and rng.random() < 0.7:
        depth = int(rng.integers(1, height // 2))
        pts += [(x0 + width - 1, height), (x0 + width - 1, height - depth)]
        pts += [(col + 1, height - depth), (col + 1, height)]
    pts.append((x0, height))
    return _ring(pts)


@register("chain", 12)
def chain(n: int, rng: np.random.Generator) -> Map:
    """Obstacles in a row, each with bitangents to at most two others, so the exploration tree
    is as deep as there are obstacles (Fig 10). Every obstacle lies in the strip
    ``0 <= y <= height`` and contains a full-height column; any segment between two obstacles
    that are not neighbours crosses the column of one in between. Guarantees: the obstacle
    bitangent graph is a path ``0 - 1 - ... - n-1``."""
    height = 8
    obstacles = []
    x = 0
    for _ in range(n):
        width = int(rng.integers(4, 9))
        obstacles.append(_spine_block(rng, x, width, height))
        x += width + int(rng.integers(2, 5))
    return Map(obstacles=tuple(obstacles), start=(0, 0), name=f"chain-{n}")


def _land_data(name: str) -> tuple[list[Ring], int]:
    text = resources.files("circumnav.world.maps").joinpath(f"data/{name}").read_text("utf-8")
    data = json.loads(text)
    return [_ring(p) for p in data["obstacles"]], int(data["start"]["vertex"])


def _land_map(data: str, n: int, rng: np.random.Generator, name: str) -> Map:
    """The land masses of ``data`` (obstacle 0 is America, the start on it), as a map of ``n``
    obstacles: fewer keeps America and the largest others; more adds small random islands in
    the oceans, at least 1 degree from any land."""
    import shapely
    from shapely.geometry import Polygon

    rings, start = _land_data(data)
    if n < len(rings):
        areas = [Polygon(r).area for r in rings]
        keep = [0, *sorted(range(1, len(rings)), key=lambda k: -areas[k])[: max(n - 1, 0)]]
        rings = [rings[k] for k in sorted(keep)]
    land = shapely.unary_union([Polygon(r).buffer(2.0) for r in rings])
    islands: list[Ring] = []
    tries = 0
    while len(rings) + len(islands) < n and tries < 100 * n:
        tries += 1
        cx, cy = float(rng.uniform(-175, 175)), float(rng.uniform(-60, 75))
        size = float(rng.uniform(1.0, 3.0))
        shape = shapes.place(
            shapes.rotate(shapes.random_convex(rng), rng.uniform(0, 6.3)), cx, cy, size
        )
        poly = Polygon(shape)
        if land.intersects(poly):
            continue
        islands.append(_ring(shape))
        land = land.union(poly.buffer(1.0))
    if len(rings) + len(islands) < n:
        raise UserError(f"{name} map has no room for {n} obstacles")
    return Map(obstacles=tuple(rings) + tuple(islands), start=(0, start), name=f"{name}-{n}")


#: Land masses of the ``world`` map (``data/world.json``, from Natural Earth; see data/README.md).
WORLD_OBSTACLES = 44


@register("world", WORLD_OBSTACLES)
def world(n: int, rng: np.random.Generator) -> Map:
    """The world's continents and islands from Natural Earth's public-domain 1:110m coastline
    (``data/world.json``, built by ``data/make_world.py``; 44 land masses, 518 vertices, in
    longitude/latitude degrees), start on the western tip of Alaska (Fig 11: "starting in
    America"). Big masses hide others: from America's coast 25 of the 44 are in sight, the
    rest (islands behind Eurasia, Africa, Australia) only from other land. Fewer than 44
    obstacles keeps America and the largest others; more adds small random islands.
    Guarantees: obstacle 0 is America and some obstacles cannot be reached by a single
    bitangent from it."""
    return _land_map("world.json", n, rng, "world")


@register("continents", 11)
def continents(n: int, rng: np.random.Generator) -> Map:
    """A coarse hand-made map of 11 continents and large islands (``data/continents.json``;
    the ``world`` map before it came from Natural Earth), start on the Alaskan tip of America.
    Fewer than 11 obstacles keeps America and the largest others; more adds small random
    islands. Guarantees: obstacle 0 is America and some obstacles cannot be reached by a
    single bitangent from it."""
    return _land_map("continents.json", n, rng, "continents")


def _random_shape(rng: np.random.Generator) -> shapes.Shape:
    kind = int(rng.integers(6))
    if kind <= 1:
        return shapes.random_convex(rng)
    t = float(rng.uniform(0.25, 0.45))
    options = [shapes.ell(t), shapes.you(t), shapes.tee(t), shapes.comb(int(rng.integers(2, 4)), t)]
    return options[kind - 2]


def _scatter(
    rng: np.random.Generator,
    n: int,
    pitch: float,
    gap: float,
    origin: tuple[float, float] = (0.0, 0.0),
) -> list[Ring]:
    """``n`` random shapes, one per cell of a jittered lattice, at least ``gap`` apart: each shape
    fits in a disc of radius ``r`` around a point jittered by at most ``j``, and
    ``r + j <= (pitch - gap) / 2``."""
    cols = math.ceil(math.sqrt(n))
    out = []
    for k in range(n):
        shape = shapes.rotate(_random_shape(rng), float(rng.uniform(0, 2 * math.pi)))
        reach = (pitch - gap) / 2.0
        r = reach * float(rng.uniform(0.45, 0.8))
        j = reach - r
        cx = origin[0] + pitch * (k % cols) + float(rng.uniform(-j, j)) / math.sqrt(2)
        cy = origin[1] + pitch * (k // cols) + float(rng.uniform(-j, j)) / math.sqrt(2)
        out.append(_ring(shapes.place(shape, cx, cy, r / shapes.radius(shape))))
    return out


@register("random", 50)
def random(n: int, rng: np.random.Generator) -> Map:
    """Random convex and non-convex (L, U, T, comb) polygons in general position (random
    rotations and sizes). Guarantees: any two obstacles are at least ``gap = 1`` apart (pitch
    10)."""
    return Map(obstacles=tuple(_scatter(rng, n, 10.0, 1.0)), start=(0, 0), name=f"random-{n}")


ROOM_GAP = 1.0


@register("room", 12)
def room(n: int, rng: np.random.Generator) -> Map:
    """An L-shaped (non-convex) room with obstacles inside (Fig 21); robots start on a convex
    corner of the boundary, so they need the Sec 5.1 corner segments to reach the obstacles.
    Guarantees: every obstacle is at least ``ROOM_GAP`` from the walls and from the others."""
    pitch = 10.0
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    inner = _scatter(rng, n, pitch, ROOM_GAP, origin=(pitch, pitch))
    w = pitch * (cols + 1)
    h = pitch * (rows + 1)
    # The L's notch sits in the top-right corner, away from every cell.
    boundary: Ring = (
        (0.0, 0.0),
        (w, 0.0),
        (w, h + pitch),
        (w / 2.0, h + pitch),
        (w / 2.0, h + 2.5 * pitch),
        (0.0, h + 2.5 * pitch),
    )
    return Map(obstacles=tuple(inner), boundary=boundary, start=(BOUNDARY, 0), name=f"room-{n}")


COURTYARD_GAP = 1.0


def _courtyard_walls(k: int, size: float) -> list[Ring]:
    """A square ring ``[0, size]^2`` minus ``[1, size - 1]^2`` cut by ``k`` gaps of width
    :data:`COURTYARD_GAP` in the middle of the bottom, top, right and left sides (in that
    order); the piece holding the corner (0, 0) first."""
    from shapely.geometry import Polygon, box

    ring = box(0, 0, size, size).difference(box(1, 1, size - 1, size - 1))
    mid, half = size / 2.0, COURTYARD_GAP / 2.0
    cuts = [
        box(mid - half, -1, mid + half, 2),
        box(mid - half, size - 2, mid + half, size + 1),
        box(size - 2, mid - half, size + 1, mid + half),
        box(-1, mid - half, 2, mid + half),
    ]
    for cut in cuts[:k]:
        ring = ring.difference(cut)
    parts = list(getattr(ring, "geoms", [ring]))
    parts.sort(key=lambda p: (not p.covers(Polygon([(0, 0), (1, 0), (1, 1)])), p.bounds))
    return [_ring(list(p.exterior.coords)[:-1]) for p in parts]


@register("courtyard", 8)
def courtyard(n: int, rng: np.random.Generator) -> Map:
    """A walled courtyard whose gaps are narrower than a large disc (issue 12; Sec 5.1, Remark
    1: inaccessible regions). The walls (thickness 1) are ``min(n, 4)`` pieces of a square ring,
    cut by gaps of width ``GAP = COURTYARD_GAP = 1`` in the middle of its sides; the other
    ``n - 4`` obstacles are 2x2 squares on a pitch-4 lattice inside::

        +------+ +------+      start: the outer corner (0, 0) of wall 0
        | +----+ +----+ |
        | |  []  []   | |      inner squares: 2 apart from each other
        +-+           +-+      and from the walls
        +-+  []  []   +-+
        | |           | |
        | +----+ +----+ |
        +------+ +------+      gaps: exactly GAP wide

    Guarantees (tested): every gap is exactly ``GAP`` wide and every other distance between
    obstacles is at least 2, nothing lies outside the walls, the start is a convex corner
    outside. So discs with ``GAP/2 < R < 1`` see two free components (outside and the
    courtyard): the walls are reachable and the inner squares are not; below ``GAP/2`` the free
    space is one component. Integer and half-integer coordinates; the seed is not used.
    """
    inner = max(n - 4, 0)
    cols = max(1, math.ceil(math.sqrt(inner)))
    size = 4.0 * cols + 4.0
    walls = _courtyard_walls(min(n, 4), size)
    squares = [
        _ring(shapes.place(shapes.square(), 4.0 + 4.0 * (k % cols), 4.0 + 4.0 * (k // cols), 1.0))
        for k in range(inner)
    ]
    start = walls[0].index((0.0, 0.0))
    return Map(obstacles=(*walls, *squares), start=(0, start), name=f"courtyard-{n}")
