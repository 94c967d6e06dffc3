"""With R = 0 the disc environment is the point-robot one, exactly (issue 12: "With R = 0 the
bitangents are exactly today's"), on every map generator."""

from __future__ import annotations

import pytest

from circumnav.world.geometry.cspace.environment import DiscEnvironment
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps.generators import GENERATORS, generate
from circumnav.world.maps.model import Map


def assert_same(m: Map, all_pairs: bool = False) -> None:
    point = build_environment(m)
    disc = DiscEnvironment(m, 0.0, all_pairs=all_pairs)
    assert disc.n_vertices == point.n_vertices
    assert disc.n_obstacles == point.n_obstacles
    assert disc.start_vertex == point.start_vertex
    for v in range(point.n_vertices):
        assert disc.position(v) == point.position(v)
        assert disc.obstacle_of(v) == point.obstacle_of(v)
        assert disc.next_vertex(v) == point.next_vertex(v)
        assert disc.edge_length(v) == point.edge_length(v)
        assert disc.is_convex(v) == point.is_convex(v)
        # Same pairs, kinds, lengths, angles and ranks, bit for bit.
        assert tuple(disc.bitangents_at(v)) == tuple(point.bitangents_at(v)), v
        for b in point.bitangents_at(v):
            assert disc.rank_back(v, b.target) == point.rank_back(v, b.target)
    for k in point.nodes():
        assert tuple(disc.obstacle_vertices(k)) == tuple(point.obstacle_vertices(k))
        assert disc.perimeter(k) == point.perimeter(k)
    assert disc.nodes() == point.nodes()
    assert disc.min_edge_length() == point.min_edge_length()
    assert disc.cspace.n_components == 1
    assert disc.reachable_obstacles() == frozenset(range(m.n_obstacles))


@pytest.mark.parametrize("kind", sorted(GENERATORS))
@pytest.mark.parametrize("n", [5, 30])
def test_radius_zero_is_the_point_environment(kind: str, n: int) -> None:
    assert_same(generate(kind, obstacles=n, seed=7))


def test_radius_zero_grid_144_and_random_200() -> None:
    assert_same(generate("grid", obstacles=144, seed=1))
    assert_same(generate("random", obstacles=200, seed=1))


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_radius_zero_without_pruning(kind: str) -> None:
    # Every vertex pair tried, none of the point finder's pruning: the same answer.
    assert_same(generate(kind, obstacles=6, seed=3), all_pairs=True)


def test_radius_zero_paths_are_the_edges_and_segments() -> None:
    m = generate("room", obstacles=4, seed=2)
    env = DiscEnvironment(m, 0.0)
    for v in range(env.n_vertices):
        (step,) = env.boundary_path(v)
        assert (step.start, step.end) == (env.position(v), env.position(env.next_vertex(v)))
        for b in env.bitangents_at(v):
            (seg,) = env.bitangent_path(v, b.rank)
            assert (seg.start, seg.end) == (env.position(v), env.position(b.target))
