"""The centralised reference: its plan circumnavigates every obstacle, costs what it predicts,
never beats the lower bound, and its exact tour lengths match a brute force."""

from __future__ import annotations

import itertools

import pytest

from circumnav.deploy.baselines import plan_for, time_limit_of
from circumnav.deploy.sim import simulate
from circumnav.protocol.errors import ScenarioError
from circumnav.world.geometry.environment import build_environment
from circumnav.world.maps.generators import generate
from circumnav.world.planning.graph import move_graph
from circumnav.world.planning.plan import time_lower_bound
from circumnav.world.planning.tours import exact_route

MAPS = [
    ("grid", 16, 0),
    ("random", 10, 3),
    ("room", 5, 1),
    ("chain", 5, 0),
    ("few", 8, 2),
]


@pytest.mark.parametrize("kind,n,seed", MAPS)
@pytest.mark.parametrize("robots", [1, 3, 12])
def test_the_plan_circumnavigates_every_obstacle_as_predicted(
    kind: str, n: int, seed: int, robots: int
) -> None:
    m = generate(kind, obstacles=n, seed=seed)
    plan = plan_for(m, robots, {})
    r = simulate(m, "centralised", robots, seed=seed)
    assert r["complete"] and r["refused"] == 0
    assert r["obstacles_circumnavigated"] == r["obstacles_reachable"]
    assert r["cumulative_distance"] == pytest.approx(plan.distance, rel=1e-9)
    assert r["execution_time"] == pytest.approx(plan.makespan, rel=1e-9)
    assert r["cumulative_distance"] >= r["lower_bounds"]["total"] - 1e-9
    env = build_environment(m)
    assert r["execution_time"] >= time_lower_bound(env, robots, r["lower_bounds"]["total"]) - 1e-9
    covered = sorted(o for tour in plan.obstacles for o in tour)
    assert covered == sorted(set(covered))  # each obstacle in one tour only


def _brute_force(env: object, graph: object, tour: list[int]) -> float:
    """Every choice of entry and exit vertex, the length of the tour (independent of the DP)."""
    e = env
    g = graph
    options = []
    for o in tour:
        vs = list(e.obstacle_vertices(o))  # type: ignore[attr-defined]
        options.append([(a, b) for a in vs for b in vs])
    best = float("inf")
    for choice in itertools.product(*options):
        here = e.start_vertex  # type: ignore[attr-defined]
        total = 0.0
        for k, ((a, b), o) in enumerate(zip(choice, tour, strict=True)):
            total += g.dist[here, a]  # type: ignore[attr-defined]
            vs = list(e.obstacle_vertices(o))  # type: ignore[attr-defined]
            total += e.perimeter(o)  # type: ignore[attr-defined]
            if k + 1 < len(tour):
                i = vs.index(a)
                while vs[i] != b:
                    total += e.edge_length(vs[i])  # type: ignore[attr-defined]
                    i = (i + 1) % len(vs)
                here = b
            elif a != b:
                total = float("inf")  # the last loop closes where it began
        best = min(best, total)
    return best


@pytest.mark.parametrize("seed", range(4))
def test_exact_tour_lengths_match_a_brute_force(seed: int) -> None:
    m = generate("random", obstacles=6, seed=seed)
    env = build_environment(m)
    graph = move_graph(env)
    for tour in ([1, 2], [3, 0, 4], [5, 1, 2]):
        tour = [o % env.n_obstacles for o in tour]
        assert exact_route(env, graph, tour).length == pytest.approx(_brute_force(env, graph, tour))


def test_more_robots_never_take_longer() -> None:
    m = generate("grid", obstacles=25, seed=1)
    spans = [plan_for(m, k, {}).makespan for k in (1, 2, 5, 10)]
    assert spans == sorted(spans, reverse=True)
    assert spans[-1] < spans[0] / 3


@pytest.mark.parametrize("bad", [0, -1, "soon", True])
def test_a_bad_time_limit_is_a_user_error(bad: object) -> None:
    with pytest.raises(ScenarioError, match="time_limit must be a positive number"):
        time_limit_of({"time_limit": bad})


def test_a_time_limit_stops_the_search() -> None:
    m = generate("grid", obstacles=64, seed=0)
    plan = plan_for(m, 4, {"time_limit": 1e-6})
    assert plan.search["time_limited"] is True
    assert simulate(m, "centralised", 4, params={"time_limit": 1e-6})["complete"]


@pytest.mark.parametrize("kind,n", [("grid", 144), ("few", 30), ("chain", 20), ("world", None)])
def test_the_report_maps_plans_circumnavigate_everything_above_the_bounds(
    kind: str, n: int | None
) -> None:
    """The baselines report's maps and team sizes (deploy/baselines_sweep.py), run by the
    oracle: it, not the planner, counts what was circumnavigated."""
    m = generate(kind, obstacles=n, seed=0)
    env = build_environment(m)
    for robots in (5, 20, 100):
        plan = plan_for(env, robots, {})
        r = simulate(m, "centralised", robots, seed=0)
        assert r["complete"] and r["refused"] == 0
        assert (
            r["obstacles_circumnavigated"]
            == r["obstacles_reachable"]
            == len({o for tour in plan.obstacles for o in tour})
        )
        assert r["cumulative_distance"] == pytest.approx(plan.distance, rel=1e-9)
        bound = r["lower_bounds"]["total"]
        assert r["cumulative_distance"] >= bound - 1e-9
        assert r["execution_time"] >= time_lower_bound(env, robots, bound) - 1e-9
