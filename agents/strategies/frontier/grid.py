"""An occupancy grid in the team frame: unknown, free or occupied cells, built from scans.

A scan's view polygon marks the cells whose centres it contains as free (unless already seen
occupied); its solid edges mark the cells they pass through as occupied. The grid grows as
scans reach beyond it (the robot does not know how large the world is). Grids of robots that
share a cell size and started together are aligned and merge cell by cell, occupied over free
over unknown.
"""

from __future__ import annotations

import functools
import math
import zlib
from typing import Any

import numpy as np
from numpy.typing import NDArray

UNKNOWN, FREE, OCCUPIED = 0, 1, 2


def _raster(
    xy: NDArray[np.float64],
    origin: NDArray[np.float64],
    cell: float,
    i0: int,
    j0: int,
    shape: tuple[int, ...],
) -> NDArray[np.bool_]:
    """Cells of the block at ``(i0, j0)`` whose centres the polygon ``xy`` covers (a scanline
    fill in C, Pillow's; cell centres are the pixels' integer coordinates)."""
    from PIL import Image, ImageDraw

    ny, nx = int(shape[0]), int(shape[1])
    img = Image.new("1", (nx, ny), 0)
    px = (xy[:, 0] - origin[0]) / cell - 0.5 - j0
    py = (xy[:, 1] - origin[1]) / cell - 0.5 - i0
    ImageDraw.Draw(img).polygon([(float(a), float(b)) for a, b in zip(px, py, strict=True)], fill=1)
    return np.asarray(img, dtype=np.bool_)


def _signed_area(xy: NDArray[np.float64]) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) / 2.0


#: Cells a grid may hold at most (a hostile map, or a runaway scan, cannot exhaust memory).
MAX_CELLS = 16_000_000


@functools.lru_cache(maxsize=4)
def _inflate(z: bytes, limit: int) -> bytes:
    """At most ``limit`` bytes of the compressed cells ``z``. Cached: every team mate in range
    hears the same grid, and robots that share a process (a simulation, an agent process with
    many robots) then inflate it once."""
    return zlib.decompressobj().decompress(z, limit)


