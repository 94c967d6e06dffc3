"""Sec 6.1's findings (distinguishable obstacles, Figs 8-12 and the end of Sec 6.3)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

from circumnav.deploy.findings.rules import (
    Finding,
    best,
    by_robots_h,
    effect,
    failed_share,
    fmt,
    higher,
    lower,
    no_data,
    per_seed,
    pick_map,
    trend,
)
from circumnav.deploy.plot import Stat

Rows = Sequence[Mapping[str, Any]]
DIST = "distinguishable"


def saturation(series: Mapping[int, Stat]) -> int | None:
    """The smallest robot count from which every larger team's mean is within 2 % of its own
    (more robots change nothing any more), or None when the last two counts still differ."""
    ns = sorted(series)
    for i, n in enumerate(ns[:-1]):
        ref = series[n].mean
        if all(abs(series[m].mean - ref) <= 0.02 * abs(ref) for m in ns[i + 1 :]):
            return n
    return None


def _saturation_note(data: Mapping[int, Mapping[int, Stat]], what: str) -> str:
    hs = sorted({h for d in data.values() for h in d})
    parts = []
    for h in hs:
        sat = saturation({n: d[h] for n, d in data.items() if h in d})
        parts.append(f"h = {h} from {sat} robots" if sat is not None else f"h = {h} never")
    return f"{what} stops changing with more robots at " + ", ".join(parts)


def _best_h(rows: Rows, kind: str, wanted: set[int], code: str, ref: str, claim: str) -> Finding:
    mp = pick_map(rows, kind, DIST)
    data = by_robots_h(rows, mp, "cumulative_distance") if mp else {}
    counts = [n for n in sorted(data) if len(data[n]) >= 2 and wanted & set(data[n])]
    if not counts:
        return no_data(code, ref, claim, f"{kind} runs with several h")
    parts, agree = [], 0
    for n in counts:
        b = best(data[n])
        agree += b in wanted
        means = ", ".join(f"h{h} {fmt(s.mean)}" for h, s in sorted(data[n].items()))
        parts.append(f"{n} robots: best h = {b} ({means})")
    target = " or ".join(str(h) for h in sorted(wanted))
    here = f"on {mp} h = {target} is best at {agree} of {len(counts)} robot counts"
    why = ""
    if failed_share(agree, len(counts)):
        wins = {h: sum(best(data[n]) == h for n in counts) for h in sorted(data[counts[0]])}
        why = (
            "best h per robot count: "
            + ", ".join(f"h = {h} at {k}" for h, k in wins.items() if k)
            + "; "
            + _saturation_note(data, "the distance")
        )
    return Finding(code, ref, claim, agree, len(counts), here, "; ".join(parts), why)


def h1_best_on_grid(rows: Rows) -> Finding:
    """Fig 9a: on the grid, h = 1 has the smallest distance; units are robot counts."""
    claim = (
        "Backtracking with h = 1 gives the smallest cumulative distance (map with many bitangents)."
    )
    return _best_h(rows, "grid", {1}, "9a-h1", "Sec 6.1, Fig 9a", claim)


def h1_best_on_few(rows: Rows) -> Finding:
    """Fig 9b: on the few-bitangents map, h = 1 has the smallest distance."""
    claim = (
        "Backtracking with h = 1 gives the smallest cumulative distance (map with few bitangents)."
    )
    return _best_h(rows, "few", {1}, "9b-h1", "Sec 6.1, Fig 9b", claim)


def h23_best_on_world(rows: Rows) -> Finding:
    """Fig 11: on the world map, h = 2 or 3 has the smallest distance."""
    claim = (
        "On the world map (start in America, occluded obstacles) h = 2 or 3 gives the "
        "smallest distance."
    )
    return _best_h(rows, "world", {2, 3}, "11-h23", "Sec 6.1, Fig 11", claim)


def deeper_backtracking_costs(rows: Rows) -> Finding:
    """Fig 9: raising h beyond 1 raises the distance (more obstacles visited by several teams).
    Units: (map, robot count, step h -> h + 1 for h >= 1) on grid and few; a unit agrees when the
    higher h costs more (:func:`higher`)."""
    code, ref = "9-deeper", "Sec 6.1, Fig 9"
    claim = (
        "Increasing h beyond 1 increases the distance (obstacles visited by more than one team)."
    )
    parts, agree, units = [], 0, 0
    ratios: list[float] = []
    for kind in ("grid", "few"):
        mp = pick_map(rows, kind, DIST)
        data = by_robots_h(rows, mp, "cumulative_distance") if mp else {}
        for n in sorted(data):
            hs = sorted(h for h in data[n] if h >= 1)
            for a, b in itertools.pairwise(hs):
                units += 1
                ratios.append(data[n][b].mean / data[n][a].mean)
                up = higher(data[n][b], data[n][a])
                agree += up
                parts.append(
                    f"{mp} {n} robots h{a}→h{b}: {fmt(data[n][a].mean)}→{fmt(data[n][b].mean)}"
                    + (" (rises)" if up else "")
                )
    if not units:
        return no_data(code, ref, claim, "grid or few runs with two heights h >= 1")
    here = f"the distance rises with h at {agree} of {units} steps h → h + 1 (h ≥ 1)"
    why = ""
    if failed_share(agree, units):
        why = f"the distance ratio h + 1 over h ranges {min(ratios):.3g}–{max(ratios):.3g}"
    return Finding(code, ref, claim, agree, units, here, "; ".join(parts), why)


def many_bitangents_cheaper(rows: Rows) -> Finding:
    """Fig 9: the many-bitangents map costs less distance than the few-bitangents map. Units:
    (robots, h) pairs run on both; a unit agrees when few's distance is :func:`higher`."""
    code, ref = "9-many-vs-few", "Sec 6.1, Fig 9"
    claim = "The map with many bitangents costs less distance than the map with few bitangents."
    g, f = pick_map(rows, "grid", DIST), pick_map(rows, "few", DIST)
    if g is None or f is None:
        return no_data(code, ref, claim, "distinguishable runs on both a grid and a few map")
    dg = by_robots_h(rows, g, "cumulative_distance")
    df = by_robots_h(rows, f, "cumulative_distance")
    pairs = [(n, h) for n in sorted(set(dg) & set(df)) for h in sorted(set(dg[n]) & set(df[n]))]
    if not pairs:
        return no_data(code, ref, claim, f"(robots, h) run on both {g} and {f}")
    agree = sum(higher(df[n][h], dg[n][h]) for n, h in pairs)
    ratios = [df[n][h].mean / dg[n][h].mean for n, h in pairs]
    here = f"{f} costs more than {g} at {agree} of {len(pairs)} (robots, h) pairs"
    ev = f"distance ratio {f}/{g} from {min(ratios):.2g} to {max(ratios):.2g}"
    why = ""
    if failed_share(agree, len(pairs)):
        lose = [f"{n} robots h{h}" for n, h in pairs if not higher(df[n][h], dg[n][h])]
        why = f"{f} is not dearer at {', '.join(lose[:8])}" + (" …" if len(lose) > 8 else "")
        # How far each map's runs are from their lower bound (perimeters + spanning tree):
        # the share of the distance that is travel beyond circumnavigating once.
        rg, rf = by_robots_h(rows, g, "distance_ratio"), by_robots_h(rows, f, "distance_ratio")
        mg = [rg[n][h].mean for n, h in pairs if n in rg and h in rg[n]]
        mf = [rf[n][h].mean for n, h in pairs if n in rf and h in rf[n]]
        if mg and mf:
            why += (
                f"; distance over its lower bound: {g} {min(mg):.3g}–{max(mg):.3g}, "
                f"{f} {min(mf):.3g}–{max(mf):.3g}"
            )
    return Finding(code, ref, claim, agree, len(pairs), here, ev, why)


