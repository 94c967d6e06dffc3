"""A bounded-range sensor (Sec 6.4): the environment seen through a sensor of range ``R``.

:class:`BoundedRangeEnvironment` wraps any :class:`~circumnav.world.environment.Environment` and
implements the same protocol. Its sensor reports only the bitangents of length at most ``R``
(a robot at a vertex cannot sense a vertex farther away), renumbered ``0, 1, ...`` in their
angular order, so the ranks a robot sees, travels by and is told on arrival (``rank_back``)
are those of the shortened lists. Everything else -- walking the boundary, positions, convex
corners -- is the wrapped environment's. Coverage is clipped to the sensor disc by the coverage
tracker (``sensor_range``); "reachable" (Lemma 1 with a bounded sensor) follows from the shorter
lists: the obstacles connected to the start by bitangents no longer than ``R``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from circumnav.world.environment import Bitangent, Environment


class BoundedRangeEnvironment:
    """``base`` with a sensor of range ``sensor_range`` (see the module docstring)."""

    def __init__(self, base: Environment, sensor_range: float):
        if not sensor_range > 0 or not math.isfinite(sensor_range):
            raise ValueError(f"sensor range must be a positive number, got {sensor_range!r}")
        self.base = base
        self.sensor_range = float(sensor_range)
        r = self.sensor_range
        self._bitangents: list[tuple[Bitangent, ...]] = []
        self._rank: dict[tuple[int, int], int] = {}
        for v in range(base.n_vertices):
            seen = [b for b in base.bitangents_at(v) if b.length <= r]
            kept = tuple(replace(b, rank=i) for i, b in enumerate(seen))
            self._bitangents.append(kept)
            for b in kept:
                self._rank[(v, b.target)] = b.rank
        self._reachable = self._reach()

    def __getattr__(self, name: str) -> Any:
        # The wrapped environment's extras (its layout for coverage, its map, ...).
        return getattr(self.base, name)

    def _reach(self) -> set[int]:
        start = self.base.obstacle_of(self.base.start_vertex)
        seen, queue = {start}, deque([start])
        while queue:
            for v in self.base.obstacle_vertices(queue.popleft()):
                for b in self._bitangents[v]:
                    t = self.base.obstacle_of(b.target)
                    if t not in seen:
                        seen.add(t)
                        queue.append(t)
        return seen

    # --- the Environment protocol: the sensor is bounded, the rest is the base's ------------

    @property
    def n_vertices(self) -> int:
        return self.base.n_vertices

    @property
    def n_obstacles(self) -> int:
        return self.base.n_obstacles

    @property
    def start_vertex(self) -> int:
        return self.base.start_vertex

    def position(self, v: int) -> tuple[float, float]:
        return self.base.position(v)

    def obstacle_of(self, v: int) -> int:
        return self.base.obstacle_of(v)

    def next_vertex(self, v: int) -> int:
        return self.base.next_vertex(v)

    def edge_length(self, v: int) -> float:
        return self.base.edge_length(v)

    def bitangents_at(self, v: int) -> Sequence[Bitangent]:
        """The bitangents at ``v`` no longer than the range, by angle; element ``i`` has
        ``rank == i``."""
        return self._bitangents[v]

    def rank_back(self, source: int, target: int) -> int:
        """Rank, at ``target``, of the bitangent back to ``source`` among those in range.

        Raises :class:`KeyError` if ``source -> target`` is not a bitangent in range."""
        return self._rank[(target, source)]

    def is_convex(self, v: int) -> bool:
        return self.base.is_convex(v)

    def obstacle_vertices(self, obstacle: int) -> Sequence[int]:
        return self.base.obstacle_vertices(obstacle)

    def perimeter(self, obstacle: int) -> float:
        return self.base.perimeter(obstacle)

    def min_edge_length(self) -> float:
        """Shortest boundary edge or bitangent in range (the virtual clock's lookahead)."""
        shortest = min(self.base.edge_length(v) for v in range(self.n_vertices))
        for lst in self._bitangents:
            for b in lst:
                shortest = min(shortest, b.length)
        return shortest

    # --- extras, restricted to what the bounded sensor can reach -----------------------------

    def reachable(self) -> set[int]:
        """Obstacles (and the boundary, -1) connected to the start by bitangents in range."""
        return set(self._reachable)

    def nodes(self) -> list[int]:
        """The reachable obstacles (and the boundary): what any exploration must circumnavigate,
        so the lower bounds sum their perimeters only."""
        return sorted(self._reachable)

    def bitangent_pairs(self) -> list[tuple[int, int, str]]:
        """Every undirected bitangent in range once, as ``(u, w, kind)``."""
        return [
            (v, b.target, b.kind)
            for v, lst in enumerate(self._bitangents)
            for b in lst
            if v < b.target
        ]

    def obstacle_graph(self) -> dict[tuple[int, int], float]:
        """The shortest bitangent in range between each pair of distinct reachable obstacles (a
        bitangent in range joins two reachable obstacles or two unreachable ones)."""
        graph: dict[tuple[int, int], float] = {}
        for v, lst in enumerate(self._bitangents):
            i = self.base.obstacle_of(v)
            if i not in self._reachable:
                continue
            for b in lst:
                j = self.base.obstacle_of(b.target)
                if i != j:
                    key = (min(i, j), max(i, j))
                    graph[key] = min(graph.get(key, math.inf), b.length)
        return graph


def with_sensor_range(env: Environment, sensor_range: float | None) -> Environment:
    """``env`` itself with an unbounded sensor (``None``), else seen through the bounded one."""
    return env if sensor_range is None else BoundedRangeEnvironment(env, sensor_range)
