"""Bounded sensor range (Sec 6.4): the sensor lists, the ranks, and what is reachable, checked
against an independent graph search over the brute-force bitangents of length at most R."""

from __future__ import annotations

import math
from collections import deque

import pytest
from bitangent_reference import reference_bitangents
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from circumnav.world.geometry.bounded_range import BoundedRangeEnvironment, with_sensor_range
from circumnav.world.geometry.bounds import lower_bound
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.metrics import reachable_obstacles


def independent_reach(m: Map, r: float) -> set[int]:
    """Obstacles connected to the start by bitangents of length <= r: a breadth-first search
    over the exact brute-force bitangents (no circumnav geometry involved)."""
    owner = {(float(x), float(y)): k for k, ring in enumerate(m.obstacles) for x, y in ring}
    bit, _corner = reference_bitangents([list(ring) for ring in m.obstacles], None)
    adj: dict[int, set[int]] = {k: set() for k in range(len(m.obstacles))}
    for pair in bit:
        a, b = tuple(pair)
        if math.dist(a, b) <= r:
            adj[owner[a]].add(owner[b])
            adj[owner[b]].add(owner[a])
    start = m.start[0]
    seen, todo = {start}, deque([start])
    while todo:
        for nb in adj[todo.popleft()] - seen:
            seen.add(nb)
            todo.append(nb)
    return seen


maps = st.builds(
    lambda kind, n, seed: generate(kind, obstacles=n, seed=seed),
    st.sampled_from(["random", "grid", "few", "chain"]),
    st.integers(2, 7),
    st.integers(0, 2**16),
)


@given(maps, st.floats(0.0, 1.0))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_reachable_set_equals_an_independent_search(m: Map, q: float) -> None:
    base = build_environment(m)
    lengths = sorted({b.length for v in range(base.n_vertices) for b in base.bitangents_at(v)})
    r = lengths[int(q * (len(lengths) - 1))] if lengths else 1.0  # an actual length: ties too
    env = BoundedRangeEnvironment(base, r)
    want = independent_reach(m, r)
    assert reachable_obstacles(env) == want  # what the metrics call reachable
    assert env.reachable() == want and env.nodes() == sorted(want)
    assert independent_reach(m, math.inf) == reachable_obstacles(base)


@given(maps, st.floats(0.5, 30.0))
@settings(max_examples=40, deadline=None)
def test_sensor_lists_are_the_base_lists_in_range_renumbered(m: Map, r: float) -> None:
    base = build_environment(m)
    env = BoundedRangeEnvironment(base, r)
    for v in range(env.n_vertices):
        kept = [b for b in base.bitangents_at(v) if b.length <= r]
        got = env.bitangents_at(v)
        assert [(b.target, b.angle, b.length, b.kind) for b in got] == [
            (b.target, b.angle, b.length, b.kind) for b in kept
        ]
        assert [b.rank for b in got] == list(range(len(got)))
        for b in got:
            back = env.rank_back(v, b.target)  # the rank a robot arriving at b.target is told
            assert env.bitangents_at(b.target)[back].target == v
            assert b.length <= r
    out = [b for v in range(env.n_vertices) for b in base.bitangents_at(v) if b.length > r]
    for b in out[:20]:
        with pytest.raises(KeyError):
            env.rank_back(b.source, b.target)


def test_walking_and_geometry_are_the_base_environments() -> None:
    m = generate("grid", obstacles=9, seed=1)
    base = build_environment(m)
    env = with_sensor_range(base, 3.0)
    assert with_sensor_range(base, None) is base
    for v in range(base.n_vertices):
        assert env.next_vertex(v) == base.next_vertex(v)
        assert env.position(v) == base.position(v)
        assert env.is_convex(v) == base.is_convex(v)
    assert env.min_edge_length() >= base.min_edge_length()
    assert env.layout is base.layout  # coverage geometry comes from the wrapped environment
    with pytest.raises(ValueError):
        BoundedRangeEnvironment(base, 0.0)


def test_lower_bound_counts_only_what_is_in_range() -> None:
    m = generate("chain", obstacles=6, seed=2)
    base = build_environment(m)
    gaps = sorted(base.obstacle_graph().values())
    env = BoundedRangeEnvironment(base, gaps[0])  # only the shortest gap is in range
    lb = lower_bound(env)  # type: ignore[arg-type]
    reach = env.reachable()
    assert 1 <= len(reach) < base.n_obstacles
    assert lb.perimeters == pytest.approx(sum(base.perimeter(k) for k in reach))
    assert lb.components == 1