def _map_ratio(
    rows: Rows, code: str, ref: str, claim: str, num: str, den: str, value: Any, least: float
) -> Finding:
    """Per seed: ``value(rows, map, seed)`` of map kind ``num`` over that of ``den`` at least
    ``least``."""
    a, b = pick_map(rows, num, DIST), pick_map(rows, den, DIST)
    if a is None or b is None:
        return no_data(code, ref, claim, f"runs on both a {num} and a {den} map")
    va, vb = value(rows, a), value(rows, b)
    seeds = sorted(set(va) & set(vb))
    if not seeds:
        return no_data(code, ref, claim, f"seed run on both {a} and {b}")
    ratios = {s: va[s] / vb[s] for s in seeds if vb[s] > 0}
    agree = sum(r >= least for r in ratios.values())
    here = (
        f"{a} / {b} = {min(ratios.values()):.3g}–{max(ratios.values()):.3g} "
        f"(at least {least:g} at {agree} of {len(ratios)} seeds)"
    )
    ev = "; ".join(f"seed {s}: {a} {fmt(va[s])}, {b} {fmt(vb[s])}" for s in seeds)
    return Finding(code, ref, claim, agree, len(ratios), here, ev)


def few_perimeters_much_larger(rows: Rows) -> Finding:
    """Sec 6.1: the few-bitangents map's obstacle perimeters are much larger (at least 2× the
    grid's in total, per seed)."""
    claim = (
        "The obstacles of the few-bitangents map have much larger perimeters (the reason "
        "for its higher distance)."
    )

    def total(rows: Rows, mp: str) -> dict[int, float]:
        return per_seed(rows, mp, "lower_bounds.perimeters")

    return _map_ratio(rows, "8-perimeters", "Sec 6.1, Fig 8", claim, "few", "grid", total, 2.0)


