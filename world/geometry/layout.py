"""Flat vertex and edge arrays of a map, numbered as :mod:`circumnav.world.environment` documents.

Every geometric computation (bitangents, visibility, walking) works on these arrays rather than
on nested tuples, so that it can be vectorised with numpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.predicates import orient_points

Point = tuple[float, float]


@dataclass(frozen=True, eq=False)
class VertexLayout:
    """Global vertex arrays: obstacle 0's vertices (ccw), obstacle 1's, ..., the boundary's last.

    ``points[v]`` is the position, ``nxt[v]``/``prv[v]`` the neighbours in walking (ccw) order,
    ``owner[v]`` the obstacle index or :data:`BOUNDARY`, and ``turn[v]`` the exact sign of the
    turn ``prv -> v -> nxt`` (+1 left, -1 right, 0 straight). Edge ``v`` goes from ``v`` to
    ``nxt[v]``.
    """

    points: NDArray[np.float64]
    nxt: NDArray[np.int64]
    prv: NDArray[np.int64]
    owner: NDArray[np.int64]
    turn: NDArray[np.int64]
    offsets: tuple[int, ...]  # first vertex id of each obstacle, then of the boundary, then V
    n_obstacles: int

    @property
    def n_vertices(self) -> int:
        return int(self.points.shape[0])

    @property
    def has_boundary(self) -> bool:
        return self.offsets[-1] > self.offsets[self.n_obstacles]

    def polygon_vertices(self, obstacle: int) -> range:
        """Vertex ids of one obstacle, or of the boundary for :data:`BOUNDARY`."""
        k = self.n_obstacles if obstacle == BOUNDARY else obstacle
        if not 0 <= k < len(self.offsets) - 1:
            return range(0)
        return range(self.offsets[k], self.offsets[k + 1])

    @property
    def bitangent_eligible(self) -> NDArray[np.bool_]:
        """Vertices where a bitangent can start: strictly convex obstacle corners, and strictly
        reflex boundary vertices (convex when the outside of the boundary is the obstacle).

        A reflex or straight corner never supports a line whose segment leaves into free space,
        so no bitangent can start there (the segment would run inside the polygon or along it).
        """
        on_boundary = self.owner == BOUNDARY
        return np.where(on_boundary, self.turn < 0, self.turn > 0)

    @property
    def convex_corner(self) -> NDArray[np.bool_]:
        """Boundary vertices whose interior angle, seen from free space, is below pi (Sec 5.1)."""
        return (self.owner == BOUNDARY) & (self.turn > 0)

    def edge_endpoints(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(p, q)``: start and end of every edge, edge ``v`` being ``v -> nxt[v]``."""
        return self.points, self.points[self.nxt]


def build_layout(
    obstacles: Sequence[Sequence[Point]], boundary: Sequence[Point] | None
) -> VertexLayout:
    """Number the vertices of ccw-normalised polygons (obstacles first, boundary last)."""
    rings = [list(p) for p in obstacles]
    owners = list(range(len(rings)))
    if boundary is not None:
        rings.append(list(boundary))
        owners.append(BOUNDARY)
    offsets = [0]
    for ring in rings:
        offsets.append(offsets[-1] + len(ring))
    n = offsets[-1]
    points = np.zeros((n, 2), dtype=np.float64)
    nxt = np.zeros(n, dtype=np.int64)
    prv = np.zeros(n, dtype=np.int64)
    owner = np.zeros(n, dtype=np.int64)
    for k, ring in enumerate(rings):
        lo, hi = offsets[k], offsets[k + 1]
        ids = np.arange(lo, hi)
        points[lo:hi] = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
        nxt[lo:hi] = np.roll(ids, -1)
        prv[lo:hi] = np.roll(ids, 1)
        owner[lo:hi] = owners[k]
    turn = orient_points(points[prv], points, points[nxt]) if n else np.zeros(0, dtype=np.int64)
    return VertexLayout(
        points=points,
        nxt=nxt,
        prv=prv,
        owner=owner,
        turn=turn,
        offsets=tuple(offsets),
        n_obstacles=len(obstacles),
    )
