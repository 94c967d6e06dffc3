"""Every finding's rule on synthetic tables: it holds on a paper-like table, and it fails on a
table made up to contradict its claim (each rule can fail)."""

from __future__ import annotations

from typing import Any

import pytest
from synthetic_table import experiment_rows, make_rows, paper_like, paper_like_time

from circumnav.deploy.findings import ALL_ROW_CHECKS, PLAN_CHECKS, check_findings, verdict_of
from circumnav.deploy.findings import distinguishable as d6
from circumnav.deploy.findings import experiments as ex
from circumnav.deploy.findings import indistinguishable as i6
from circumnav.deploy.findings.rules import effect, lower, separated
from circumnav.deploy.plot import Stat


def rows(**kw: Any) -> list[dict[str, Any]]:
    return make_rows(**kw) + experiment_rows()


def by_code(table: list[dict[str, Any]]) -> dict[str, Any]:
    return {f.code: f for f in check_findings(table)}


def test_at_least_fourteen_findings_and_all_hold_on_a_paper_like_table() -> None:
    found = check_findings(rows())
    assert len(found) == len(PLAN_CHECKS) + len(ALL_ROW_CHECKS) >= 14
    assert len({f.code for f in found}) == len(found)
    bad = [(f.code, f.verdict, f.here) for f in found if f.verdict != "holds"]
    assert not bad


def test_verdict_shares() -> None:
    assert verdict_of(2, 3) == "holds" and verdict_of(1, 3) == "partly"
    assert verdict_of(0, 3) == "differs" and verdict_of(0, 0) == "not enough data"
    assert verdict_of(9, 10, universal=True) == "partly"
    assert verdict_of(10, 10, universal=True) == "holds"
    assert verdict_of(5, 10, universal=True) == "differs"


def test_comparisons_need_a_margin_and_separated_intervals() -> None:
    a, b = Stat(97.0, 0.5, 3), Stat(100.0, 0.5, 3)
    assert lower(a, b) and not lower(Stat(99.0, 0.1, 3), b)  # 1 % is within the tolerance
    assert not lower(Stat(90.0, 6.0, 3), Stat(100.0, 6.0, 3))  # overlapping CIs
    assert separated(Stat(1.0, 0.0, 1), Stat(1.0, 5.0, 3))  # one seed: nothing to overlap
    assert effect(b, Stat(90.0, 0.5, 3)) == "helps"
    assert effect(b, Stat(250.0, 0.5, 3)) == "harms"
    assert effect(b, Stat(150.0, 0.5, 3)) == "none"


def dist_with(fn: Any) -> list[dict[str, Any]]:
    """A paper-like table whose distinguishable distance is replaced by ``fn`` (kind, n, h)."""

    def d(kind: str, strat: str, n: int, h: int, s: int) -> float:
        if strat != "distinguishable":
            return paper_like(kind, strat, n, h, s)
        return fn(kind, n, h) * (1 + 0.001 * s)

    return rows(distance=d)


def time_with(fn: Any, strategy: str = "distinguishable") -> list[dict[str, Any]]:
    def t(kind: str, strat: str, n: int, h: int, s: int) -> float:
        if strat != strategy:
            return paper_like_time(kind, strat, n, h, s)
        return fn(kind, n, h) * (1 + 0.001 * s)

    return rows(time=t)


H2_BEST = {0: 1.3, 1: 1.2, 2: 1.0, 3: 1.1}


def test_h1_best_fails_when_h2_is_cheaper() -> None:
    f = by_code(dist_with(lambda k, n, h: 1000.0 * H2_BEST[h] * (3 if k == "few" else 1)))
    assert f["9a-h1"].verdict == "differs" and "best h = 2" in f["9a-h1"].evidence
    assert f["9b-h1"].verdict == "differs" and f["9a-h1"].why


def test_world_h23_fails_when_h0_is_cheapest() -> None:
    f = by_code(dist_with(lambda k, n, h: 1000.0 * (1 + h)))
    assert f["11-h23"].verdict == "differs" and "h = 0 at 4" in f["11-h23"].why


def test_deeper_backtracking_fails_when_it_gets_cheaper() -> None:
    f = by_code(dist_with(lambda k, n, h: 1000.0 * (4 - h) * (3 if k == "few" else 1)))
    assert f["9-deeper"].verdict == "differs"


def test_chain_no_help_fails_both_ways() -> None:
    helps = by_code(dist_with(lambda k, n, h: 1000.0 * (1.0 if h == 0 else 0.7)))["10-chain"]
    assert helps.verdict == "differs" and "helps in 12" in helps.why
    harms = by_code(dist_with(lambda k, n, h: 1000.0 * (1.0 if h == 0 else 10.0)))["10-chain"]
    assert harms.verdict == "differs" and "over 2× in 12" in harms.why
    noise = by_code(dist_with(lambda k, n, h: 1000.0 * (1.0 if h == 0 else 0.99)))["10-chain"]
    assert noise.verdict == "holds"  # a 1 % saving is within the tolerance


def test_many_vs_few_fails_when_few_is_cheaper() -> None:
    f = by_code(dist_with(lambda k, n, h: 500.0 if k == "few" else 1000.0))["9-many-vs-few"]
    assert f.verdict == "differs" and "not dearer" in f.why


