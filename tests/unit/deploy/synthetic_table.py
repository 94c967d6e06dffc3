"""Synthetic sweep rows for the plot, findings and report tests (no processes)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

Metric = Callable[[str, str, int, int, int], float]

PAPER_MAPS = (("grid:16", "grid"), ("few:4", "few"), ("chain:4", "chain"), ("world", "world"))


def make_rows(
    *,
    maps: Iterable[tuple[str, str]] = PAPER_MAPS,
    strategies: Iterable[str] = ("distinguishable", "indistinguishable"),
    robots: Iterable[int] = (5, 10, 20, 50),
    hs: Iterable[int] = (0, 1, 2, 3),
    seeds: Iterable[int] = (0, 1, 2),
    distance: Metric | None = None,
    time: Metric | None = None,
    first_visit: Metric | None = None,
    perimeter: Callable[[str], float] = lambda kind: 300.0 if kind == "few" else 100.0,
    bitangents_per_obstacle: Callable[[str], float] = lambda kind: 6.0 if kind == "few" else 30.0,
) -> list[dict[str, Any]]:
    """One ``ok`` row per point; the metrics take (kind, strategy, robots, h, seed).

    Without arguments every metric is shaped like the paper's findings (:func:`paper_like`,
    :func:`paper_like_time`, :func:`paper_like_first_visit`)."""
    distance = distance or paper_like
    time = time or paper_like_time
    first_visit = first_visit or paper_like_first_visit
    rows = []
    for label, kind in maps:
        for strat in strategies:
            for n in robots:
                for h in hs if strat == "distinguishable" else (0,):
                    for s in seeds:
                        t = time(kind, strat, n, h, s)
                        rows.append(
                            {
                                "key": f"{label}-{strat}-{n}-{h}-{s}",
                                "map": label,
                                "map_kind": kind,
                                "robots": n,
                                "strategy": strat,
                                "backtrack": h,
                                "seed": s,
                                "status": "ok",
                                "coverage": 1.0,
                                "obstacles": 10,
                                "obstacles_reachable": 10,
                                "obstacles_circumnavigated": 10,
                                "bitangents": 10 * bitangents_per_obstacle(kind),
                                "cumulative_distance": distance(kind, strat, n, h, s),
                                "distance_all_obstacles_circumnavigated": first_visit(
                                    kind, strat, n, h, s
                                ),
                                "execution_time": t,
                                "time_all_obstacles_circumnavigated": t * 0.4,
                                "lower_bounds.perimeters": perimeter(kind),
                            }
                        )
    return rows


def _h_cost(kind: str, h: int) -> float:
    if kind == "chain":
        return 1.0 + 0.05 * h  # backtracking neither helps nor costs much
    if kind == "world":
        return {0: 1.2, 1: 1.1, 2: 1.0, 3: 1.05}[h]  # h = 2 best (Fig 11)
    return {0: 1.2, 1: 1.0, 2: 1.1, 3: 1.15}[h]  # h = 1 best, deeper costs more (Fig 9)


def paper_like(kind: str, strat: str, n: int, h: int, seed: int) -> float:
    """Distances shaped like the paper's: h = 1 best on grid and few, h = 2 on the world, no
    effect of h on the chain, few > grid, growing with the number of robots."""
    base = {"grid": 1000.0, "few": 3000.0, "chain": 2000.0, "world": 1500.0}[kind]
    s = 1.0 + 0.004 * seed
    return (
        base * _h_cost(kind, h) * (1 + n / 100) * s * (3.0 if strat == "indistinguishable" else 1.0)
    )


def paper_like_first_visit(kind: str, strat: str, n: int, h: int, seed: int) -> float:
    """First-visit distances: higher on the grid than on the few map (Fig 14)."""
    return paper_like(kind, strat, n, h, seed) * (0.8 if kind == "grid" else 0.1)


def paper_like_time(kind: str, strat: str, n: int, h: int, seed: int) -> float:
    """Times that fall with more robots, then flatten (not on the chain); best h = 1 on grid and
    few, h = 0 on world and chain; indistinguishable slower, and slower on few than on grid."""
    t = 2500.0 if kind == "chain" else 500.0 + 2000.0 / n
    hf = (
        {0: 1.0, 1: 1.2, 2: 1.3, 3: 1.4}
        if kind in ("chain", "world")
        else {0: 1.2, 1: 1.0, 2: 1.05, 3: 1.1}
    )
    k = 1.0 if kind != "few" else 1.5
    return t * hf[h] * k * (1 + 0.01 * seed) * (2.0 if strat == "indistinguishable" else 1.0)


def experiment_rows(
    *,
    video1: Iterable[bool] = (True, True),
    video2: Iterable[tuple[float, float]] = ((100.0, 300.0), (110.0, 290.0)),
    ranges: Iterable[tuple[float, int, int, int, float]] = (
        (2.0, 10, 4, 4, 0.5),
        (4.0, 10, 10, 10, 0.8),
        (8.0, 10, 10, 10, 0.95),
    ),
) -> list[dict[str, Any]]:
    """Rows of the plan's experiment groups: video 1 (complete or not per seed), video 2
    ((distinguishable, indistinguishable) time per seed), bounded range ((R, obstacles,
    reachable, circumnavigated, coverage) per run)."""
    rows: list[dict[str, Any]] = []
    for s, done in enumerate(video1):
        rows.append(
            {
                "key": f"v1-{s}",
                "group": "video1",
                "map": "grid:225",
                "map_kind": "grid",
                "robots": 200,
                "strategy": "distinguishable",
                "backtrack": 1,
                "seed": s,
                "status": "ok" if done else "incomplete",
                "coverage": 1.0 if done else 0.9,
                "obstacles": 225,
                "obstacles_circumnavigated": 225 if done else 200,
                "execution_time": 500.0,
            }
        )
    for s, (td, ti) in enumerate(video2):
        for strat, t in (("distinguishable", td), ("indistinguishable", ti)):
            rows.append(
                {
                    "key": f"v2-{strat}-{s}",
                    "group": "video2",
                    "map": "grid:144",
                    "map_kind": "grid",
                    "robots": 576,
                    "strategy": strat,
                    "backtrack": 1,
                    "seed": s,
                    "status": "ok",
                    "execution_time": t,
                }
            )
    for i, (r, obstacles, reach, circ, cov) in enumerate(ranges):
        rows.append(
            {
                "key": f"range-{i}",
                "group": "range",
                "sensor_range": r,
                "map": "grid:16",
                "map_kind": "grid",
                "robots": 10,
                "strategy": "distinguishable",
                "backtrack": 1,
                "seed": 0,
                "status": "ok" if circ == reach else "incomplete",
                "obstacles": obstacles,
                "obstacles_reachable": reach,
                "obstacles_circumnavigated": circ,
                "coverage": cov,
            }
        )
    return rows
