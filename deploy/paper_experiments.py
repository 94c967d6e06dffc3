"""The report's sections for the plan's experiment groups: the video experiments (with each one's
final.png), Fig 22's bounded sensor, and the switchable behaviours (ablations).

Everything here is computed from the results table (and the run folders' pictures); nothing is
judged here -- the verdicts are :mod:`circumnav.deploy.findings`'.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from circumnav.deploy.table import is_baseline, latest_by_key, number

VIDEOS = (
    ("video1", "Experiment 1: distinguishable obstacles, h = 1, 200 robots, 225 obstacles"),
    (
        "video2",
        "Experiment 2: distinguishable against indistinguishable, 576 robots, 144 obstacles",
    ),
)

_COLUMNS = (
    ("status", "status"),
    ("execution_time", "execution time"),
    ("time_all_obstacles_circumnavigated", "all circumnavigated at"),
    ("cumulative_distance", "cumulative distance"),
    ("coverage", "coverage"),
)


#: Columns shown as they are (names, and counts that must not read 0.000).
_AS_TEXT = ("status", "strategy", "seed", "robots", "collisions", "jams")


def _num(v: Any) -> str:
    x = number(v)
    return "" if x is None else (f"{x:.3f}" if abs(x) < 10 else f"{x:.0f}")


def _table(rows: Sequence[Mapping[str, Any]], first: Sequence[tuple[str, str]]) -> list[str]:
    cols = [*first, *_COLUMNS]
    lines = ["| " + " | ".join(h for _, h in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = [str(r.get(k, "")) if k in _AS_TEXT else _num(r.get(k)) for k, _ in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _picture(row: Mapping[str, Any], out: Path, name: str) -> str | None:
    """Copy the run's final.png next to the report; its relative path, or None without one."""
    src = out / "runs" / str(row.get("key")) / "final.png"
    if not src.exists():
        return None
    dst = out / name
    shutil.copyfile(src, dst)
    return name


def video_sections(rows: Sequence[Mapping[str, Any]], out: Path) -> list[str]:
    """One section per video experiment: its runs and the final.png of its first seed."""
    lines: list[str] = []
    for group, title in VIDEOS:
        runs = sorted(
            (r for r in rows if r.get("group") == group),
            key=lambda r: (str(r.get("strategy")), int(r.get("seed") or 0)),
        )
        if not runs:
            continue
        first = runs[0]
        lines += [
            f"### {title}",
            "",
            f"Map {first.get('map')}, {first.get('robots')} robots, h = {first.get('backtrack')}.",
            "",
            *_table(runs, (("strategy", "strategy"), ("seed", "seed"))),
            "",
        ]
        for strategy in sorted({str(r.get("strategy")) for r in runs}):
            r = next(x for x in runs if x.get("strategy") == strategy)
            pic = _picture(r, out, f"{group}_{strategy}_final.png")
            if pic:
                lines += [f"![{group} {strategy}, seed {r.get('seed')}]({pic})", ""]
    if lines:
        lines = ["## The video's experiments 1 and 2 (Sec 6.4)", "", *lines]
    return lines