def grid_has_many_bitangents(rows: Rows) -> Finding:
    """Fig 8 / Sec 6.2: the grid has many bitangents per obstacle, the few map few (the grid's
    bitangents per obstacle at least 2× the few map's, per seed)."""
    claim = (
        "The map of Fig 8a has many bitangents with respect to the number of obstacles, Fig 8b few."
    )

    def per_obstacle(rows: Rows, mp: str) -> dict[int, float]:
        b, o = per_seed(rows, mp, "bitangents"), per_seed(rows, mp, "obstacles")
        return {s: b[s] / o[s] for s in b if o.get(s)}

    return _map_ratio(
        rows, "8-bitangents", "Sec 6.1-6.2, Fig 8", claim, "grid", "few", per_obstacle, 2.0
    )


def no_backtracking_gain_on_chain(rows: Rows) -> Finding:
    """Fig 10: on the chain, backtracking does not help. Units: robot counts; a unit agrees when
    every h >= 1 has :func:`effect` ``none`` against h = 0 (neither helps nor costs over 2×)."""
    code, ref = "10-chain", "Sec 6.1, Fig 10"
    claim = "On the chain map backtracking does not help to reduce the distance."
    mp = pick_map(rows, "chain", DIST)
    data = by_robots_h(rows, mp, "cumulative_distance") if mp else {}
    counts = [n for n in sorted(data) if 0 in data[n] and len(data[n]) >= 2]
    if not counts:
        return no_data(code, ref, claim, "chain runs with h = 0 and another h")
    parts: list[str] = []
    agree, effects = 0, list[str]()
    for n in counts:
        h0 = data[n][0]
        eff = {h: effect(h0, s) for h, s in data[n].items() if h > 0}
        effects += eff.values()
        agree += all(e == "none" for e in eff.values())
        parts.append(
            f"{n} robots: h0 {fmt(h0.mean)}, "
            + ", ".join(f"h{h} ×{data[n][h].mean / h0.mean:.3g} ({e})" for h, e in eff.items())
        )
    here = (
        f"on {mp} backtracking neither helps nor costs over 2× at {agree} of {len(counts)}"
        f" robot counts"
    )
    why = ""
    if failed_share(agree, len(counts)):
        ratios = [data[n][h].mean / data[n][0].mean for n in counts for h in data[n] if h > 0]
        why = (
            f"h ≥ 1 helps in {effects.count('helps')} and costs over 2× in "
            f"{effects.count('harms')} of {len(effects)} (robots, h) cases; h ≥ 1 costs "
            f"×{min(ratios):.3g}–×{max(ratios):.3g} the distance of h = 0"
        )
    return Finding(code, ref, claim, agree, len(counts), here, "; ".join(parts), why)


