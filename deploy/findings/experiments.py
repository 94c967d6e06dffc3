"""Findings of the paper's video experiments, of Sec 6.4 (bounded range) and of Sec 5 checked on
every run of the plan. These checks see every row (also runs that did not complete), because
completing is what some of them are about; each picks its own experiment ``group``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from circumnav.deploy.findings.rules import TOLERANCE, Finding, fmt, no_data
from circumnav.deploy.table import is_baseline, number

Rows = Sequence[Mapping[str, Any]]

#: Experiment groups of the plan (``group`` column).
VIDEO1, VIDEO2, RANGE = "video1", "video2", "range"


def _of(rows: Rows, group: str) -> list[Mapping[str, Any]]:
    return [r for r in rows if r.get("group") == group]


def video1_completes(rows: Rows) -> Finding:
    """Video experiment 1 (Sec 6.4): 200 robots, 225 distinguishable obstacles, h = 1 explore the
    whole environment. Units: seeds; agrees when the run completed (every obstacle
    circumnavigated, every robot finished) with coverage 1."""
    code, ref = "video1", "Sec 6.4, video 1"
    claim = "200 robots with h = 1 explore an environment of 225 distinguishable obstacles."
    runs = _of(rows, VIDEO1)
    if not runs:
        return no_data(code, ref, claim, "video 1 runs")
    agree = sum(
        r.get("status") == "ok" and (number(r.get("coverage")) or 0) >= 1 - 1e-9 for r in runs
    )
    ev = "; ".join(
        f"seed {r.get('seed')}: {r.get('status')}, {r.get('obstacles_circumnavigated')} of "
        f"{r.get('obstacles')} obstacles, time {fmt(number(r.get('execution_time')) or 0)}"
        for r in runs
    )
    here = f"complete with coverage 1 in {agree} of {len(runs)} runs"
    return Finding(code, ref, claim, agree, len(runs), here, ev, universal=True)


def video2_distinguishable_faster(rows: Rows) -> Finding:
    """Video experiment 2 (Sec 6.4): with 576 robots and 144 obstacles, distinguishable obstacles
    are explored faster. Units: seeds run with both; agrees when the indistinguishable execution
    time exceeds the distinguishable one by more than the tolerance."""
    code, ref = "video2", "Sec 6.4, video 2"
    claim = (
        "With 576 robots and 144 obstacles, knowing the obstacles' identity gives a "
        "faster exploration."
    )
    runs = [r for r in _of(rows, VIDEO2) if r.get("status") == "ok"]
    t: dict[tuple[str, int], float] = {}
    for r in runs:
        v = number(r.get("execution_time"))
        if v is not None:
            t[(str(r["strategy"]), int(r["seed"]))] = v
    seeds = sorted(s for (st, s) in t if st == "distinguishable" and ("indistinguishable", s) in t)
    if not seeds:
        return no_data(code, ref, claim, "video 2 runs of both strategies")
    agree = sum(
        t[("indistinguishable", s)] > t[("distinguishable", s)] * (1 + TOLERANCE) for s in seeds
    )
    ev = "; ".join(
        f"seed {s}: distinguishable {fmt(t[('distinguishable', s)])}, "
        f"indistinguishable {fmt(t[('indistinguishable', s)])}"
        for s in seeds
    )
    here = f"distinguishable faster in {agree} of {len(seeds)} seeds"
    return Finding(code, ref, claim, agree, len(seeds), here, ev)


def _bounded(rows: Rows) -> list[Mapping[str, Any]]:
    return [r for r in _of(rows, RANGE) if number(r.get("sensor_range")) is not None]


def bounded_range_circumnavigates(rows: Rows) -> Finding:
    """Sec 6.4: with a bounded sensor the algorithm still circumnavigates every obstacle that a
    path of bitangents no longer than the range reaches. Units: bounded-range runs; agrees when
    the run completed: every obstacle reachable within R circumnavigated, every robot finished."""
    code, ref = "22-reach", "Sec 6.4, Fig 22"
    claim = (
        "With a bounded sensor range the strategy circumnavigates every obstacle reachable by "
        "bitangents shorter than the range."
    )
    runs = _bounded(rows)
    if not runs:
        return no_data(code, ref, claim, "bounded-range runs")
    agree = sum(r.get("status") == "ok" for r in runs)
    ev = "; ".join(
        f"R {fmt(number(r.get('sensor_range')) or 0)} {r.get('strategy', '')[:5]} "
        f"seed {r.get('seed')}: {r.get('obstacles_circumnavigated')} of "
        f"{r.get('obstacles_reachable')} reachable ({r.get('obstacles')} in all)"
        for r in runs
    )
    here = f"every reachable obstacle circumnavigated in {agree} of {len(runs)} runs"
    return Finding(code, ref, claim, agree, len(runs), here, ev, universal=True)


def bounded_range_misses_free_space(rows: Rows) -> Finding:
    """Sec 6.4: with a bounded range, covering all free space is not guaranteed. Units:
    bounded-range runs that circumnavigated every obstacle of the map; agrees when their
    coverage is below ``1 - TOLERANCE``."""
    code, ref = "22-coverage", "Sec 6.4, Fig 22"
    claim = (
        "With a bounded range it is not guaranteed to cover all free space, even when "
        "every obstacle is circumnavigated."
    )
    runs = [
        r
        for r in _bounded(rows)
        if r.get("status") == "ok" and r.get("obstacles_reachable") == r.get("obstacles")
    ]
    if not runs:
        return no_data(code, ref, claim, "bounded-range runs that reached every obstacle")
    cov = [(number(r.get("sensor_range")) or 0, number(r.get("coverage")) or 0) for r in runs]
    agree = sum(c < 1 - TOLERANCE for _, c in cov)
    ev = "; ".join(f"R {fmt(rr)}: coverage {c:.3f}" for rr, c in sorted(cov))
    here = (
        f"coverage below {1 - TOLERANCE:g} in {agree} of {len(runs)} runs that reached "
        f"every obstacle"
    )
    return Finding(code, ref, claim, agree, len(runs), here, ev)


def theorems_on_every_run(rows: Rows) -> Finding:
    """Sec 5 (Theorems 1, 2) on every run of the main plan: unbounded sensors explore and sense
    the entire environment. Units: the plan's runs; agrees when the run completed with
    coverage 1."""
    code, ref = "thm-1-2", "Sec 5, on every Sec 6 run"
    claim = (
        "Point robots with unbounded sensors circumnavigate every obstacle and sense the "
        "entire environment."
    )
    runs = [r for r in rows if is_baseline(r)]
    if not runs:
        return no_data(code, ref, claim, "runs")
    bad = [
        r
        for r in runs
        if not (r.get("status") == "ok" and (number(r.get("coverage")) or 0) >= 1 - 1e-9)
    ]
    ev = "; ".join(
        f"{r.get('key')}: {r.get('status')}, coverage {r.get('coverage')}" for r in bad[:10]
    )
    here = f"complete with coverage 1 in {len(runs) - len(bad)} of {len(runs)} runs"
    return Finding(
        code, ref, claim, len(runs) - len(bad), len(runs), here, ev or "every run", universal=True
    )


CHECKS = (
    video1_completes,
    video2_distinguishable_faster,
    bounded_range_circumnavigates,
    bounded_range_misses_free_space,
    theorems_on_every_run,
)
