"""Runs with a bounded sensor (Sec 6.4) through the in-memory oracle: both strategies explore
exactly what is reachable by bitangents in range, travel no longer bitangent, and see less."""

from __future__ import annotations

import pytest

from circumnav.deploy.sim import simulate
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps.generators import generate


def chain_and_range():  # type: ignore[no-untyped-def]
    """A chain whose gaps are 3, 3, 2, 2, 4, 3, 4 and a range of 3.5: the robots can reach only
    the first five obstacles."""
    m = generate("chain", obstacles=8, seed=5)
    graph = build_environment(m).obstacle_graph()
    assert [graph[(k, k + 1)] for k in range(7)] == [3, 3, 2, 2, 4, 3, 4]
    return m, 3.5, 5


@pytest.mark.parametrize("strategy", ["distinguishable", "indistinguishable"])
def test_bounded_runs_explore_exactly_what_is_in_range(strategy: str) -> None:
    m, r, reach = chain_and_range()
    bounded = simulate(m, strategy, 3, backtrack=1, seed=1, sensor_range=r)
    assert bounded["complete"] and bounded["obstacles_reachable"] == reach < m.n_obstacles
    assert bounded["obstacles_circumnavigated"] == reach
    assert 0 < bounded["longest_bitangent_traveled"] <= r
    assert bounded["sensor_range"] == r
    free = simulate(m, strategy, 3, backtrack=1, seed=1)
    assert free["complete"] and free["obstacles_reachable"] == m.n_obstacles
    assert free["longest_bitangent_traveled"] > r and free["sensor_range"] is None
    assert bounded["coverage"] < free["coverage"] == pytest.approx(1.0)


def test_a_range_beyond_every_bitangent_changes_nothing_but_the_coverage_geometry() -> None:
    m = generate("grid", obstacles=9, seed=2)
    longest = max(b.length for v in range(36) for b in build_environment(m).bitangents_at(v))
    a = simulate(m, "distinguishable", 4, backtrack=1, seed=0)
    b = simulate(m, "distinguishable", 4, backtrack=1, seed=0, sensor_range=longest + 1)
    for key in ("cumulative_distance", "execution_time", "robot_distance", "bitangents_traveled"):
        assert a[key] == b[key], key
    assert b["coverage"] <= a["coverage"]