def _time_series(rows: Rows, kinds: Sequence[str]) -> dict[tuple[str, int], dict[int, Stat]]:
    out: dict[tuple[str, int], dict[int, Stat]] = {}
    for kind in kinds:
        mp = pick_map(rows, kind, DIST)
        if mp is None:
            continue
        for n, d in by_robots_h(rows, mp, "execution_time").items():
            for h, s in d.items():
                out.setdefault((mp, h), {})[n] = s
    return out


def pairs(series: Mapping[int, Stat]) -> list[tuple[int, int]]:
    """Every pair of robot counts ``(small, large)`` of a series."""
    ns = sorted(series)
    return [(a, b) for i, a in enumerate(ns) for b in ns[i + 1 :]]


def time_falls_with_robots(rows: Rows) -> Finding:
    """Fig 12: "in general, the execution time decreases as the number of robots increases"
    (grid, few, world). Units: every pair of robot counts of every (map, h) series; a pair agrees
    when the larger team is :func:`lower`."""
    code, ref = "12-time-falls", "Sec 6.1, Fig 12"
    claim = (
        "In general the execution time decreases as the number of robots increases (all "
        "maps but the chain)."
    )
    series = _time_series(rows, ("grid", "few", "world"))
    parts, agree, units = [], 0, 0
    for (mp, h), s in sorted(series.items()):
        ps = pairs(s)
        k = sum(lower(s[b], s[a]) for a, b in ps)
        agree, units = agree + k, units + len(ps)
        parts.append(f"{mp} h{h}: {trend(s)} (larger team faster in {k} of {len(ps)} pairs)")
    if not units:
        return no_data(code, ref, claim, "distinguishable series with two robot counts")
    here = f"a larger team is faster in {agree} of {units} pairs of robot counts"
    why = ""
    if failed_share(agree, units):
        why = "; ".join(
            f"{mp} h{h}: time stops falling at {saturation(s)} robots"
            for (mp, h), s in sorted(series.items())
            if saturation(s) is not None
        )
    return Finding(code, ref, claim, agree, units, here, "; ".join(parts), why)


def chain_time_flat(rows: Rows) -> Finding:
    """Fig 12c: on the chain more robots do not reduce the execution time. Units: pairs of robot
    counts of every chain (h) series; a pair agrees when the larger team's time has
    :func:`effect` ``none`` against the smaller's."""
    code, ref = "12c-chain-time", "Sec 6.1, Fig 12c"
    claim = "On the chain map more robots do not reduce the execution time."
    series = _time_series(rows, ("chain",))
    parts, agree, units = [], 0, 0
    for (mp, h), s in sorted(series.items()):
        ps = pairs(s)
        k = sum(effect(s[a], s[b]) == "none" for a, b in ps)
        agree, units = agree + k, units + len(ps)
        parts.append(f"{mp} h{h}: {trend(s)}")
    if not units:
        return no_data(code, ref, claim, "chain series with two robot counts")
    here = f"more robots neither help nor cost over 2× in {agree} of {units} pairs"
    return Finding(code, ref, claim, agree, units, here, "; ".join(parts))


def _best_time_h(rows: Rows, kinds: Sequence[str], wanted: set[int]) -> tuple[int, int, list[str]]:
    agree, units, parts = 0, 0, list[str]()
    for kind in kinds:
        mp = pick_map(rows, kind, DIST)
        data = by_robots_h(rows, mp, "execution_time") if mp else {}
        for n in sorted(data):
            if len(data[n]) < 2 or not wanted & set(data[n]):
                continue
            b = best(data[n])
            units += 1
            agree += b in wanted
            parts.append(f"{mp} {n} robots: best h = {b}")
    return agree, units, parts


def time_best_h12_on_grid_few(rows: Rows) -> Finding:
    """Fig 12a, b: the best execution time is at h = 1 or 2. Units: (map, robots), grid and few."""
    code, ref = "12ab-time-h12", "Sec 6.1, Fig 12a-b"
    claim = (
        "On the maps of Fig 8 the best execution time is at h = 1 or 2, depending on the "
        "number of robots."
    )
    agree, units, parts = _best_time_h(rows, ("grid", "few"), {1, 2})
    if not units:
        return no_data(code, ref, claim, "grid or few runs with several h")
    here = f"best time at h = 1 or 2 at {agree} of {units} (map, robots)"
    return Finding(code, ref, claim, agree, units, here, "; ".join(parts), _best_tally(parts))


