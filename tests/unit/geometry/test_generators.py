"""Generators: validity, determinism, Lemma 1 connectivity and each kind's promised property."""

from __future__ import annotations

import json
from importlib import resources

import pytest
import shapely
from shapely.geometry import Point, Polygon

from circumnav.world.environment import BOUNDARY
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps.generators import (
    COURTYARD_GAP,
    GENERATORS,
    ROOM_GAP,
    WORLD_OBSTACLES,
    generate,
)
from circumnav.world.maps.validate import validate_map

KINDS = sorted(GENERATORS)
LAND = {"world", "continents"}


def connected(env, nodes) -> bool:  # type: ignore[no-untyped-def]
    adj: dict[int, set[int]] = {k: set() for k in nodes}
    for i, j in env.obstacle_graph():
        adj[i].add(j)
        adj[j].add(i)
    seen = {nodes[0]}
    todo = [nodes[0]]
    while todo:
        for nb in adj[todo.pop()] - seen:
            seen.add(nb)
            todo.append(nb)
    return len(seen) == len(nodes)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n", [1, 7, 20])
def test_valid_deterministic_connected(kind: str, n: int) -> None:
    m = generate(kind, obstacles=n, seed=5)
    validate_map(m)
    assert m == generate(kind, obstacles=n, seed=5)
    if kind not in LAND | {"grid", "courtyard"}:  # these ignore the seed's layout
        assert m != generate(kind, obstacles=n, seed=6) or n == 1
    if kind not in LAND or n >= WORLD_OBSTACLES:
        assert m.n_obstacles == n
    env = build_environment(m)
    assert connected(env, env.nodes())  # Lemma 1 (and, for rooms, through corner segments)


def test_grid_neighbours_see_each_other() -> None:
    m = generate("grid", obstacles=30, seed=1)
    env = build_environment(m)
    graph = env.obstacle_graph()
    cols = 6
    for k in range(30):
        if k % cols < cols - 1 and k + 1 < 30:
            assert (k, k + 1) in graph
        if k + cols < 30:
            assert (k, k + cols) in graph


def test_few_has_few_bitangents_per_obstacle_and_long_perimeters() -> None:
    def per_obstacle(kind: str, n: int) -> tuple[float, float]:
        env = build_environment(generate(kind, obstacles=n, seed=2))
        perimeter = sum(env.perimeter(k) for k in env.nodes())
        return len(env.bitangent_pairs()) / n, perimeter / n

    few_b, few_p = per_obstacle("few", 30)
    grid_b, grid_p = per_obstacle("grid", 144)
    assert few_b <= grid_b / 3 and few_b < 8  # the docstring says about 5.6
    assert few_p > 10 * grid_p


def test_few_obstacles_are_convex_and_apart() -> None:
    from circumnav.world.maps.generators import FEW_GAP

    m = generate("few", obstacles=20, seed=4)
    polys = [Polygon(r) for r in m.obstacles]
    for i, p in enumerate(polys):
        assert abs(p.convex_hull.area - p.area) < 1e-6 * p.area
        for q in polys[i + 1 :]:
            assert p.distance(q) >= FEW_GAP - 0.02


@pytest.mark.parametrize("n", [2, 9, 25])
def test_chain_obstacle_graph_is_a_path(n: int) -> None:
    env = build_environment(generate("chain", obstacles=n, seed=n))
    assert set(env.obstacle_graph()) == {(k, k + 1) for k in range(n - 1)}


@pytest.mark.parametrize("kind", sorted(LAND))
def test_land_maps_hide_obstacles_from_america(kind: str) -> None:
    env = build_environment(generate(kind, obstacles=15, seed=0))
    assert env.obstacle_of(env.start_vertex) == 0
    direct = {j for (i, j) in env.obstacle_graph() if i == 0}
    assert 0 < len(direct) < env.n_obstacles - 1


def test_world_is_natural_earths_continents_and_islands() -> None:
    m = generate("world", seed=0)
    env = build_environment(m)
    assert m.n_obstacles == WORLD_OBSTACLES >= 30
    areas = sorted((Polygon(r).area for r in m.obstacles), reverse=True)
    assert areas[0] > 100 * areas[10]  # a few continents, many islands
    # The start is America's vertex nearest the western tip of Alaska.
    x, y = env.position(env.start_vertex)
    assert env.obstacle_of(env.start_vertex) == 0 and abs(x + 168) < 1 and abs(y - 65.6) < 1
    assert Polygon(m.obstacles[0]).contains(Point(-100, 40))  # obstacle 0 is America
    # Occluded by big ones (Fig 11): many land masses have no bitangent to America.
    direct = {j for (i, j) in env.obstacle_graph() if i == 0}
    assert len(direct) <= WORLD_OBSTACLES - 10
    assert connected(env, env.nodes())
    data = json.loads(
        resources.files("circumnav.world.maps").joinpath("data/world.json").read_text("utf-8")
    )
    assert "public domain" in data["licence"] and "Natural Earth" in data["source"]


def test_continents_is_the_earlier_eleven_continent_map() -> None:
    m = generate("continents", seed=0)
    assert m.n_obstacles == 11 and m.start == (0, 0)


def test_random_keeps_a_gap() -> None:
    m = generate("random", obstacles=40, seed=3)
    polys = [Polygon(r) for r in m.obstacles]
    tree = shapely.STRtree(polys)
    for i, poly in enumerate(polys):
        for j in tree.query(poly.buffer(1.0)):
            if j != i:
                assert poly.distance(polys[j]) >= 1.0 - 1e-9


def test_room_obstacles_keep_away_from_walls() -> None:
    m = generate("room", obstacles=12, seed=4)
    assert m.start[0] == BOUNDARY
    wall = Polygon(m.boundary).exterior
    assert all(Polygon(r).distance(wall) >= ROOM_GAP - 1e-9 for r in m.obstacles)
    env = build_environment(m)
    assert any(not env.is_convex(v) for v in env.obstacle_vertices(BOUNDARY))  # non-convex room


@pytest.mark.parametrize("n", [1, 2, 3, 4, 9, 30])
def test_courtyard_gaps_and_clearances(n: int) -> None:
    m = generate("courtyard", obstacles=n, seed=0)
    polys = [Polygon(r) for r in m.obstacles]
    walls = min(n, 4)
    gaps = []
    for i in range(n):
        for j in range(i + 1, n):
            d = polys[i].distance(polys[j])
            if i < walls and j < walls and d < 2.0:
                gaps.append(d)
            else:
                assert d >= 2.0 - 1e-12, (i, j, d)
    # Neighbouring wall pieces: exactly one gap apart (4 pieces: 4 gaps; 2 pieces: 1 pair).
    assert gaps == [COURTYARD_GAP] * {1: 0, 2: 1, 3: 3, 4: 4}[walls]
    # The start is the outer corner (0, 0): nothing lies outside the walls' square.
    assert m.start_point == (0.0, 0.0)
    hull = shapely.unary_union(polys[:walls]).envelope
    assert all(hull.contains(p) for p in polys)
    env = build_environment(m)
    assert not env.is_convex(env.start_vertex)  # a convex obstacle corner
