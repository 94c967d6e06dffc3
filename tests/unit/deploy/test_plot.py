"""``circumnav plot`` on a small synthetic table: every figure type is drawn."""

from __future__ import annotations

import csv
from pathlib import Path

from synthetic_table import make_rows, paper_like, paper_like_time

from circumnav.deploy.cli import main
from circumnav.deploy.plot import ci95, group, plot_all, stat


def test_ci95_and_stat() -> None:
    assert ci95([3.0]) == 0.0
    s = stat([1.0, 2.0, 3.0])
    assert s.mean == 2.0 and s.n == 3
    assert 2.4 < s.ci < 2.5  # t(0.975, 2) * 1 / sqrt(3) = 2.484


def test_group_skips_missing_values() -> None:
    rows = [{"a": 1, "m": 2.0}, {"a": 1, "m": None}, {"a": 2, "m": "x"}]
    assert {k: v.n for k, v in group(rows, ("a",), "m").items()} == {(1,): 1}


def test_plot_all_draws_every_figure_type(tmp_path: Path) -> None:
    rows = make_rows(
        maps=(("grid:16", "grid"), ("few:4", "few"), ("chain:4", "chain"), ("world:3", "world")),
        robots=(5, 10, 20),
        hs=(0, 1),
        seeds=(0, 1),
        distance=paper_like,
        time=paper_like_time,
    )
    rows.append({**rows[0], "key": "broken", "status": "failed", "cumulative_distance": None})
    figs = plot_all(rows, tmp_path)
    names = {f.path.name for f in figs}
    expected = {
        "fig9a_distance_distinguishable_grid-16.png",
        "fig9b_distance_distinguishable_few-4.png",
        "fig10b_distance_distinguishable_chain-4.png",
        "fig11b_distance_distinguishable_world-3.png",
        "fig12a_time_distinguishable_grid-16.png",
        "fig12b_time_distinguishable_few-4.png",
        "fig12c_time_distinguishable_chain-4.png",
        "fig12d_time_distinguishable_world-3.png",
        "fig14a_distance_indistinguishable_grid-16.png",
        "fig14b_distance_indistinguishable_few-4.png",
        "fig15a_time_indistinguishable_grid-16.png",
        "fig15b_time_indistinguishable_few-4.png",
        "fig16_compare_grid-16.png",
        "fig17_compare_few-4.png",
    }
    assert expected <= names
    for f in figs:
        assert f.path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f.path.stat().st_size > 5000


def test_plot_command(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    rows = make_rows(
        maps=(("grid:9", "grid"),),
        robots=(5, 10),
        hs=(0, 1),
        seeds=(0,),
        distance=paper_like,
        time=paper_like_time,
    )
    table = tmp_path / "results.csv"
    with table.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    main(["plot", str(table), "-o", str(tmp_path / "figs")])
    out = capsys.readouterr().out
    assert "fig9a_distance_distinguishable_grid-9.png" in out
    assert (tmp_path / "figs" / "fig16_compare_grid-9.png").exists()


def test_figures_come_in_the_papers_order(tmp_path: Path) -> None:
    rows = make_rows(
        maps=(("grid:9", "grid"), ("chain:4", "chain")),
        robots=(5, 10),
        hs=(0, 1),
        seeds=(0,),
        distance=paper_like,
        time=paper_like_time,
    )
    papers = [f.paper for f in plot_all(rows, tmp_path)]
    numbers = [int("".join(c for c in p.split()[-1] if c.isdigit())) for p in papers]
    assert numbers == sorted(numbers) and papers[0] == "Fig 9a"