def time_best_h0_on_world_chain(rows: Rows) -> Finding:
    """Fig 12c, d: the best execution time is at h = 0. Units: (map, robots), world and chain."""
    code, ref = "12cd-time-h0", "Sec 6.1, Fig 12c-d"
    claim = "On the world and chain maps the best execution time is without backtracking (h = 0)."
    agree, units, parts = _best_time_h(rows, ("world", "chain"), {0})
    if not units:
        return no_data(code, ref, claim, "world or chain runs with several h")
    here = f"best time at h = 0 at {agree} of {units} (map, robots)"
    return Finding(code, ref, claim, agree, units, here, "; ".join(parts), _best_tally(parts))


def _best_tally(parts: Sequence[str]) -> str:
    """How often each h was the fastest, per map (from :func:`_best_time_h`'s lines)."""
    tally: dict[str, dict[str, int]] = {}
    for p in parts:
        mp, _, rest = p.partition(" ")
        h = rest.rsplit("h = ", 1)[-1]
        tally.setdefault(mp, {}).setdefault(h, 0)
        tally[mp][h] += 1
    return "; ".join(
        f"{mp}: fastest at " + ", ".join(f"h = {h} {k}×" for h, k in sorted(t.items()))
        for mp, t in tally.items()
    )


def series_shape(series: Mapping[int, Stat]) -> tuple[bool, bool]:
    """(falls, levels off) of a time series over robot counts. Falls: the largest team is
    :func:`lower` than the smallest. Levels off: the relative drop per doubling of robots over
    the last step is less than half of that over the first step."""
    ns = sorted(series)
    (n0, n1), (na, nb) = ns[:2], ns[-2:]
    t0, t1, ta, tb = (series[n].mean for n in (n0, n1, na, nb))
    first = (t0 - t1) / t0 / math.log2(n1 / n0) if t0 > 0 else 0.0
    last = (ta - tb) / ta / math.log2(nb / na) if ta > 0 else 0.0
    return lower(series[nb], series[n0]), last < first / 2


def time_levels_off(rows: Rows) -> Finding:
    """Sec 6.3 (end): for point robots the time decreases until a constant value is reached.
    Units: (map, strategy, h) series with at least three robot counts on every map but the chain
    (the paper's exception); a series agrees when it falls and levels off (:func:`series_shape`)."""
    code, ref = "6.3-levels-off", "Sec 6.3, Figs 12, 15"
    claim = (
        "For point robots the execution time decreases with more robots until it reaches "
        "a constant value."
    )
    parts, agree, units = [], 0, 0
    for strategy in (DIST, "indistinguishable"):
        for kind in ("grid", "few", "world"):
            mp = pick_map(rows, kind, strategy)
            data = by_robots_h(rows, mp, "execution_time", strategy) if mp else {}
            for h in sorted({h for d in data.values() for h in d}):
                s = {n: d[h] for n, d in data.items() if h in d}
                if len(s) < 3:
                    continue
                falls, levels = series_shape(s)
                units += 1
                agree += falls and levels
                tag = (
                    "falls, levels off"
                    if falls and levels
                    else ("falls" if falls else "does not fall")
                )
                parts.append(f"{mp} {strategy[:5]} h{h}: {trend(s)} ({tag})")
    if not units:
        return no_data(code, ref, claim, "series with three or more robot counts")
    here = f"{agree} of {units} series fall, then level off"
    return Finding(
        code,
        ref,
        claim,
        agree,
        units,
        here,
        "; ".join(parts),
        why="; ".join(p for p in parts if not p.endswith("(falls, levels off)")),
    )


CHECKS = (
    grid_has_many_bitangents,
    few_perimeters_much_larger,
    many_bitangents_cheaper,
    h1_best_on_grid,
    h1_best_on_few,
    deeper_backtracking_costs,
    no_backtracking_gain_on_chain,
    h23_best_on_world,
    time_falls_with_robots,
    chain_time_flat,
    time_best_h12_on_grid_few,
    time_best_h0_on_world_chain,
    time_levels_off,
)
