"""The paper's qualitative findings (Sec 6), each checked against a sweep's table.

Every check is computed from the completed runs (``status == ok``) and returns a :class:`Finding`:
whether the claim holds here (``None`` when the table lacks the runs to decide), the numbers it was
decided on, and, when it does not hold, the reasons this implementation or these maps may differ
from the paper's. Nothing here is tuned to make a claim hold; the thresholds are stated in each
check's docstring and in the report.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from circumnav.deploy.plot import Stat, group, usable

#: A difference smaller than this fraction of the larger mean counts as no difference.
TOLERANCE = 0.02


@dataclass(frozen=True)
class Finding:
    """One claim of the paper and what this table says about it."""

    code: str
    claim: str
    holds: bool | None
    evidence: str
    why_different: str = ""

    @property
    def verdict(self) -> str:
        return {True: "holds", False: "does not hold", None: "not enough data"}[self.holds]


def _pick_map(rows: Sequence[Mapping[str, Any]], kind: str, strategy: str) -> str | None:
    """The label of the map of ``kind`` with the most completed runs of ``strategy``."""
    c = Counter(
        str(r["map"]) for r in rows if r.get("map_kind") == kind and r.get("strategy") == strategy
    )
    return c.most_common(1)[0][0] if c else None


def _dist_by_n_h(
    rows: Sequence[Mapping[str, Any]], mp: str, metric: str
) -> dict[int, dict[int, Stat]]:
    data = group(
        rows,
        ("robots", "backtrack"),
        metric,
        lambda r: r.get("map") == mp and r.get("strategy") == "distinguishable",
    )
    out: dict[int, dict[int, Stat]] = {}
    for (n, h), s in data.items():
        out.setdefault(int(n), {})[int(h)] = s
    return out


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _majority(k: int, n: int) -> bool:
    return n > 0 and k * 2 > n


def finding_h1_best_on_grid(rows: Sequence[Mapping[str, Any]]) -> Finding:
    """(a) On the grid map, h = 1 has the smallest mean cumulative distance at a majority of the
    robot counts that were run with h = 1 and at least one other h."""
    claim = (
        "Backtracking with h = 1 gives the smallest cumulative distance on the map with many "
        "bitangents (grid, Fig 9a)."
    )
    mp = _pick_map(rows, "grid", "distinguishable")
    data = _dist_by_n_h(rows, mp, "cumulative_distance") if mp else {}
    counts = [n for n in sorted(data) if 1 in data[n] and len(data[n]) >= 2]
    if not counts:
        return Finding("a", claim, None, "no grid runs with h = 1 and another h")
    parts, wins = [], 0
    for n in counts:
        best = min(data[n], key=lambda h: data[n][h].mean)
        wins += best == 1
        means = ", ".join(f"h{h} {_fmt(s.mean)}" for h, s in sorted(data[n].items()))
        parts.append(f"{n} robots: best h = {best} ({means})")
    holds = _majority(wins, len(counts))
    ev = f"on {mp}, h = 1 is best at {wins} of {len(counts)} robot counts. " + "; ".join(parts)
    why = (
        ""
        if holds
        else "The grid generator's lattice (squares and diamonds 4 units apart) need not give the "
        "paper's Fig 8a bitangent structure, so more than one hop may separate most obstacles "
        "and a deeper regrouping (larger h) can pay; with few robots teams stop splitting early "
        "and h changes little; the rendezvous rules refine the paper's description "
        "(docs/algorithms.md); and with few seeds the means are noisy."
    )
    return Finding("a", claim, holds, ev, why)


def finding_no_backtrack_gain_on_chain(rows: Sequence[Mapping[str, Any]]) -> Finding:
    """(b) On the chain map, backtracking "helps" at a robot count when the best h >= 1 mean is
    below the h = 0 mean by more than :data:`TOLERANCE` and, with several seeds, their 95 % CIs
    do not overlap. The claim holds when it helps at no more than half of the robot counts."""
    claim = "Backtracking does not help on the chain map (Fig 10)."
    mp = _pick_map(rows, "chain", "distinguishable")
    data = _dist_by_n_h(rows, mp, "cumulative_distance") if mp else {}
    counts = [n for n in sorted(data) if 0 in data[n] and len(data[n]) >= 2]
    if not counts:
        return Finding("b", claim, None, "no chain runs with h = 0 and another h")
    parts, helps = [], 0
    for n in counts:
        h0 = data[n][0]
        hb, sb = min(((h, s) for h, s in data[n].items() if h > 0), key=lambda hs: hs[1].mean)
        better = sb.mean < h0.mean * (1 - TOLERANCE) and sb.mean + sb.ci < h0.mean - h0.ci
        helps += better
        change = sb.mean / h0.mean - 1 if h0.mean else 0.0
        parts.append(
            f"{n} robots: h0 {_fmt(h0.mean)}, best h >= 1 is h = {hb} {_fmt(sb.mean)} "
            f"({change:+.1%} vs h0{', helps' if better else ''})"
        )
    holds = helps * 2 <= len(counts)
    ev = f"on {mp}, backtracking helps at {helps} of {len(counts)} robot counts. " + "; ".join(
        parts
    )
    why = (
        ""
        if holds
        else "Our chain generator guarantees only that the obstacle bitangent graph is a path; "
        "regrouping at a parent can still stop robots from walking to the far end of the chain "
        "when the team there has already finished it, which this implementation's rendezvous "
        "exchange lets them learn earlier than the paper's simulator may have."
    )
    return Finding("b", claim, holds, ev, why)


def _series_shape(points: Sequence[tuple[int, float]]) -> tuple[bool, bool]:
    """(falls, levels off) of a time series over sorted robot counts.

    Falls: the time at the largest count is at least 10 % below the time at the smallest.
    Levels off: the relative drop per doubling of robots over the last step is less than half of
    that over the first step."""
    (n0, t0), (n1, t1) = points[0], points[1]
    (na, ta), (nb, tb) = points[-2], points[-1]
    falls = tb < 0.9 * t0
    first = (t0 - t1) / t0 / math.log2(n1 / n0) if t0 > 0 else 0.0
    last = (ta - tb) / ta / math.log2(nb / na) if ta > 0 else 0.0
    return falls, last < first / 2


def finding_time_falls_then_levels(rows: Sequence[Mapping[str, Any]]) -> Finding:
    """(c) Over every (map, strategy, h) series with at least three robot counts, on every map
    but the chain (the paper's own exception), execution time falls and then levels off (see
    :func:`_series_shape`) in a majority of series."""
    claim = "Execution time falls as point robots are added, then levels off (Figs 12, 15)."
    data = group(rows, ("map_kind", "map", "strategy", "backtrack", "robots"), "execution_time")
    series: dict[tuple[Any, ...], list[tuple[int, float]]] = {}
    for (kind, mp, strat, h, n), s in data.items():
        series.setdefault((kind, mp, strat, h), []).append((int(n), s.mean))
    parts, ok, tested, chain_ok, chain_n = [], 0, 0, 0, 0
    for key in sorted(series, key=str):
        pts = sorted(series[key])
        if len(pts) < 3:
            continue
        falls, levels = _series_shape(pts)
        kind, mp, strat, h = key
        if kind == "chain":
            chain_n += 1
            chain_ok += falls
            continue
        tested += 1
        ok += falls and levels
        trend = " → ".join(f"{n}:{_fmt(t)}" for n, t in pts)
        tag = "falls, levels off" if falls and levels else ("falls" if falls else "does not fall")
        parts.append(f"{mp} {strat[:5]} h{h}: {trend} ({tag})")
    if not tested:
        return Finding("c", claim, None, "no series with three or more robot counts")
    holds = _majority(ok, tested)
    ev = f"{ok} of {tested} series fall then level off. " + "; ".join(parts)
    if chain_n:
        ev += f". Chain map (the paper's exception): time falls in {chain_ok} of {chain_n} series."
    why = (
        ""
        if holds
        else "With only a few robot counts (e.g. --quick's 5, 10, 20) the flat tail may not be "
        "reached yet, or the first step may already be flat; small maps run out of obstacles "
        "to share before the team is large; execution time is the last robot's finish, which "
        "includes waiting at rendezvous, so more robots can also mean longer waits."
    )
    return Finding("c", claim, holds, ev, why)


def finding_indistinguishable_slower(rows: Sequence[Mapping[str, Any]]) -> Finding:
    """(d) At a majority of the (map, robot count) pairs run with both kinds of obstacles, the
    indistinguishable execution time exceeds the distinguishable one at h = 0 (no backtracking,
    like Sec 4's strategy; the lowest h run when h = 0 was not)."""
    claim = (
        "Indistinguishable obstacles take longer to explore than distinguishable ones "
        "(Figs 16, 17)."
    )
    data = group(rows, ("map", "strategy", "backtrack", "robots"), "execution_time")
    pairs, slower, parts = 0, 0, []
    for mp, n in sorted({(k[0], k[3]) for k in data}, key=str):
        ind = data.get((mp, "indistinguishable", 0, n))
        hs = sorted(k[2] for k in data if k[0] == mp and k[1] == "distinguishable" and k[3] == n)
        if ind is None or not hs:
            continue
        dist = data[(mp, "distinguishable", hs[0], n)]
        pairs += 1
        slower += ind.mean > dist.mean
        parts.append(
            f"{mp} {n} robots: indist {_fmt(ind.mean)} vs dist h{hs[0]} {_fmt(dist.mean)} "
            f"(× {ind.mean / dist.mean:.2g})"
        )
    if not pairs:
        return Finding("d", claim, None, "no map with both kinds of obstacles at the same count")
    holds = _majority(slower, pairs)
    ev = f"indistinguishable is slower at {slower} of {pairs} pairs. " + "; ".join(parts)
    why = (
        ""
        if holds
        else "Sec 4's strategy must travel every bitangent before a robot knows it is done, so "
        "it is normally slower; a faster result here would point at a map with very few "
        "bitangents, or at distinguishable runs slowed by waiting at rendezvous."
    )
    return Finding("d", claim, holds, ev, why)


def finding_few_costs_more(rows: Sequence[Mapping[str, Any]]) -> Finding:
    """(e) At a majority of the (robot count, h) pairs run on both, the distinguishable
    cumulative distance on the few-bitangents map exceeds that on the grid map."""
    claim = "The map with few bitangents (Fig 8b) costs more distance than the grid (Fig 8a)."
    g = _pick_map(rows, "grid", "distinguishable")
    f = _pick_map(rows, "few", "distinguishable")
    if g is None or f is None:
        return Finding("e", claim, None, "no distinguishable runs on both a grid and a few map")
    dg, df = (
        _dist_by_n_h(rows, g, "cumulative_distance"),
        _dist_by_n_h(rows, f, "cumulative_distance"),
    )
    pairs = [(n, h) for n in sorted(set(dg) & set(df)) for h in sorted(set(dg[n]) & set(df[n]))]
    if not pairs:
        return Finding("e", claim, None, f"no (robots, h) run on both {g} and {f}")
    more = sum(df[n][h].mean > dg[n][h].mean for n, h in pairs)
    ratios = [df[n][h].mean / dg[n][h].mean for n, h in pairs]
    per = _perimeters(rows, (g, f))
    holds = _majority(more, len(pairs))
    ev = (
        f"{f} costs more than {g} at {more} of {len(pairs)} (robots, h) pairs; distance ratio "
        f"few/grid from {min(ratios):.2g} to {max(ratios):.2g}"
    )
    if per:
        ev += "; total obstacle perimeter " + ", ".join(f"{m} {_fmt(p)}" for m, p in per.items())
    why = (
        ""
        if holds
        else "The paper attributes the gap to the few-bitangents map's much longer perimeters; "
        "the two maps here have different obstacle counts and sizes (compare the perimeters "
        "above), so a small few map can cost less in total than a large grid."
    )
    return Finding("e", claim, holds, ev, why)


def _perimeters(rows: Iterable[Mapping[str, Any]], maps: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for r in rows:
        mp, p = r.get("map"), r.get("lower_bounds.perimeters")
        if mp in maps and isinstance(p, (int, float)) and mp not in out:
            out[str(mp)] = float(p)
    return out


CHECKS = (
    finding_h1_best_on_grid,
    finding_no_backtrack_gain_on_chain,
    finding_time_falls_then_levels,
    finding_indistinguishable_slower,
    finding_few_costs_more,
)


def check_findings(rows: Iterable[Mapping[str, Any]]) -> list[Finding]:
    """Every finding of the paper, checked against the completed runs of ``rows``."""
    ok = usable(rows)
    return [check(ok) for check in CHECKS]
