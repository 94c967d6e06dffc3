"""Theorems 1 and 2 on real generated maps, through the in-memory oracle harness.

These run the real strategies against the real oracle (no Zenoh). They are skipped while the
harness or the map generators are missing, so the suite stays green as the world is written.
The harness is looked for as ``circumnav.world.sim.simulate`` (the planned home) and, failing
that, ``circumnav.deploy.sim.simulate`` (where it lives today).
"""

from __future__ import annotations

import importlib
import importlib.util
import math
from collections.abc import Callable
from typing import Any

import pytest

generators = pytest.importorskip("circumnav.world.maps.generators")


def _find_simulate() -> Callable[..., dict[str, Any]]:
    for name in ("circumnav.world.sim", "circumnav.deploy.sim"):
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        fn = getattr(mod, "simulate", None)
        if fn is not None:
            return fn  # type: ignore[no-any-return]
    pytest.skip("no simulate() harness yet (circumnav.world.sim)", allow_module_level=True)
    raise AssertionError  # unreachable


simulate = _find_simulate()
generate = generators.generate

# "continents" (11 coarse land masses) stands for the world map in the many small runs; the
# 44-mass Natural Earth world (518 vertices) has its own tests below.
BOUNDARYLESS = ["grid", "few", "chain", "continents", "random"]
STRATEGIES = ["distinguishable", "indistinguishable"]


def _has_coverage() -> bool:
    try:
        return importlib.util.find_spec("circumnav.world.geometry.coverage") is not None
    except ImportError:
        return False


def perimeter(ring: Any) -> float:
    pts = list(ring)
    return sum(math.dist(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts)))


def run(kind: str, strategy: str, robots: int, seed: int, *, obstacles: int, backtrack: int = 0):  # type: ignore[no-untyped-def]
    map_ = generate(kind, obstacles=obstacles, seed=seed)
    metrics = simulate(map_, strategy, robots, backtrack=backtrack, seed=seed)
    return map_, metrics


def assert_theorem(map_: Any, metrics: dict[str, Any], robots: int) -> None:
    """Theorems 1/2: every (reachable) obstacle circumnavigated, every robot finished."""
    assert metrics["complete"], metrics
    reachable = metrics.get("obstacles_reachable", metrics["obstacles"])
    assert metrics["obstacles_circumnavigated"] >= reachable
    assert metrics.get("robots_finished", robots) == robots
    assert not metrics.get("robots_crashed")
    assert not metrics.get("stalled", False)
    assert not metrics.get("strategy_failures", 0)
    if _has_coverage() and map_.boundary is None:
        assert metrics["coverage"] == pytest.approx(1.0, abs=1e-6)
    # Sensing needs motion: the robots walked at least the perimeters they circumnavigated.
    if reachable == map_.n_obstacles:
        walked = sum(perimeter(map_.polygon(i)) for i in range(map_.n_obstacles))
        assert metrics["cumulative_distance"] >= walked - 1e-6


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
    for key in ("execution_time", "cumulative_distance", "robot_distance", "bitangents_traveled"):
        assert a[key] == b[key], key
    assert a["messages"] == b["messages"]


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
        assert sent <= 4 * obstacles * 6
        if "max_message_bytes" in metrics:
            assert metrics["max_message_bytes"] <= 64 + 48 * obstacles * 8
