"""``circumnav paper``'s plan and report, from a synthetic table (no processes)."""

from __future__ import annotations

from pathlib import Path

from synthetic_table import make_rows, paper_like, paper_like_time

from circumnav.deploy.paper import paper_plan, write_report
from circumnav.deploy.sweep import PAPER_ROBOTS
from circumnav.deploy.table import ResultsTable


def test_full_plan_uses_the_papers_settings() -> None:
    dist, indist = paper_plan(seeds=3)
    assert dist.robots == PAPER_ROBOTS == (5, 10, 20, 50, 100, 200, 500)
    assert dist.backtrack == (0, 1, 2, 3)
    assert [m.kind for m in dist.maps] == ["grid", "few", "chain", "world"]
    assert dist.maps[0].obstacles == 144
    assert [m.kind for m in indist.maps] == ["grid", "few"]
    assert len(dist.points()) == 4 * 7 * 4 * 3 and len(indist.points()) == 2 * 7 * 3
    quick = paper_plan(seeds=1, quick=True)
    assert quick[0].robots == (5, 10, 20) and quick[0].seeds == (0,)


def test_report_states_figures_and_computed_findings(tmp_path: Path) -> None:
    plan = paper_plan(seeds=2, quick=True)
    table = ResultsTable(tmp_path / "results.csv")
    labels = {m.kind: m.label for m in plan[0].maps}

    def time(kind, strat, n, h, s):  # type: ignore[no-untyped-def]
        # Indistinguishable faster than distinguishable: finding (d) must be reported as failing.
        return paper_like_time(kind, strat, n, h, s) * (0.25 if strat == "indistinguishable" else 1)

    rows = make_rows(
        maps=[(labels[k], k) for k in ("grid", "few", "chain", "world")],
        robots=(5, 10, 20),
        seeds=(0, 1),
        distance=paper_like,
        time=time,
    )
    keys = {p.key: p for s in plan for p in s.points()}
    for r in rows:  # give the synthetic rows the plan's keys
        match = [
            k
            for k, p in keys.items()
            if (p.map.label, p.strategy, p.robots, p.backtrack, p.seed)
            == (r["map"], r["strategy"], r["robots"], r["backtrack"], r["seed"])
        ]
        if match:
            table.append({**r, "key": match[0]})
    table.append({"key": next(iter(keys)), "status": "failed", "error": "UserError: boom"})
    report = write_report(tmp_path, plan=plan, quick=True).read_text()
    assert "quick subset" in report
    assert "| finding | paper | here | verdict |" in report
    assert "| 9a-h1 (Sec 6.1, Fig 9a) |" in report and "| thm-1-2 (" in report
    assert "### 16-17-indist-slower: differs" in report and "Measured about why" not in report
    assert "### 9a-h1: holds" in report and "### video1: not enough data" in report
    assert "UserError: boom" in report  # the failed run is listed, not dropped
    assert "![Fig 9a](fig9a_distance_distinguishable_grid-36.png)" in report
    assert "mean ± 95% CI" in report
    assert (tmp_path / "fig17_compare_few-12.png").exists()