def range_section(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Fig 22's runs: per strategy and range, reachable and circumnavigated obstacles, coverage
    and the longest bitangent traveled (means over seeds of every run, complete or not)."""
    runs = [r for r in rows if r.get("group") == "range"]
    if not runs:
        return []
    acc: dict[tuple[str, float], list[Mapping[str, Any]]] = {}
    for r in runs:
        rr = number(r.get("sensor_range"))
        acc.setdefault((str(r.get("strategy")), rr if rr is not None else float("inf")), []).append(
            r
        )

    def mean(rs: Sequence[Mapping[str, Any]], k: str) -> str:
        vals = [v for v in (number(r.get(k)) for r in rs) if v is not None]
        return _num(sum(vals) / len(vals)) if vals else ""

    lines = [
        "## Bounded sensor range (Sec 6.4, Fig 22)",
        "",
        f"Map {runs[0].get('map')}, {runs[0].get('robots')} robots, h = "
        f"{runs[0].get('backtrack')}. The sensor reports only bitangents of length ≤ R and sees "
        "only within R; reachable = connected to the start by bitangents ≤ R. Means over seeds.",
        "",
        "| strategy | R | runs complete | obstacles reachable | circumnavigated | coverage | "
        "longest bitangent traveled | cumulative distance |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (strategy, rr), rs in sorted(acc.items()):
        ok = sum(r.get("status") == "ok" for r in rs)
        lines.append(
            f"| {strategy} | {'∞' if rr == float('inf') else f'{rr:g}'} | {ok} of {len(rs)} | "
            f"{mean(rs, 'obstacles_reachable')} | {mean(rs, 'obstacles_circumnavigated')} | "
            f"{mean(rs, 'coverage')} | {mean(rs, 'longest_bitangent_traveled')} | "
            f"{mean(rs, 'cumulative_distance')} |"
        )
    return [
        *lines,
        "",
        "![Fig 22](fig22_range_" + str(runs[0].get("map")).replace(":", "-") + ".png)",
        "",
    ]


ABLATION_TEXT = {
    "gather-subtree": "Sec 3.5 read as gathering at the round's own root (`gather: subtree`) "
    "against the start vertex (`gather: root`, the default)",
    "share-off": "Sec 3.2 without sharing D_i with robots of other teams met on a vertex "
    "(`share_met: false`) against with it (the default)",
    "return-always": "Algorithm 1 with the return over the arrival bitangent always "
    "(`return_when_needed: false`) against only with work left (the default)",
}


def _mean(rs: Sequence[Mapping[str, Any]], k: str) -> float | None:
    vals = [v for v in (number(r.get(k)) for r in rs) if v is not None]
    return sum(vals) / len(vals) if vals else None


def ablation_section(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Per switchable reading: its runs against the main sweep's runs of the same settings
    (map, strategy, robots, h, seeds), as ratios of the means of cumulative distance and
    execution time (completed runs; a ratio below 1 means the alternative costs less)."""
    lines: list[str] = []
    main = [r for r in rows if is_baseline(r) and r.get("status") == "ok"]
    for group, text in ABLATION_TEXT.items():
        alt = [r for r in rows if r.get("group") == group]
        if not alt:
            continue
        lines += [
            f"### {group}: {text}",
            "",
            "| map | robots | h | distance default | distance alternative | ratio | "
            "time default | time alternative | ratio | alternative complete |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        keys = sorted({(str(r["map"]), int(r["robots"]), int(r["backtrack"])) for r in alt})
        strategy = alt[0].get("strategy")
        for mp, n, h in keys:
            point = (mp, strategy, n, h)

            def same(r: Mapping[str, Any], point: tuple[Any, ...] = point) -> bool:
                return (
                    r.get("map"),
                    r.get("strategy"),
                    r.get("robots"),
                    r.get("backtrack"),
                ) == point

            a = [r for r in alt if same(r)]
            b = [r for r in main if same(r)]
            ok = [r for r in a if r.get("status") == "ok"]
            cells = [mp, str(n), str(h)]
            for metric in ("cumulative_distance", "execution_time"):
                d, x = _mean(b, metric), _mean(ok, metric)
                ratio = f"{x / d:.3g}" if d and x is not None else ""
                cells += [_num(d), _num(x), ratio]
            cells.append(f"{len(ok)} of {len(a)}")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    if lines:
        lines = [
            "## Ablations: the switchable readings (docs/algorithms.md)",
            "",
            "Each reading's other setting, run on part of the plan, against the main sweep's "
            "runs with the default (the paper's) setting; means over seeds.",
            "",
            *lines,
        ]
    return lines


def experiment_sections(rows: Sequence[Mapping[str, Any]], out: Path) -> list[str]:
    """Every experiment section the table has runs for, as markdown lines."""
    latest = latest_by_key(rows)
    return (
        video_sections(latest, out)
        + range_section(latest)
        + ablation_section(latest)
        + disc_sections(latest, out)
    )


DISC_EXPERIMENTS = (
    ("fig21", "Fig 21: an outer boundary with convex corners, 5 obstacles, 3 disc robots"),
    ("video5", "Experiment 5: 16 non-convex obstacles, 40 disc robots"),
)


def disc_sections(rows: Sequence[Mapping[str, Any]], out: Path) -> list[str]:
    """The disc robots' experiments (Sec 6.3): Fig 20's runs by radius and team size (every
    run, complete or not: jams and collisions are what a reader checks first), then Fig 21 and
    experiment 5 with their runs and the final.png of the first seed."""
    lines: list[str] = []
    fig20 = sorted(
        (r for r in rows if r.get("group") == "fig20"),
        key=lambda r: (number(r.get("robot_radius")) or 0.0, number(r.get("robots")) or 0),
    )
    if fig20:
        lines += [
            f"### Fig 20: time against team size, map {fig20[0].get('map')}",
            "",
            *_table(fig20, _DISC_FIRST),
            "",
        ]
    for group, title in DISC_EXPERIMENTS:
        runs = [r for r in rows if r.get("group") == group]
        if not runs:
            continue
        runs.sort(key=lambda r: int(r.get("seed") or 0))
        lines += [f"### {title}", "", f"Map {runs[0].get('map')}.", ""]
        lines += [*_table(runs, _DISC_FIRST), ""]
        pic = _picture(runs[0], out, f"{group}_final.png")
        if pic:
            lines += [f"![{group}, seed {runs[0].get('seed')}]({pic})", ""]
    if lines:
        lines = ["## Disc robots (Sec 5, 6.3)", "", *lines]
    return lines


_DISC_FIRST = (
    ("robot_radius", "radius"),
    ("robots", "robots"),
    ("seed", "seed"),
    ("collisions", "collisions"),
    ("jams", "jams"),
)
