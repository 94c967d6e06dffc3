"""The findings logic on synthetic tables where each finding holds, and where it does not."""

from __future__ import annotations

from synthetic_table import make_rows, paper_like, paper_like_time

from circumnav.deploy.findings import (
    check_findings,
    finding_few_costs_more,
    finding_h1_best_on_grid,
    finding_indistinguishable_slower,
    finding_no_backtrack_gain_on_chain,
    finding_time_falls_then_levels,
)


def rows(distance=paper_like, time=paper_like_time, **kw):  # type: ignore[no-untyped-def]
    return make_rows(distance=distance, time=time, **kw)


def test_every_finding_holds_on_a_paper_like_table() -> None:
    found = check_findings(rows())
    assert [f.code for f in found] == ["a", "b", "c", "d", "e"]
    assert all(f.holds is True for f in found), [(f.code, f.evidence) for f in found]
    assert all(f.why_different == "" for f in found)


def test_h1_not_best_when_h2_is_cheaper() -> None:
    def d(kind, strat, n, h, s):  # type: ignore[no-untyped-def]
        return 1000.0 * {0: 1.3, 1: 1.2, 2: 1.0, 3: 1.1}[h]

    f = finding_h1_best_on_grid(rows(distance=d))
    assert f.holds is False
    assert "best h = 2" in f.evidence and f.why_different


def test_backtracking_that_clearly_helps_on_the_chain_breaks_b() -> None:
    def d(kind, strat, n, h, s):  # type: ignore[no-untyped-def]
        return 1000.0 * (1.0 if h == 0 else 0.7) * (1 + 0.001 * s)

    f = finding_no_backtrack_gain_on_chain(rows(distance=d))
    assert f.holds is False and "helps at 4 of 4" in f.evidence


def test_small_noisy_chain_differences_do_not_count_as_help() -> None:
    def d(kind, strat, n, h, s):  # type: ignore[no-untyped-def]
        return 1000.0 * (1.0 if h == 0 else 0.99) + 30.0 * s  # within 2 % and within the CI

    assert finding_no_backtrack_gain_on_chain(rows(distance=d)).holds is True


def test_time_that_grows_with_robots_breaks_c() -> None:
    def t(kind, strat, n, h, s):  # type: ignore[no-untyped-def]
        return 100.0 + n

    f = finding_time_falls_then_levels(rows(time=t))
    assert f.holds is False and "does not fall" in f.evidence


def test_time_that_keeps_falling_at_the_same_rate_does_not_level_off() -> None:
    def t(kind, strat, n, h, s):  # type: ignore[no-untyped-def]
        return 10_000.0 / n  # halves with every doubling: no level-off

    assert finding_time_falls_then_levels(rows(time=t)).holds is False


def test_faster_indistinguishable_breaks_d() -> None:
    def t(kind, strat, n, h, s):  # type: ignore[no-untyped-def]
        return paper_like_time(kind, "distinguishable", n, h, s) * (
            0.5 if strat == "indistinguishable" else 1.0
        )

    f = finding_indistinguishable_slower(rows(time=t))
    assert f.holds is False and "slower at 0 of" in f.evidence


def test_cheaper_few_map_breaks_e_and_reports_perimeters() -> None:
    def d(kind, strat, n, h, s):  # type: ignore[no-untyped-def]
        return 500.0 if kind == "few" else 1000.0

    f = finding_few_costs_more(rows(distance=d, perimeter=lambda k: 40.0 if k == "few" else 90.0))
    assert f.holds is False
    assert "perimeter" in f.evidence and "few:4 40" in f.evidence


def test_missing_runs_give_no_verdict() -> None:
    found = check_findings(rows(maps=(("world:3", "world"),), strategies=("distinguishable",)))
    verdicts = {f.code: f.holds for f in found}
    assert verdicts["a"] is None and verdicts["b"] is None
    assert verdicts["d"] is None and verdicts["e"] is None
    assert verdicts["c"] is True  # world series still fall and level off


def test_failed_and_incomplete_rows_are_ignored() -> None:
    good = rows()
    bad = [
        {**r, "key": r["key"] + "-x", "status": st, "cumulative_distance": 1.0}
        for r, st in zip(good[:50], ["failed", "incomplete"] * 25, strict=True)
    ]
    assert [f.holds for f in check_findings(good + bad)] == [True] * 5