def test_map_properties_fail_when_the_maps_are_alike() -> None:
    f = by_code(rows(perimeter=lambda k: 100.0, bitangents_per_obstacle=lambda k: 20.0))
    assert f["8-perimeters"].verdict == "differs" and f["8-bitangents"].verdict == "differs"
    assert "at least 2 at 0 of 3 seeds" in f["8-bitangents"].here


def test_time_falls_fails_when_time_grows_with_robots() -> None:
    f = by_code(time_with(lambda k, n, h: 100.0 + n))
    assert f["12-time-falls"].verdict == "differs"
    assert f["6.3-levels-off"].verdict != "holds"


def test_levels_off_fails_when_time_keeps_halving() -> None:
    f = by_code(time_with(lambda k, n, h: 10_000.0 / n))
    assert f["12-time-falls"].verdict == "holds"
    lev = f["6.3-levels-off"]
    assert lev.verdict == "differs" and lev.here.startswith("3 of 15")  # indistinguishable only


def test_chain_time_flat_fails_when_more_robots_help() -> None:
    f = by_code(time_with(lambda k, n, h: 10_000.0 / n))["12c-chain-time"]
    assert f.verdict == "differs"


def test_best_time_h_fails_when_reversed() -> None:
    f = by_code(time_with(lambda k, n, h: 1000.0 * {0: 1.3, 1: 1.2, 2: 1.1, 3: 1.0}[h]))
    assert f["12ab-time-h12"].verdict == "differs"
    assert f["12cd-time-h0"].verdict == "differs"


def indist_with(metric: str, fn: Any) -> list[dict[str, Any]]:
    def m(kind: str, strat: str, n: int, h: int, s: int) -> float:
        return fn(kind, n) * (1 + 0.001 * s)

    def keep(base: Any) -> Any:
        def f(kind: str, strat: str, n: int, h: int, s: int) -> float:
            return (
                m(kind, strat, n, h, s)
                if strat == "indistinguishable"
                else base(kind, strat, n, h, s)
            )

        return f

    return rows(
        **{metric: keep({"distance": paper_like, "time": paper_like_time}.get(metric, paper_like))}
    )


def test_first_visit_fails_when_the_grid_is_cheaper() -> None:
    f = by_code(indist_with("first_visit", lambda k, n: 100.0 if k == "grid" else 500.0))
    assert f["14-first-visit"].verdict == "differs"


def test_indistinguishable_distance_growth_fails_when_it_shrinks() -> None:
    f = by_code(indist_with("distance", lambda k, n: 10_000.0 / n))
    assert f["14-distance-grows"].verdict == "differs"


def test_indistinguishable_time_rules_fail_when_time_grows_and_grid_is_slow() -> None:
    f = by_code(indist_with("time", lambda k, n: (100.0 + n) * (3 if k == "grid" else 1)))
    assert f["15-time-falls"].verdict == "differs"
    assert f["15-grid-faster"].verdict == "differs"


def test_indistinguishable_slower_fails_when_it_is_faster() -> None:
    f = by_code(indist_with("time", lambda k, n: 1.0))
    assert f["16-17-indist-slower"].verdict == "differs"


def test_circumnavigated_first_fails_when_it_takes_to_the_end() -> None:
    table = make_rows()
    for r in table:
        r["time_all_obstacles_circumnavigated"] = r["execution_time"]
    assert by_code(table)["15-circ-first"].verdict == "differs"


def test_experiment_rules_fail_on_contradicting_runs() -> None:
    table = make_rows() + experiment_rows(
        video1=(True, False),
        video2=((300.0, 100.0), (300.0, 303.0)),
        ranges=((2.0, 10, 6, 4, 0.5), (8.0, 10, 10, 10, 1.0)),
    )
    f = by_code(table)
    assert f["video1"].verdict == "differs"  # universal: one incomplete run of two
    assert f["video2"].verdict == "differs"  # 303 vs 300 is within the tolerance
    assert f["22-reach"].verdict == "differs"
    assert f["22-coverage"].verdict == "differs"


def test_theorems_fail_on_one_incomplete_run() -> None:
    table = rows()
    table[0] = {**table[0], "status": "incomplete"}
    f = by_code(table)["thm-1-2"]
    assert f.verdict == "partly" and table[0]["key"] in f.evidence


@pytest.mark.parametrize("check", PLAN_CHECKS + ALL_ROW_CHECKS, ids=lambda c: c.__name__)
def test_no_runs_no_verdict(check: Any) -> None:
    assert check([]).verdict == "not enough data"


def test_only_the_main_plan_enters_sec6_findings() -> None:
    base = make_rows()
    noise = [
        {**r, "key": r["key"] + "-x", "group": "ablation", "cumulative_distance": 1.0} for r in base
    ] + [
        {**r, "key": r["key"] + "-y", "status": "failed", "cumulative_distance": 1.0} for r in base
    ]
    found = check_findings(noise + base + experiment_rows())
    assert all(f.verdict == "holds" for f in found if f.code != "thm-1-2")


def test_modules_expose_their_checks() -> None:
    assert d6.h1_best_on_grid in PLAN_CHECKS and i6.indistinguishable_slower in PLAN_CHECKS
    assert ex.video1_completes in ALL_ROW_CHECKS
