"""The lower bound on the cumulative distance, recomputed from nothing of the production code.

The reference takes the obstacles' perimeters straight from the map's rings, the bitangents from
the brute-force definition (``bitangent_reference``), and the spanning tree from scipy's
``minimum_spanning_tree`` over an obstacle graph built here: one node per obstacle (and the
boundary), each edge the shortest bitangent or corner segment between the two.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from bitangent_reference import reference_bitangents
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from circumnav.world.geometry.bounds import lower_bound
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map


def ring_length(ring: tuple[tuple[float, float], ...]) -> float:
    return math.fsum(math.dist(ring[i - 1], ring[i]) for i in range(len(ring)))


def reference_bound(m: Map) -> tuple[float, float, int]:
    """(perimeters, spanning tree, components) by the definition."""
    rings = [tuple(r) for r in m.obstacles] + ([tuple(m.boundary)] if m.boundary else [])
    perimeters = math.fsum(ring_length(r) for r in rings)
    owner = {p: k for k, r in enumerate(rings) for p in r}  # obstacles never share a point
    bit, corner = reference_bitangents(
        [list(r) for r in m.obstacles], list(m.boundary) if m.boundary else None
    )
    n = len(rings)
    best = np.full((n, n), np.inf)
    for pair in bit | corner:
        p, q = tuple(pair)
        i, j = sorted((owner[p], owner[q]))
        if i != j:
            best[i, j] = min(best[i, j], math.dist(p, q))
    rows, cols = np.nonzero(np.isfinite(best))
    graph = csr_matrix((best[rows, cols], (rows, cols)), shape=(n, n))
    tree = float(minimum_spanning_tree(graph).sum())
    components = int(connected_components(graph, directed=False)[0])
    return perimeters, tree, components


MAPS = [
    ("grid", 4, 0),
    ("grid", 9, 3),
    ("few", 6, 1),
    ("chain", 6, 2),
    ("random", 7, 5),
    ("world", 5, 0),
    ("room", 4, 1),
]


@pytest.mark.parametrize(("kind", "obstacles", "seed"), MAPS)
def test_lower_bound_equals_the_definition(kind: str, obstacles: int, seed: int) -> None:
    m = generate(kind, obstacles=obstacles, seed=seed)
    perimeters, tree, components = reference_bound(m)
    got = lower_bound(build_environment(m))
    assert got.components == components == 1  # Lemma 1: the bitangent graph is connected
    assert got.perimeters == pytest.approx(perimeters, rel=1e-12)
    assert got.spanning_tree == pytest.approx(tree, rel=1e-9)
    assert got.total == pytest.approx(perimeters + tree, rel=1e-9)
    assert tree > 0
