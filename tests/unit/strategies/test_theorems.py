"""Theorems 1 and 2 on real generated maps, through the in-memory oracle harness.

These run the real strategies against the real oracle (no Zenoh), with a recording kept in
memory, and check what the theorems promise and what every run must respect: completeness,
coverage, the lower bound on the distance, the first-visit figures, and the size of the largest
message actually said.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from circumnav.deploy.sim import simulate
from circumnav.world.maps.generators import generate
from tests.helpers.recording import ListRecorder

# "continents" (11 coarse land masses) stands for the world map in the many small runs; the
# 44-mass Natural Earth world (518 vertices) has its own tests below.
BOUNDARYLESS = ["grid", "few", "chain", "continents", "random"]
STRATEGIES = ["distinguishable", "indistinguishable"]


#: The largest message, in bytes, for ``k`` obstacles. A distinguishable share carries the stack
#: (9 small integers per node and one colour per obstacle in its order); an indistinguishable
#: node report lists the bitangents of one obstacle. Measured: at most 19 bytes per obstacle
#: over 30 runs (4-50 obstacles, 6-40 robots, both strategies).
def message_bound(k: int) -> int:
    return 64 + 32 * k


def perimeter(ring: Any) -> float:
    pts = list(ring)
    return math.fsum(math.dist(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts)))


def run(  # type: ignore[no-untyped-def]
    kind: str, strategy: str, robots: int, seed: int, *, obstacles: int, backtrack: int = 0
):
    map_ = generate(kind, obstacles=obstacles, seed=seed)
    recorder = ListRecorder()
    metrics = simulate(map_, strategy, robots, backtrack=backtrack, seed=seed, recorder=recorder)
    metrics["largest_message"] = max((len(s.data) for s in recorder.sent()), default=0)
    return map_, metrics


def assert_theorem(map_: Any, metrics: dict[str, Any], robots: int) -> None:
    """Theorems 1/2: every (reachable) obstacle circumnavigated, every robot finished; and the
    bounds every complete run respects."""
    assert metrics["complete"], metrics
    reachable = metrics["obstacles_reachable"]
    assert metrics["obstacles_circumnavigated"] == reachable
    assert metrics["robots_finished"] == robots
    assert metrics["robots_crashed"] == []
    assert metrics["stalled"] is False
    assert metrics["strategy_failures"] == 0
    if map_.boundary is None:
        assert metrics["coverage"] == pytest.approx(1.0, abs=1e-6)
    cumulative = metrics["cumulative_distance"]
    assert cumulative == pytest.approx(math.fsum(metrics["robot_distance"]), rel=1e-12)
    obstacles = math.fsum(perimeter(map_.polygon(i)) for i in range(map_.n_obstacles))
    if reachable == map_.n_obstacles:
        # Sensing needs motion: the robots walked every perimeter, and travelled between the
        # obstacles at least a spanning tree of shortest bitangents (checked on its own in
        # test_visibility_coverage.py).
        assert cumulative >= metrics["lower_bounds"]["total"] - 1e-6
        walked = obstacles + (perimeter(map_.boundary) if map_.boundary is not None else 0.0)
        assert metrics["lower_bounds"]["perimeters"] == pytest.approx(walked, rel=1e-12)
        # The first-visit figures (Fig 14): all obstacles done by then, before the end.
        t_all = metrics["time_all_obstacles_circumnavigated"]
        d_all = metrics["distance_all_obstacles_circumnavigated"]
        assert 0 < t_all <= metrics["execution_time"]
        assert obstacles - 1e-6 <= d_all <= cumulative + 1e-9
    assert metrics["largest_message"] <= message_bound(map_.n_obstacles)


@pytest.mark.parametrize("kind", BOUNDARYLESS)
@pytest.mark.parametrize("strategy", STRATEGIES)
@pytest.mark.parametrize("robots", [1, 3, 12])
@pytest.mark.parametrize("seed", [0, 1])
def test_theorems_small_maps(kind: str, strategy: str, robots: int, seed: int) -> None:
    map_, metrics = run(kind, strategy, robots, seed, obstacles=6)
    assert_theorem(map_, metrics, robots)


@pytest.mark.parametrize("kind", [*BOUNDARYLESS, "room"])
@pytest.mark.parametrize("backtrack", [1, 2, 3])
@pytest.mark.parametrize("robots", [2, 5])
def test_theorem1_with_backtracking(kind: str, backtrack: int, robots: int) -> None:
    map_, metrics = run(kind, "distinguishable", robots, 3, obstacles=7, backtrack=backtrack)
    assert_theorem(map_, metrics, robots)


@pytest.mark.slow
@pytest.mark.parametrize("kind", BOUNDARYLESS)
@pytest.mark.parametrize("strategy", STRATEGIES)
@pytest.mark.parametrize("robots", [1, 4, 20])
@pytest.mark.parametrize("seed", range(2, 10))
def test_theorems_many_seeds(kind: str, strategy: str, robots: int, seed: int) -> None:
    map_, metrics = run(kind, strategy, robots, seed, obstacles=10)
    assert_theorem(map_, metrics, robots)


def test_theorems_on_the_whole_world_distinguishable() -> None:
    map_, metrics = run("world", "distinguishable", 5, 0, obstacles=44, backtrack=1)
    assert_theorem(map_, metrics, 5)


@pytest.mark.slow
def test_theorems_on_the_whole_world_indistinguishable() -> None:
    map_, metrics = run("world", "indistinguishable", 5, 0, obstacles=44)
    assert_theorem(map_, metrics, 5)


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_deterministic_given_the_seed(strategy: str) -> None:
    _, a = run("random", strategy, 4, 5, obstacles=7)
    _, b = run("random", strategy, 4, 5, obstacles=7)
    for volatile in ("wall_seconds",):
        a.pop(volatile), b.pop(volatile)
    assert a == b


@pytest.mark.parametrize("kind", BOUNDARYLESS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_one_robot_indistinguishable_takes_at_least_as_long(kind: str, seed: int) -> None:
    map_ = generate(kind, obstacles=6, seed=seed)
    d = simulate(map_, "distinguishable", 1, seed=seed)
    i = simulate(map_, "indistinguishable", 1, seed=seed)
    assert i["execution_time"] >= d["execution_time"] - 1e-6


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_messages_grow_with_obstacles_not_time(strategy: str) -> None:
    """Messages are said only at rendezvous: their number is bounded by the tree, not the clock."""
    for obstacles in (4, 8):
        map_, metrics = run("random", strategy, 6, 2, obstacles=obstacles)
        assert_theorem(map_, metrics, 6)
        sent = metrics["messages"]["sent"]
        # One report per explored node plus the gatherings: a few per obstacle per robot.
        assert 0 < sent <= 4 * obstacles * 6
        assert 0 < metrics["largest_message"] <= message_bound(obstacles)
