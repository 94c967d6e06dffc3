"""``circumnav paper``'s plan and report, from a synthetic table (no processes)."""

from __future__ import annotations

from pathlib import Path

from synthetic_table import make_rows, paper_like, paper_like_time

from circumnav.deploy.paper import paper_plan, write_report
from circumnav.deploy.sweep import PAPER_ROBOTS
from circumnav.deploy.table import ResultsTable


def test_full_plan_uses_the_papers_settings() -> None:
    dist, indist, video1, video2, ranged, *_ablations = paper_plan(seeds=3)
    assert dist.robots == PAPER_ROBOTS == (5, 10, 20, 50, 100, 200, 500)
    assert (video1.group, video1.maps[0].label, video1.robots, video1.backtrack) == (
        "video1",
        "grid:225",
        (200,),
        (1,),
    )
    assert (video2.group, video2.maps[0].label, video2.robots) == ("video2", "grid:144", (576,))
    assert video2.strategy == ("distinguishable", "indistinguishable") and video2.pictures
    assert ranged.group == "range" and None in ranged.sensor_range and len(ranged.sensor_range) > 4
    assert all(p.group == "range" for p in ranged.points())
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
    assert "### 16-17-indist-slower: differs" in report
    assert "### 9a-h1: holds" in report and "### video1: not enough data" in report
    assert "UserError: boom" in report  # the failed run is listed, not dropped
    assert "![Fig 9a](fig9a_distance_distinguishable_grid-36.png)" in report
    assert "mean ± 95% CI" in report
    assert (tmp_path / "fig17_compare_few-12.png").exists()


def test_report_shows_the_video_experiments_and_fig22(tmp_path: Path) -> None:
    plan = paper_plan(seeds=2, quick=True)
    table = ResultsTable(tmp_path / "results.csv")
    for spec in plan:
        if not spec.group:
            continue
        for p in spec.points():
            r = p.sensor_range
            reach = 36 if r is None or r >= 4 else 6
            table.append(
                {
                    "key": p.key,
                    **p.settings(),
                    "status": "ok",
                    "coverage": 1.0 if r is None else min(1.0, r / 10),
                    "obstacles": 36,
                    "obstacles_reachable": reach,
                    "obstacles_circumnavigated": reach,
                    "execution_time": 100.0 if p.strategy == "distinguishable" else 300.0,
                    "cumulative_distance": 1000.0,
                    "longest_bitangent_traveled": min(r or 9.0, 9.0),
                }
            )
            if p.picture and p.seed == 0:
                (tmp_path / "runs" / p.key).mkdir(parents=True)
                (tmp_path / "runs" / p.key / "final.png").write_bytes(b"\x89PNG fake")
    report = write_report(tmp_path, plan=plan, quick=True).read_text()
    assert "## The video's experiments 1 and 2 (Sec 6.4)" in report
    assert "![video2 indistinguishable, seed 0](video2_indistinguishable_final.png)" in report
    assert (tmp_path / "video1_distinguishable_final.png").read_bytes() == b"\x89PNG fake"
    assert "## Bounded sensor range (Sec 6.4, Fig 22)" in report
    assert (tmp_path / "fig22_range_grid-36.png").exists()
    assert "### video2: holds" in report and "### 22-reach: holds" in report
    assert "### 22-coverage: holds" in report  # coverage 0.4 and 0.8 where every obstacle was
    assert "| distinguishable | 2 | 2 of 2 | 6.000 |" in report  # reached; at R 2 only 6 were


def test_report_measures_each_ablation_against_the_main_sweep(tmp_path: Path) -> None:
    plan = paper_plan(seeds=1, quick=True)
    assert {s.group for s in plan} >= {"gather-subtree", "share-off", "return-always"}
    table = ResultsTable(tmp_path / "results.csv")
    subtree = next(s for s in plan if s.group == "gather-subtree")
    main = plan[0]
    wanted = {(p.map.label, p.robots, p.backtrack) for p in subtree.points()}
    for p in main.points():
        if (p.map.label, p.robots, p.backtrack) in wanted:
            table.append(
                {
                    "key": p.key,
                    **p.settings(),
                    "status": "ok",
                    "cumulative_distance": 1000.0,
                    "execution_time": 50.0,
                }
            )
    for p in subtree.points():
        assert p.settings()["params"] == "gather=subtree"
        table.append(
            {
                "key": p.key,
                **p.settings(),
                "status": "ok",
                "cumulative_distance": 250.0,
                "execution_time": 60.0,
            }
        )
    report = write_report(tmp_path, plan=plan, quick=True).read_text()
    assert "## Ablations: the switchable readings" in report
    assert "### gather-subtree:" in report
    assert "| chain:8 | 5 | 1 | 1000 | 250 | 0.25 | 50 | 60 | 1.2 | 1 of 1 |" in report
    # The ablation's own runs never enter the main findings (9a-h1 etc. see the main sweep only).
    assert "### share-off" not in report  # no runs of it in this table
