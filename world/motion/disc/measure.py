"""What the oracle measures about disc bodies: collisions, separation, clearance.

``collisions`` counts each time two discs start to overlap, and each time a centre starts to
come closer to a wall than 99% of R (a penetration of more than 1% of R); ``min_separation`` is
the smallest distance between two centres seen at any control step, ``min_clearance`` the
smallest distance from a centre to a wall.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

#: Two discs overlap when their centres are closer than 2R by more than this fraction of R.
OVERLAP_TOLERANCE = 1e-6
#: A wall is penetrated when a centre is closer to it than R by more than this fraction of R.
PENETRATION = 0.01


class Measure:
    """Running collision, separation and clearance figures."""

    def __init__(self, radius: float):
        self.radius = radius
        self.robot_collisions = 0
        self.wall_collisions = 0
        self.min_separation = math.inf
        self.min_clearance = math.inf
        self.overlap_depth = 0.0
        self.penetration_depth = 0.0
        self._overlapping: set[tuple[int, int]] = set()
        self._penetrating: set[int] = set()
        self._pairs: dict[int, tuple[NDArray[np.intp], NDArray[np.intp]]] = {}

    def pairs(self, ids: list[int], pos: NDArray[np.float64]) -> None:
        """Account the positions ``pos`` (n, 2) of bodies ``ids`` at one control step."""
        n = len(ids)
        if n < 2:
            return
        diff = pos[:, None, :] - pos[None, :, :]
        d = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
        iu = self._pairs.get(n)
        if iu is None:
            iu = self._pairs[n] = np.triu_indices(n, 1)
        dist = d[iu]
        self.min_separation = min(self.min_separation, float(dist.min()))
        limit = 2.0 * self.radius * (1.0 - OVERLAP_TOLERANCE)
        close = np.flatnonzero(dist < limit)
        now = set()
        for k in close.tolist():
            a, b = ids[int(iu[0][k])], ids[int(iu[1][k])]
            now.add((min(a, b), max(a, b)))
            self.overlap_depth = max(self.overlap_depth, 2.0 * self.radius - float(dist[k]))
        self.robot_collisions += len(now - self._overlapping)
        self._overlapping = now

    def walls(self, ids: list[int], clearance: NDArray[np.float64]) -> None:
        """Account the wall clearances of bodies ``ids`` (those that moved) at one step."""
        if len(ids) == 0:
            return
        self.min_clearance = min(self.min_clearance, float(clearance.min()))
        limit = self.radius * (1.0 - PENETRATION)
        for rid, c in zip(ids, clearance.tolist(), strict=True):
            if c < limit:
                if rid not in self._penetrating:
                    self.wall_collisions += 1
                    self._penetrating.add(rid)
                self.penetration_depth = max(self.penetration_depth, self.radius - c)
            else:
                self._penetrating.discard(rid)

    def untouched_beyond(self) -> float:
        """A body at least this far from every wall changes none of the wall figures (it is
        no closer than the closest seen, and penetrates nothing): it need not be measured."""
        return max(self.min_clearance, self.radius * (1.0 - PENETRATION))

    def clear_of_walls(self, rid: int) -> None:
        """Body ``rid`` is farther from the walls than :meth:`untouched_beyond` this step."""
        self._penetrating.discard(rid)

    def as_dict(self) -> dict[str, float | int | None]:
        def finite(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {
            "collisions": self.robot_collisions + self.wall_collisions,
            "robot_collisions": self.robot_collisions,
            "wall_collisions": self.wall_collisions,
            "min_separation": finite(self.min_separation),
            "min_clearance": finite(self.min_clearance),
            "max_overlap": self.overlap_depth,
            "max_penetration": self.penetration_depth,
        }