class OccupancyGrid:
    """``cells[i, j]`` is the cell whose lower-left corner is ``origin + (j, i) * cell``."""

    def __init__(self, cell: float, half: int = 32):
        self.cell = float(cell)
        self.origin = np.array([-half * cell, -half * cell], dtype=np.float64)
        self.cells: NDArray[np.int8] = np.zeros((2 * half, 2 * half), dtype=np.int8)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.cells.shape[0]), int(self.cells.shape[1]))

    def index(self, x: float, y: float) -> tuple[int, int]:
        """The (row, column) of the cell holding team-frame point ``(x, y)``."""
        j = math.floor((x - self.origin[0]) / self.cell)
        i = math.floor((y - self.origin[1]) / self.cell)
        return i, j

    def centre(self, i: int, j: int) -> tuple[float, float]:
        return (
            float(self.origin[0] + (j + 0.5) * self.cell),
            float(self.origin[1] + (i + 0.5) * self.cell),
        )

    def ensure(self, x0: float, y0: float, x1: float, y1: float, margin: int = 8) -> None:
        """Grow the grid (by whole cells, keeping alignment) to hold the box."""
        i0, j0 = self.index(x0, y0)
        i1, j1 = self.index(x1, y1)
        ny, nx = self.shape
        lo_i, lo_j = min(0, i0 - margin), min(0, j0 - margin)
        hi_i, hi_j = max(ny, i1 + 1 + margin), max(nx, j1 + 1 + margin)
        if (lo_i, lo_j, hi_i, hi_j) == (0, 0, ny, nx) or (
            i0 >= 0 and j0 >= 0 and i1 < ny and j1 < nx
        ):
            return
        if (hi_i - lo_i) * (hi_j - lo_j) > MAX_CELLS:
            raise ValueError("the occupancy grid would be too large")
        grown = np.zeros((hi_i - lo_i, hi_j - lo_j), dtype=np.int8)
        grown[-lo_i : -lo_i + ny, -lo_j : -lo_j + nx] = self.cells
        self.cells = grown
        self.origin = self.origin + np.array([lo_j, lo_i], dtype=np.float64) * self.cell

    def integrate(
        self,
        px: float,
        py: float,
        ring_x: tuple[float, ...],
        ring_y: tuple[float, ...],
        solid: tuple[bool, ...],
    ) -> None:
        """Add a scan taken at ``(px, py)`` (ring relative to it; see ``Scan``)."""
        if len(ring_x) < 3:
            return
        xy = np.column_stack([np.asarray(ring_x) + px, np.asarray(ring_y) + py])
        self.ensure(
            float(xy[:, 0].min()),
            float(xy[:, 1].min()),
            float(xy[:, 0].max()),
            float(xy[:, 1].max()),
        )
        i0, j0 = self.index(float(xy[:, 0].min()), float(xy[:, 1].min()))
        i1, j1 = self.index(float(xy[:, 0].max()), float(xy[:, 1].max()))
        block = self.cells[i0 : i1 + 1, j0 : j1 + 1]
        inside = _raster(xy, self.origin, self.cell, i0, j0, block.shape)
        block[inside & (block == UNKNOWN)] = FREE
        self._walls(xy, np.asarray(solid, dtype=bool))

    def _walls(self, xy: NDArray[np.float64], solid: NDArray[np.bool_]) -> None:
        """Mark solid edges occupied, one cell thick on their solid side: the view's ring is
        counter-clockwise, so the free space is left of each edge and the wall right of it
        (a wall with holes would leave unknown cells next to free ones: false frontiers)."""
        if not solid.any():
            return
        if _signed_area(xy) < 0:
            xy = xy[::-1]
            solid = np.roll(solid[::-1], -1)
        nxt = np.roll(xy, -1, axis=0)
        a, b = xy[solid], nxt[solid]
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        keep = length > 0
        a, d, length = a[keep], d[keep], length[keep]
        if not a.shape[0]:
            return
        # Sample every edge at a third of a cell, all edges at once.
        n = np.maximum(2, np.ceil(length / (self.cell / 3)).astype(int) + 1)
        edge = np.repeat(np.arange(a.shape[0]), n)
        start = np.cumsum(n) - n
        t = (np.arange(edge.size) - start[edge]) / (n[edge] - 1)
        right = np.column_stack([d[:, 1], -d[:, 0]]) / length[:, None]  # the wall's side
        base = a[edge] + t[:, None] * d[edge]
        # Just off the line on its solid side first: a wall on a grid line is outside.
        for depth in (0.01 * self.cell, 0.5 * self.cell, 0.9 * self.cell):
            pts = base + depth * right[edge]
            j = np.floor((pts[:, 0] - self.origin[0]) / self.cell).astype(int)
            i = np.floor((pts[:, 1] - self.origin[1]) / self.cell).astype(int)
            ok = (i >= 0) & (j >= 0) & (i < self.shape[0]) & (j < self.shape[1])
            self.cells[i[ok], j[ok]] = OCCUPIED

    def mark(self, x: float, y: float, state: int) -> None:
        """Set the cell of ``(x, y)`` (inside the grid) to ``state``."""
        i, j = self.index(x, y)
        if 0 <= i < self.shape[0] and 0 <= j < self.shape[1]:
            self.cells[i, j] = state

    # ------------------------------------------------------------------ sharing

    def pack(self) -> dict[str, Any]:
        """The grid as a message (compressed cells)."""
        return {
            "o": [float(self.origin[0]), float(self.origin[1])],
            "c": self.cell,
            "s": list(self.shape),
            "z": zlib.compress(self.cells.tobytes(), 6),
        }

    def merge(self, packed: Any) -> bool:
        """Merge a team mate's packed grid; False (ignored) if it is malformed or misaligned."""
        try:
            ox, oy = (float(v) for v in packed["o"])
            ny, nx = (int(v) for v in packed["s"])
            if float(packed["c"]) != self.cell or not (0 < ny * nx <= MAX_CELLS):
                return False
            raw = _inflate(packed["z"], ny * nx + 1)
            other = np.frombuffer(raw, dtype=np.int8).reshape(ny, nx)
        except (KeyError, TypeError, ValueError, zlib.error):
            return False
        dj = (ox - self.origin[0]) / self.cell
        di = (oy - self.origin[1]) / self.cell
        if abs(dj - round(dj)) > 1e-6 or abs(di - round(di)) > 1e-6 or other.max(initial=0) > 2:
            return False
        self.ensure(ox, oy, ox + (nx - 0.5) * self.cell, oy + (ny - 0.5) * self.cell, margin=0)
        j0 = round((ox - self.origin[0]) / self.cell)
        i0 = round((oy - self.origin[1]) / self.cell)
        view = self.cells[i0 : i0 + ny, j0 : j0 + nx]
        np.maximum(view, other, out=view)
        return True
