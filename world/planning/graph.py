"""Shortest paths between vertices over the moves point robots have (Sec 2): boundary steps,
counter-clockwise only, and bitangents (and Sec 5.1 corner segments), both ways."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from circumnav.world.environment import Environment

#: A step of a plan: follow the boundary to the next vertex, or travel the bitangent of a rank.
FOLLOW = -1


@dataclass(frozen=True)
class MoveGraph:
    """All-pairs shortest path lengths and predecessors between the vertices of a map."""

    dist: NDArray[np.float64]
    pred: NDArray[np.int32]

    def path(self, u: int, v: int) -> list[int]:
        """The vertices of a shortest path from ``u`` to ``v`` (``u`` first, ``v`` last)."""
        if u == v:
            return [u]
        if not np.isfinite(self.dist[u, v]):
            raise ValueError(f"no path from vertex {u} to vertex {v}")
        out = [v]
        while out[-1] != u:
            out.append(int(self.pred[u, out[-1]]))
        return out[::-1]


def move_graph(env: Environment) -> MoveGraph:
    """Dijkstra from every vertex over boundary steps and bitangents (scipy, in C)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    n = env.n_vertices
    best: dict[tuple[int, int], float] = {}
    for v in range(n):
        w = env.next_vertex(v)
        best[(v, w)] = min(best.get((v, w), np.inf), env.edge_length(v))
        for b in env.bitangents_at(v):
            best[(v, b.target)] = min(best.get((v, b.target), np.inf), b.length)
    rows = [k[0] for k in best]
    cols = [k[1] for k in best]
    graph = csr_matrix((list(best.values()), (rows, cols)), shape=(n, n))
    dist, pred = dijkstra(graph, directed=True, return_predecessors=True)
    return MoveGraph(np.asarray(dist, dtype=np.float64), np.asarray(pred, dtype=np.int32))


def steps_along(env: Environment, vertices: list[int]) -> list[int]:
    """The plan steps that walk ``vertices`` (consecutive ones joined by a move)."""
    out: list[int] = []
    for u, v in itertools.pairwise(vertices):
        if env.next_vertex(u) == v:
            out.append(FOLLOW)
            continue
        ranks = [b.rank for b in env.bitangents_at(u) if b.target == v]
        if not ranks:
            raise ValueError(f"vertices {u} and {v} are not joined by a move")
        out.append(ranks[0])
    return out
