"""Who sees a target: a clear line of sight from where the robot senses, within range.

The line from the sensing point to the target must lie in the closed free space (touching an
obstacle's boundary -- standing on its vertex, grazing a corner -- does not block; entering an
obstacle or leaving the boundary does), the visibility the coverage's polygons describe
(:mod:`circumnav.world.geometry.visibility`). With a bounded sensor the target must also be
within the range (closed). The test is GEOS's ``covers`` on the segment; a test checks it against
point-in-visibility-polygon.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from circumnav.world.maps.model import Point


class TargetSight:
    """Line-of-sight tests from sensing points to a fixed set of targets."""

    def __init__(
        self, free: BaseGeometry, targets: Sequence[Point], sensor_range: float | None = None
    ):
        self.free = free
        shapely.prepare(free)
        self.targets = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
        self.sensor_range = sensor_range

    def visible(self, point: Point) -> list[int]:
        """Ids of the targets a sensor at ``point`` sees, in id order."""
        n = self.targets.shape[0]
        if n == 0:
            return []
        p = np.asarray(point, dtype=np.float64)
        d = self.targets - p
        dist = np.hypot(d[:, 0], d[:, 1])
        cand = np.arange(n)
        if self.sensor_range is not None:
            cand = cand[dist <= self.sensor_range]
        if cand.size == 0:
            return []
        coords = np.stack(
            [np.broadcast_to(p, (cand.size, 2)), self.targets[cand]], axis=1
        )  # (k, 2, 2)
        lines = shapely.linestrings(coords)
        clear = shapely.covers(self.free, lines)
        return [int(i) for i in cand[clear]]

    def bearing_distance(self, point: Point, target: int, reference: float) -> tuple[float, float]:
        """The target's bearing (ccw from the direction ``reference``, radians, ``[0, 2*pi)``)
        and distance as seen from ``point``."""
        tx, ty = self.targets[target]
        dx, dy = float(tx) - point[0], float(ty) - point[1]
        bearing = (math.atan2(dy, dx) - reference) % (2.0 * math.pi)
        if bearing >= 2.0 * math.pi:  # rounding of the modulo
            bearing = 0.0
        return bearing, math.hypot(dx, dy)
