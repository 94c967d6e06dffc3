"""Synthetic sweep rows for the plot, findings and report tests (no processes)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

Metric = Callable[[str, str, int, int, int], float]


def make_rows(
    *,
    maps: Iterable[tuple[str, str]] = (("grid:16", "grid"), ("few:4", "few"), ("chain:4", "chain")),
    strategies: Iterable[str] = ("distinguishable", "indistinguishable"),
    robots: Iterable[int] = (5, 10, 20, 50),
    hs: Iterable[int] = (0, 1, 2, 3),
    seeds: Iterable[int] = (0, 1, 2),
    distance: Metric,
    time: Metric,
    perimeter: Callable[[str], float] = lambda kind: 100.0,
) -> list[dict[str, Any]]:
    """One ``ok`` row per point; ``distance``/``time`` take (kind, strategy, robots, h, seed)."""
    rows = []
    for label, kind in maps:
        for strat in strategies:
            for n in robots:
                for h in hs if strat == "distinguishable" else (0,):
                    for s in seeds:
                        d = distance(kind, strat, n, h, s)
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
                                "cumulative_distance": d,
                                "distance_all_obstacles_circumnavigated": d * 0.5,
                                "execution_time": t,
                                "time_all_obstacles_circumnavigated": t * 0.4,
                                "lower_bounds.perimeters": perimeter(kind),
                            }
                        )
    return rows


def paper_like(kind: str, strat: str, n: int, h: int, seed: int) -> float:
    """Distances shaped like the paper's: h = 1 best except on the chain, few > grid."""
    base = {"grid": 1000.0, "few": 3000.0, "chain": 2000.0, "world": 1500.0}[kind]
    hcost = 1.0 + 0.05 * h if kind == "chain" else {0: 1.2, 1: 1.0, 2: 1.1, 3: 1.15}[h]
    s = 1.0 + 0.004 * seed
    return base * hcost * (1 + n / 100) * s * (3.0 if strat == "indistinguishable" else 1.0)


def paper_like_time(kind: str, strat: str, n: int, h: int, seed: int) -> float:
    """Times that fall with more robots, then flatten; indistinguishable slower."""
    t = 500.0 + 2000.0 / n
    return t * (1 + 0.01 * seed) * (2.0 if strat == "indistinguishable" else 1.0)
