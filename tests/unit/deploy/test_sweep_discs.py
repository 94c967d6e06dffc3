"""Disc robots in sweeps and in the paper's plan: the radius as a dimension, Fig 20's plot and
the report's disc section (no processes; tests/integration/test_sweep_distributed.py runs one)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from circumnav.deploy.paper import DISC_RADIUS, FIG20_ROBOTS, paper_plan
from circumnav.deploy.paper_experiments import disc_sections
from circumnav.deploy.plot_discs import fig20_missing, fig20_series, plot_discs
from circumnav.deploy.sweep import MapSpec, Point, SweepSpec
from circumnav.deploy.table import is_baseline
from circumnav.protocol.errors import UserError


def test_point_robots_keep_the_keys_older_tables_have() -> None:
    # Taken with 9a8cbe2, before the radius existed: a resumed sweep must find its old runs.
    assert Point(MapSpec.parse("grid:16"), 5, "distinguishable", 1, 2).key == (
        "grid-16_disti_r5_h1_s2_d231f0c2"
    )
    old = Point(MapSpec.parse("grid:81"), 50, "distinguishable", 1, 0, group="fig20")
    assert old.key == "fig20_grid-81_disti_r50_h1_s0_3a49ae7b"


def test_a_radius_is_a_setting_its_own_key_and_a_table_column() -> None:
    point = Point(MapSpec.parse("grid:81"), 50, "distinguishable", 1, 0, robot_radius=0.3)
    disc = point.key
    assert (
        "_R0.3_" in disc
        and disc != Point(MapSpec.parse("grid:81"), 50, "distinguishable", 1, 0).key
    )
    assert point.settings()["robot_radius"] == 0.3
    assert not is_baseline(point.settings()) and is_baseline(
        {**point.settings(), "robot_radius": 0}
    )


def test_the_radius_multiplies_the_points_and_bad_radii_are_one_line() -> None:
    spec = SweepSpec.from_mapping(
        {
            "robots": "2,4",
            "strategy": "distinguishable",
            "backtrack": 1,
            "seeds": 2,
            "robot_radius": "0,0.3",
        }
    )
    points = spec.points()
    assert len(points) == 2 * 2 * 2
    assert sorted({p.robot_radius for p in points}) == [0.0, 0.3]
    assert len({p.key for p in points}) == len(points)
    assert spec.as_dict()["robot_radius"] == [0.0, 0.3]
    for bad in ("-0.1", "nan", "inf", "x", True, ""):
        with pytest.raises(UserError, match="robot_radius"):
            SweepSpec.from_mapping({"robot_radius": bad})


def test_the_paper_plan_has_the_disc_experiments() -> None:
    groups = {s.group: s for s in paper_plan(seeds=2)}
    fig20, fig21, video5 = groups["fig20"], groups["fig21"], groups["video5"]
    assert fig20.maps[0].label == "grid:81" and fig20.robots == FIG20_ROBOTS
    assert max(fig20.robots) == 50 and fig20.robot_radius == (0.0, DISC_RADIUS)
    assert fig20.strategy == ("distinguishable",) and fig20.backtrack == (1,)
    assert (fig21.maps[0].label, fig21.robots, fig21.pictures) == ("room:5", (3,), True)
    assert (video5.maps[0].label, video5.robots) == ("random:16", (40,))
    assert all(p.robot_radius == DISC_RADIUS for p in video5.points())
    quick = {s.group: s for s in paper_plan(seeds=1, quick=True)}
    assert max(quick["fig20"].robots) <= 8


def _row(radius: float, robots: int, seed: int, time: float | None) -> dict[str, object]:
    p = Point(MapSpec.parse("grid:16"), robots, "distinguishable", 1, seed, group="fig20",
              robot_radius=radius)  # fmt: skip
    status = "ok" if time is not None else "incomplete"
    # As read back from results.csv: text.
    return {
        "key": p.key,
        **{k: str(v) for k, v in p.settings().items()},
        "status": status,
        "execution_time": "" if time is None else str(time),
        "collisions": "0",
        "jams": "1",
    }


def test_fig20_means_what_completed_and_counts_what_did_not(tmp_path: Path) -> None:
    points = [(0.0, 2, 100.0), (0.0, 2, 120.0), (0.0, 4, 60.0), (0.3, 2, 150.0), (0.3, 4, 90.0)]
    rows = [_row(r, n, k % 2, t) for k, (r, n, t) in enumerate(points)]
    rows[1] = _row(0.0, 2, 1, 120.0)  # a second seed of the same point
    rows += [_row(0.3, 8, 0, None), _row(0.3, 8, 1, 300.0)]
    series = fig20_series(rows)
    assert sorted(series) == [0.0, 0.3]
    assert math.isclose(series[0.0][2].mean, 110.0) and series[0.0][2].n == 2
    assert sorted(series[0.3]) == [2, 4, 8] and math.isclose(series[0.3][8].mean, 300.0)
    assert fig20_missing(rows) == {0.3: {8: 1}}
    figs = plot_discs(rows, tmp_path)
    assert [f.paper for f in figs] == ["Fig 20"] and figs[0].path.stat().st_size > 10_000
    assert plot_discs([r for r in rows if r["status"] != "ok"], tmp_path) == []
    lines = "\n".join(disc_sections(rows, tmp_path))
    assert "## Disc robots (Sec 5, 6.3)" in lines and "### Fig 20" in lines
    assert lines.count("| incomplete |") == 1 and "| 0.300 | 8 | 0 | 0 | 1 |" in lines
