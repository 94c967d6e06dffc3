"""The decision rules every finding shares, fixed before any data was looked at.

A finding is decided over *units* (robot counts, series, pairs of robot counts, seeds, ...). Each
unit either agrees with the paper's claim or not, by one of the comparisons below, and the
verdict is the share of agreeing units:

* ``holds``   -- at least :data:`HOLDS_SHARE` (two thirds) of the units agree;
* ``partly``  -- at least :data:`PARTLY_SHARE` (one third) agree;
* ``differs`` -- fewer agree;
* ``not enough data`` -- the table has no unit to decide on.

A *universal* claim (a theorem, "the strategy circumnavigates every reachable obstacle") holds
only when every unit agrees, and is ``partly`` from two thirds.

Comparisons of two means (:func:`lower`, :func:`effect`) count a difference only when it is
larger than :data:`TOLERANCE` of the reference and, with several seeds, the two 95 % confidence
intervals do not overlap; so noise never makes a claim hold or fail. A claim that something
"does not help" fails both ways (:func:`effect`): when it helps, and when it costs more than
:data:`HARM` times as much -- a catastrophic cost is not "no help" in the paper's sense.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from circumnav.deploy.plot import Stat, group

#: A difference smaller than this fraction of the reference mean counts as no difference.
TOLERANCE = 0.02
#: "Does not help" fails when the alternative costs more than this many times the reference.
HARM = 2.0
#: Shares of agreeing units for ``holds`` and ``partly``.
HOLDS_SHARE = 2 / 3
PARTLY_SHARE = 1 / 3

RULES_TEXT = (
    "Each finding is decided over units (robot counts, series, pairs, seeds) by a rule fixed in "
    "`circumnav.deploy.findings` before the data: **holds** when at least two thirds of the "
    "units agree with the paper, **partly** when at least one third do, **differs** otherwise. "
    f"Two means differ only by more than {TOLERANCE:.0%} of the reference and with "
    "non-overlapping 95% CIs (several seeds); a claim that something does not help fails both "
    f"when it helps and when it costs more than {HARM:g}× as much. A universal claim (a "
    "theorem, a completeness claim) holds only when every unit agrees."
)


def verdict_of(agree: int, units: int, *, universal: bool = False) -> str:
    """The verdict for ``agree`` of ``units`` agreeing units (see the module docstring)."""
    if units <= 0:
        return "not enough data"
    share = agree / units
    if universal:
        return "holds" if agree == units else ("partly" if share >= HOLDS_SHARE else "differs")
    if share >= HOLDS_SHARE:
        return "holds"
    if share >= PARTLY_SHARE:
        return "partly"
    return "differs"


@dataclass(frozen=True)
class Finding:
    """One claim of the paper and what the table says about it.

    ``code`` is a short stable name, ``ref`` where the paper says it, ``claim`` the paper's
    claim in a sentence, ``agree`` of ``units`` the units that agree, ``here`` a one-line
    summary of what was measured, ``evidence`` the numbers it was decided on, and ``why`` (when
    it does not hold) what was measured about the reason. ``universal`` claims hold only when
    every unit agrees.
    """

    code: str
    ref: str
    claim: str
    agree: int
    units: int
    here: str
    evidence: str = ""
    why: str = ""
    universal: bool = False

    @property
    def verdict(self) -> str:
        return verdict_of(self.agree, self.units, universal=self.universal)

    @property
    def holds(self) -> bool | None:
        """True / False for ``holds`` / anything else; None without data."""
        v = self.verdict
        return None if v == "not enough data" else v == "holds"


def no_data(code: str, ref: str, claim: str, what: str) -> Finding:
    return Finding(code, ref, claim, 0, 0, f"no {what} in the table")


def failed_share(agree: int, units: int) -> bool:
    """Fewer than :data:`HOLDS_SHARE` of the units agree (when a finding explains itself)."""
    return agree < HOLDS_SHARE * units


def separated(a: Stat, b: Stat) -> bool:
    """The 95 % confidence intervals of ``a`` and ``b`` do not overlap (or there is no CI)."""
    if a.n < 2 or b.n < 2:
        return True
    return a.mean + a.ci < b.mean - b.ci or b.mean + b.ci < a.mean - a.ci


def lower(a: Stat, b: Stat) -> bool:
    """``a`` is lower than ``b``: by more than :data:`TOLERANCE` of ``b`` and separated."""
    return a.mean < b.mean * (1 - TOLERANCE) and separated(a, b)


def higher(a: Stat, b: Stat) -> bool:
    """``a`` is higher than ``b``: by more than :data:`TOLERANCE` of ``b`` and separated."""
    return a.mean > b.mean * (1 + TOLERANCE) and separated(a, b)


def effect(base: Stat, other: Stat) -> str:
    """``"helps"`` (other lower), ``"harms"`` (over :data:`HARM` × base) or ``"none"``."""
    if lower(other, base):
        return "helps"
    if other.mean > HARM * base.mean:
        return "harms"
    return "none"


def best(by_key: Mapping[int, Stat]) -> int:
    """The key with the smallest mean (ties: the smallest key)."""
    return min(sorted(by_key), key=lambda k: by_key[k].mean)


def fmt(x: float) -> str:
    return f"{x:.4g}"


# --- selecting rows -------------------------------------------------------------------------


def completed(rows: Iterable[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return [r for r in rows if r.get("status") == "ok"]


def pick_map(rows: Sequence[Mapping[str, Any]], kind: str, strategy: str) -> str | None:
    """The label of the map of ``kind`` with the most runs of ``strategy``."""
    c = Counter(
        str(r["map"]) for r in rows if r.get("map_kind") == kind and r.get("strategy") == strategy
    )
    return c.most_common(1)[0][0] if c else None


def by_robots_h(
    rows: Sequence[Mapping[str, Any]], mp: str, metric: str, strategy: str = "distinguishable"
) -> dict[int, dict[int, Stat]]:
    """``{robots: {h: Stat}}`` of ``metric`` on map ``mp``."""
    data = group(
        rows,
        ("robots", "backtrack"),
        metric,
        lambda r: r.get("map") == mp and r.get("strategy") == strategy,
    )
    out: dict[int, dict[int, Stat]] = {}
    for (n, h), s in data.items():
        out.setdefault(int(n), {})[int(h)] = s
    return out


def by_robots(
    rows: Sequence[Mapping[str, Any]], mp: str, metric: str, strategy: str, h: int = 0
) -> dict[int, Stat]:
    """``{robots: Stat}`` of ``metric`` on map ``mp`` at backtracking height ``h``."""
    return {n: d[h] for n, d in by_robots_h(rows, mp, metric, strategy).items() if h in d}


def per_seed(rows: Sequence[Mapping[str, Any]], mp: str, column: str) -> dict[int, float]:
    """One value of a per-map column (the same in every run of a seed) per seed of ``mp``."""
    out: dict[int, float] = {}
    for r in rows:
        v = r.get(column)
        if r.get("map") == mp and isinstance(v, (int, float)) and not isinstance(v, bool):
            out.setdefault(int(r["seed"]), float(v))
    return out


def trend(series: Mapping[int, Stat]) -> str:
    return " → ".join(f"{n}:{fmt(s.mean)}" for n, s in sorted(series.items()))
