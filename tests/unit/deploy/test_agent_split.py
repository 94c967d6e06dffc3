"""The default split of robots over agent processes."""

from __future__ import annotations

import pytest

from circumnav.deploy.split import agent_ranges, auto_robots_per_process


@pytest.mark.parametrize(
    ("robots", "cores", "per"),
    [(1, 2, 1), (5, 2, 5), (50, 2, 50), (51, 2, 26), (100, 2, 50), (576, 2, 192), (500, 8, 56)],
)
def test_fifty_per_process_but_at_most_cores_plus_one(robots: int, cores: int, per: int) -> None:
    assert auto_robots_per_process(robots, cores) == per


@pytest.mark.parametrize(
    ("robots", "cores", "per"), [(1, 2, 1), (3, 2, 2), (50, 2, 25), (50, 8, 7)]
)
def test_discs_spread_over_one_process_per_core(robots: int, cores: int, per: int) -> None:
    assert auto_robots_per_process(robots, cores, discs=True) == per


def test_every_robot_is_hosted_exactly_once() -> None:
    for robots in range(1, 700, 37):
        ranges = agent_ranges(robots, None)
        ids = [i for a, b in ranges for i in range(a, b + 1)]
        assert ids == list(range(robots))
    assert agent_ranges(10, 3) == [(0, 2), (3, 5), (6, 8), (9, 9)]  # an explicit split is kept
