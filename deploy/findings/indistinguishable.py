"""Sec 6.2's findings (indistinguishable obstacles, Figs 14-17)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from circumnav.deploy.findings.distinguishable import pairs
from circumnav.deploy.findings.rules import (
    Finding,
    by_robots,
    by_robots_h,
    fmt,
    higher,
    lower,
    no_data,
    pick_map,
    trend,
)
from circumnav.deploy.plot import Stat

Rows = Sequence[Mapping[str, Any]]
INDIST = "indistinguishable"


def _series(rows: Rows, kind: str, metric: str) -> tuple[str | None, dict[int, Stat]]:
    mp = pick_map(rows, kind, INDIST)
    return mp, (by_robots(rows, mp, metric, INDIST) if mp else {})


def _grid_vs_few(
    rows: Rows, metric: str, code: str, ref: str, claim: str, grid_higher: bool
) -> Finding:
    g, sg = _series(rows, "grid", metric)
    f, sf = _series(rows, "few", metric)
    counts = sorted(set(sg) & set(sf))
    if g is None or f is None or not counts:
        return no_data(code, ref, claim, "indistinguishable runs on both a grid and a few map")
    cmp = higher if grid_higher else lower
    agree = sum(cmp(sg[n], sf[n]) for n in counts)
    word = "higher" if grid_higher else "lower"
    here = f"{g} is {word} than {f} at {agree} of {len(counts)} robot counts"
    ev = "; ".join(f"{n} robots: {g} {fmt(sg[n].mean)}, {f} {fmt(sf[n].mean)}" for n in counts)
    ratios = [sg[n].mean / sf[n].mean for n in counts if sf[n].mean]
    why = _map_facts(rows, g, f) + f"; {g}/{f} ratio {min(ratios):.3g}–{max(ratios):.3g}"
    return Finding(code, ref, claim, agree, len(counts), here, ev, why)


def _span(mp: str | None, s: dict[int, Stat]) -> str:
    lo, hi = min(v.mean for v in s.values()), max(v.mean for v in s.values())
    return f"{mp}: from {fmt(lo)} to {fmt(hi)} over the robot counts ({hi / lo - 1:.1%} apart)"


def _map_facts(rows: Rows, *maps: str) -> str:
    """Bitangents per obstacle and total perimeter of each map (their first seed)."""
    facts = []
    for mp in maps:
        r = next((r for r in rows if r.get("map") == mp), {})
        b, o, p = r.get("bitangents"), r.get("obstacles"), r.get("lower_bounds.perimeters")
        if isinstance(b, (int, float)) and isinstance(o, (int, float)) and o:
            facts.append(f"{mp}: {o:g} obstacles, {b / o:.3g} bitangents per obstacle")
            if isinstance(p, (int, float)):
                facts[-1] += f", perimeter {p:.4g}"
    return "; ".join(facts) or "no map facts in the table"


def first_visit_higher_on_grid(rows: Rows) -> Finding:
    """Fig 14: the distance when every obstacle has been visited once is significantly higher on
    the grid (more bitangents per obstacle) than on the few map. Units: robot counts."""
    claim = (
        "The distance for visiting every obstacle for the first time is significantly higher on "
        "the map with more bitangents per obstacle (Fig 14a) than on Fig 14b's."
    )
    return _grid_vs_few(
        rows,
        "distance_all_obstacles_circumnavigated",
        "14-first-visit",
        "Sec 6.2, Fig 14",
        claim,
        grid_higher=True,
    )


def time_lower_on_grid(rows: Rows) -> Finding:
    """Fig 15: the execution time is lower on the grid than on the few map. Units: robot counts."""
    claim = (
        "The execution time is lower on the map of Fig 8a (one hop between most "
        "obstacles) than on Fig 8b's."
    )
    return _grid_vs_few(
        rows, "execution_time", "15-grid-faster", "Sec 6.2, Fig 15", claim, grid_higher=False
    )


def _pairs_finding(
    rows: Rows, metric: str, up: bool, code: str, ref: str, claim: str, what: str
) -> Finding:
    parts, agree, units = [], 0, 0
    spans: list[tuple[str | None, dict[int, Stat]]] = []
    for kind in ("grid", "few"):
        mp, s = _series(rows, kind, metric)
        spans.append((mp, s))
        ps = pairs(s)
        k = sum((higher if up else lower)(s[b], s[a]) for a, b in ps)
        agree, units = agree + k, units + len(ps)
        if ps:
            parts.append(f"{mp}: {trend(s)} ({k} of {len(ps)} pairs)")
    if not units:
        return no_data(code, ref, claim, "indistinguishable series with two robot counts")
    here = f"a larger team {what} in {agree} of {units} pairs of robot counts"
    why = "; ".join(_span(mp, s) for mp, s in spans if s)
    return Finding(code, ref, claim, agree, units, here, "; ".join(parts), why)


def distance_grows_with_robots(rows: Rows) -> Finding:
    """Fig 14: the distance to travel every bitangent grows with the number of robots, on both
    maps. Units: pairs of robot counts; a pair agrees when the larger team is :func:`higher`."""
    claim = (
        "The distance to travel every bitangent increases with the number of robots, on both maps."
    )
    return _pairs_finding(
        rows,
        "cumulative_distance",
        True,
        "14-distance-grows",
        "Sec 6.2, Fig 14",
        claim,
        "travels more",
    )


def time_falls_with_robots(rows: Rows) -> Finding:
    """Fig 15: the time to travel every bitangent in general decreases with more robots. Units:
    pairs of robot counts; a pair agrees when the larger team is :func:`lower`."""
    claim = (
        "The time to travel every bitangent in general decreases as the number of robots increases."
    )
    return _pairs_finding(
        rows,
        "execution_time",
        False,
        "15-time-falls",
        "Sec 6.2, Fig 15",
        claim,
        "is faster",
    )


def circumnavigated_before_done(rows: Rows) -> Finding:
    """Sec 6.2: every obstacle is circumnavigated well before every bitangent is traveled.
    Units: (map, robots) on grid and few; agrees when the time every obstacle was circumnavigated
    is :func:`lower` than the execution time."""
    code, ref = "15-circ-first", "Sec 6.2, Fig 15"
    claim = "The obstacles are circumnavigated faster than all bitangents are visited."
    parts, agree, units = [], 0, 0
    for kind in ("grid", "few"):
        mp, t_all = _series(rows, kind, "time_all_obstacles_circumnavigated")
        _, t_end = _series(rows, kind, "execution_time")
        for n in sorted(set(t_all) & set(t_end)):
            units += 1
            agree += lower(t_all[n], t_end[n])
            parts.append(f"{mp} {n} robots: {fmt(t_all[n].mean)} of {fmt(t_end[n].mean)}")
    if not units:
        return no_data(code, ref, claim, "indistinguishable runs")
    here = f"circumnavigation done first at {agree} of {units} (map, robots)"
    return Finding(code, ref, claim, agree, units, here, "; ".join(parts))


def indistinguishable_slower(rows: Rows) -> Finding:
    """Figs 16, 17: in general indistinguishable obstacles take longer. Units: (map, robots, h)
    with both strategies on grid and few; agrees when the indistinguishable time is
    :func:`higher` than the distinguishable time at that h."""
    code, ref = "16-17-indist-slower", "Sec 6.2, Figs 16-17"
    claim = "In general it takes longer to explore an environment with indistinguishable obstacles."
    parts, agree, units = [], 0, 0
    for kind in ("grid", "few"):
        mi, ind = _series(rows, kind, "execution_time")
        md = pick_map(rows, kind, "distinguishable")
        if mi is None or md != mi:
            continue
        dist = by_robots_h(rows, md, "execution_time")
        for n in sorted(set(ind) & set(dist)):
            for h, s in sorted(dist[n].items()):
                units += 1
                slower = higher(ind[n], s)
                agree += slower
                parts.append(f"{mi} {n} robots h{h}: ×{ind[n].mean / s.mean:.2g}")
    if not units:
        return no_data(code, ref, claim, "map with both kinds of obstacles")
    here = f"indistinguishable slower at {agree} of {units} (map, robots, h)"
    return Finding(code, ref, claim, agree, units, here, "; ".join(parts))


CHECKS = (
    first_visit_higher_on_grid,
    time_lower_on_grid,
    distance_grows_with_robots,
    time_falls_with_robots,
    circumnavigated_before_done,
    indistinguishable_slower,
)
