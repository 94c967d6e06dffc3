"""Places of robots that stand anywhere, not only on vertices, and the lookahead among them.

The scheduler keys every event by an integer place (:attr:`~circumnav.world.robots.Pending.vertex`).
For point robots a place is a vertex. A pose-aware robot (:mod:`.waypoints`) stops anywhere, so
each point it stops at becomes a new place, numbered after the vertices (a vertex keeps its own
number: robots start on one). :class:`Places` holds their positions.

:class:`ReachBound` is the lookahead among such places: influence from an event at ``(t_i, p_i)``
reaches ``p_j`` no sooner than ``t_i + max(0, |p_i - p_j| - reach) / speed`` -- the robot moves
at most at ``speed``, and what it says carries ``reach`` (a radio's range; 0 for moving alone).
It is sound when robots influence each other only by moving bodies and by messages heard at the
instant they are spoken, and no robot waits open-endedly (a wait that a message can wake early
is a chain the pairwise test does not see): the pose-aware robots' strategy only ever waits for
zero seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from circumnav.world.environment import Environment


class Places:
    """Positions by place number: the vertices first, then every stopping point added."""

    def __init__(self, env: Environment):
        self._points: list[tuple[float, float]] = [env.position(v) for v in range(env.n_vertices)]
        self.n_vertices = env.n_vertices
        self._array: NDArray[np.float64] | None = None
        #: The exact view from a place, once computed (the sensor and the coverage share it).
        self.views: dict[int, Any] = {}

    def add(self, point: tuple[float, float]) -> int:
        """A new place at ``point``; its number."""
        self._points.append((float(point[0]), float(point[1])))
        self._array = None
        return len(self._points) - 1

    def position(self, place: int) -> tuple[float, float]:
        return self._points[place]

    def array(self) -> NDArray[np.float64]:
        """Every place's position, as an ``(n, 2)`` array (cached until a place is added)."""
        if self._array is None:
            self._array = np.asarray(self._points, dtype=np.float64)
        return self._array


@dataclass(frozen=True)
class ReachBound:
    """Influence travels at ``speed`` and jumps ``reach`` (see the module doc)."""

    places: Places
    speed: float
    reach: float = 0.0

    def horizon(self, t0: float) -> float:
        return float("inf")

    def releasable(
        self, times: NDArray[np.float64], places: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        k = times.shape[0]
        if k <= 1:
            return np.ones(k, dtype=np.bool_)
        pts = self.places.array()[places]
        gap = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
        # Round the bound down a hair: float error may only make the clock more careful.
        delay = np.nextafter(np.maximum(gap - self.reach, 0.0) / self.speed, 0.0)
        earlier = times[:, None] < times[None, :]
        reaches = times[:, None] + delay <= times[None, :]
        blocked = (earlier & reaches).any(axis=0)
        return np.asarray(~blocked, dtype=np.bool_)
