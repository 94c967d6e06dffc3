"""Lower bounds on the total distance of any exploration (Sec 3, Theorem 1).

Every obstacle (and the boundary, if there is one) must be circumnavigated once, and the team
must travel between obstacles at least along a spanning tree of the obstacle graph, each edge
no shorter than the shortest bitangent between the two obstacles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from circumnav.world.geometry.environment import GeometricEnvironment


@dataclass(frozen=True)
class LowerBound:
    """``perimeters + spanning_tree``; ``components`` > 1 means the tree is a forest."""

    perimeters: float
    spanning_tree: float
    components: int

    @property
    def total(self) -> float:
        return self.perimeters + self.spanning_tree


def lower_bound(env: GeometricEnvironment) -> LowerBound:
    """Sum of perimeters plus a minimum spanning tree (Kruskal) over the shortest bitangent
    between each pair of obstacles (the boundary counts as a node)."""
    nodes = env.nodes()
    perimeters = math.fsum(env.perimeter(k) for k in nodes)
    parent = {k: k for k in nodes}

    def find(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    tree = 0.0
    components = len(nodes)
    for (i, j), length in sorted(env.obstacle_graph().items(), key=lambda kv: kv[1]):
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[ri] = rj
            tree += length
            components -= 1
    return LowerBound(perimeters=perimeters, spanning_tree=tree, components=components)
