"""The baselines report (docs/baselines/report.md): the paper's strategies against the
centralised reference, the frontier baseline and the lower bounds, from the runs of
:mod:`.baselines_sweep`.

For each map: cumulative distance and execution time against the robot count (with the lower
bounds), time to the first target and to all targets, coverage over time; a table of every run;
and sentences, made by fixed rules from the numbers, saying where the distributed strategies win
and lose, and whether the centralised reference's distance is within the distinguishable
strategy's best (and why not, where it is not).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

from circumnav.deploy.table import read_rows

PAPER = ("distinguishable", "indistinguishable")
LABELS = {
    ("distinguishable", 0): "distinguishable h=0",
    ("distinguishable", 1): "distinguishable h=1",
    ("indistinguishable", 0): "indistinguishable",
    ("centralised", 0): "centralised reference",
    ("frontier", 0): "frontier baseline",
}


def label(row: dict[str, Any]) -> str:
    return LABELS.get(
        (row["strategy"], int(row["backtrack"])), f"{row['strategy']} h={row['backtrack']}"
    )


def _fmt(v: Any, digits: int = 0) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:,.{digits}f}"
    return str(v)


def time_bounds(out: Path, rows: list[dict[str, Any]]) -> dict[tuple[str, int], float]:
    """The execution-time lower bound of each (map, robots), from a run's saved map."""
    from circumnav.world.geometry.bounds import lower_bound
    from circumnav.world.geometry.environment import build_environment
    from circumnav.world.maps.io import load_map
    from circumnav.world.planning.plan import time_lower_bound

    envs: dict[str, Any] = {}
    out_bounds: dict[tuple[str, int], float] = {}
    for r in rows:
        key = (r["map"], int(r["robots"]))
        if key in out_bounds:
            continue
        path = out / "runs" / r["key"] / "map.json"
        if not path.exists():
            continue
        if r["map"] not in envs:
            envs[r["map"]] = build_environment(load_map(path))
        env = envs[r["map"]]
        out_bounds[key] = time_lower_bound(env, key[1], lower_bound(env).total)
    return out_bounds


def curves(out: Path, row: dict[str, Any]) -> list[list[float]]:
    path = out / "runs" / row["key"] / "metrics.json"
    try:
        return list(json.loads(path.read_text()).get("coverage_curve") or [])
    except (OSError, ValueError):
        return []


def _by_map(rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        out[r["map"]].append(r)
    return out


#: The figure's panels against the team size: (metric, title, log y).
PANELS = (
    ("cumulative_distance", "cumulative distance", True),
    ("execution_time", "execution time", True),
    ("time_first_target", "time to the first target", False),
    ("time_all_targets", "time to all 3 targets", True),
)


def figure(
    out: Path,
    figs: Path,
    map_label: str,
    rows: list[dict[str, Any]],
    tlb: dict[tuple[str, int], float],
) -> str:
    """The map's figure (four panels against the team size, coverage over time for the
    smallest team and the largest with every strategy); its file name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, grid = plt.subplots(2, 3, figsize=(16, 8.6))
    axes = [grid[0][0], grid[0][1], grid[1][0], grid[1][1]]
    sizes = sorted({int(r["robots"]) for r in rows})
    colours = {name: f"C{i}" for i, name in enumerate(sorted(set(LABELS.values())))}
    series: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["status"] != "failed":
            series[label(r)].append(r)
    for name, rs in sorted(series.items()):
        rs = sorted(rs, key=lambda r: int(r["robots"]))
        style = "--" if "reference" in name or "baseline" in name else "-"
        for ax, (key, _title, _log) in zip(axes, PANELS, strict=True):
            pts = [(int(r["robots"]), r.get(key)) for r in rs if r.get(key) is not None]
            ax.plot(
                [p[0] for p in pts],
                [p[1] for p in pts],
                style,
                marker="o",
                color=colours.get(name),
                label=name,
            )
    _bounds(axes, map_label, rows, tlb)
    for ax, (_key, title, log) in zip(axes, PANELS, strict=True):
        ax.set_xscale("log")
        if log:
            ax.set_yscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.minorticks_off()
        ax.set_xlabel("robots")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    # The second coverage panel: the largest team that has every strategy run (the frontier's
    # large teams may be left out).
    count = {n: len({label(r) for r in rows if int(r["robots"]) == n}) for n in sizes}
    big = max(sizes, key=lambda n: (count[n], n))
    if big == sizes[0]:  # nothing larger has every strategy: show the largest team instead
        big = sizes[-1]
    for ax, n in ((grid[0][2], sizes[0]), (grid[1][2], big)):
        _coverage_panel(ax, out, [r for r in rows if int(r["robots"]) == n], n, colours)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{map_label}: dashed = baselines, dotted = lower bounds")
    fig.tight_layout()
    name = f"{map_label.replace(':', '-')}.png"
    fig.savefig(figs / name, dpi=80)
    plt.close(fig)
    return name


def _bounds(
    axes: list[Any],
    map_label: str,
    rows: list[dict[str, Any]],
    tlb: dict[tuple[str, int], float],
) -> None:
    ok = [r for r in rows if r.get("lower_bound")]
    if ok:
        axes[0].axhline(ok[0]["lower_bound"], color="k", lw=1, ls=":", label="lower bound")
    bounds = sorted((n, v) for (m, n), v in tlb.items() if m == map_label)
    if bounds:
        axes[1].plot([b[0] for b in bounds], [b[1] for b in bounds], "k:", label="time bound")


def _coverage_panel(
    ax: Any, out: Path, rows: list[dict[str, Any]], n: int, colours: dict[str, str]
) -> None:
    for r in sorted(rows, key=label):
        c = curves(out, r)
        if c:
            ax.step(
                [p[0] for p in c],
                [p[1] for p in c],
                where="post",
                color=colours.get(label(r)),
                label=label(r),
            )
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("virtual time")
    ax.set_title(f"coverage over time, {n} robots")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


#: What the verdicts compare: (metric, what "less" means, what "more" means).
COMPARED = (
    ("cumulative_distance", "travels", "less", "more"),
    ("execution_time", "ends", "sooner", "later"),
    ("time_first_target", "sees the first target", "sooner", "later"),
    ("time_all_targets", "has seen all targets", "sooner", "later"),
    ("time_coverage_99", "covers 99% of the free space", "sooner", "later"),
)


def verdicts(map_label: str, rows: list[dict[str, Any]]) -> list[str]:
    """Where the distributed strategies win and lose on one map, in words (fixed rules): per
    team size, the best of the paper's strategies on each measure against each baseline."""
    out: list[str] = []
    by_n: dict[int, dict[str, dict[str, Any]]] = defaultdict(dict)
    for r in rows:
        if r["status"] != "failed":
            by_n[int(r["robots"])][label(r)] = r
    for n in sorted(by_n):
        runs = by_n[n]
        paper = [r for r in runs.values() if r["strategy"] in PAPER]
        if not paper:
            continue
        parts = []
        for name, ref in (
            ("the centralised reference", runs.get("centralised reference")),
            ("the frontier baseline", runs.get("frontier baseline")),
        ):
            if ref is None:
                continue
            wins, losses, ties = _against(paper, ref)
            parts.append(
                f"against {name} -- better: {'; '.join(wins) or 'nothing'}. Worse: "
                f"{'; '.join(losses) or 'nothing'}."
                + (f" About equal: {'; '.join(ties)}." if ties else "")
            )
        if parts:
            out.append(f"**{n} robots**, the best of the paper's strategies " + " And ".join(parts))
    return out


#: Ratios within this of 1 count as equal.
TIE = 0.01


def _against(
    paper: list[dict[str, Any]], ref: dict[str, Any]
) -> tuple[list[str], list[str], list[str]]:
    """The measures on which the paper's best beats ``ref``, those on which it does not, and
    those where they are about equal, each as words with the ratio and the strategy."""
    wins: list[str] = []
    losses: list[str] = []
    ties: list[str] = []
    for key, verb, better, worse in COMPARED:
        have = [r for r in paper if r.get(key) is not None]
        theirs = ref.get(key)
        if not have:
            if theirs is not None:
                losses.append(f"{verb} (never; the baseline at {_fmt(theirs, 1)})")
            continue
        best = min(have, key=lambda r: r[key])
        ours, who = best[key], label(best)
        if theirs is None:
            wins.append(f"{verb} (the baseline never does; {who} at {_fmt(ours, 1)})")
        elif abs(ours - theirs) <= TIE * max(abs(ours), abs(theirs)):
            ties.append(f"{verb} ({who}, {_fmt(ours, 1)} vs {_fmt(theirs, 1)})")
        elif theirs == 0:
            losses.append(f"{verb} {worse} ({who} at {_fmt(ours, 1)}, the baseline at 0)")
        else:
            ratio = ours / theirs
            text = f"{verb} {_ratio(ratio)} {better if ratio < 1 else worse} ({who})"
            (wins if ratio < 1 else losses).append(text)
    return wins, losses, ties


def _ratio(r: float) -> str:
    if r == 0 or not math.isfinite(r):
        return "inf x"
    return f"{(1 / r if r < 1 else r):.2f}x"


def coverage_time(out: Path, row: dict[str, Any], share: float = 0.99) -> float | None:
    """When the run's coverage first reached ``share`` (``None``: never)."""
    for t, c in curves(out, row):
        if c >= share:
            return float(t)
    return None


def centralised_check(map_label: str, rows: list[dict[str, Any]]) -> list[str]:
    """Is the centralised reference's distance within the distinguishable strategy's best?"""
    out = []
    by_n: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["status"] != "failed":
            by_n[int(r["robots"])].append(r)
    for n, rs in sorted(by_n.items()):
        cen = [r for r in rs if r["strategy"] == "centralised"]
        dist = [r for r in rs if r["strategy"] == "distinguishable"]
        if not cen or not dist:
            continue
        c = cen[0]["cumulative_distance"]
        best = min(dist, key=lambda r: r["cumulative_distance"])
        lb = cen[0].get("lower_bound")
        b = _fmt(best["cumulative_distance"])
        if c <= best["cumulative_distance"]:
            out.append(
                f"{n} robots: centralised {_fmt(c)} <= best distinguishable {b} "
                f"({label(best)}); lower bound {_fmt(lb)}: holds"
            )
        else:
            out.append(
                f"{n} robots: centralised {_fmt(c)} > best distinguishable {b} ({label(best)}): "
                "**does not hold** -- the reference minimises the makespan, and with "
                f"{n} robots it spends distance to shorten the longest tour (its makespan "
                f"{_fmt(cen[0]['execution_time'])} against {_fmt(best['execution_time'])})"
            )
    return out


def write_report(
    out: Path, report: Path, *, command: str, load: str = "", in_process: bool = False
) -> Path:
    """Write ``report`` (markdown) and its figures beside it from the runs in ``out``."""
    command = command.replace(" --report-only", "")  # the command that makes the runs too
    rows = [r for r in read_rows(out / "results.csv")]
    for r in rows:
        r["time_coverage_99"] = coverage_time(out, r)
    figs = report.parent / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    tlb = time_bounds(out, rows)
    lines = [
        "# Baselines: the paper's strategies against a centralised planner and frontier "
        "exploration",
        "",
        f"Made by `{command}`{' (' + load + ')' if load else ''}. Every figure comes from "
        + (
            "runs in one worker process each (`simulate`: the same oracle core, virtual clock "
            "and metrics as `circumnav run`, without Zenoh)"
            if in_process
            else "runs through the distributed path (an oracle process and agent processes "
            "over Zenoh)"
        )
        + ", one seed per point, with 3 seeded targets. See docs/baselines.md for what each "
        "baseline is, what the metrics mean, and a reading of these results. The lower bounds "
        "bound the circumnavigation of every obstacle (the paper's task and the centralised "
        "reference's); the frontier baseline only has to see the free space, so its distance "
        "may fall below them.",
        "",
    ]
    failed = [r for r in rows if r["status"] == "failed"]
    if failed:
        lines += [
            f"{len(failed)} of {len(rows)} runs failed: " + ", ".join(r["key"] for r in failed),
            "",
        ]
    for map_label, rs in _by_map(rows).items():
        name = figure(out, figs, map_label, rs, tlb)
        lines += [f"## {map_label}", "", f"![{map_label}](figures/{name})", ""]
        lines += ["**Where the distributed strategies win and lose.**", ""]
        lines += [f"- {s}" for s in verdicts(map_label, rs)] + [""]
        lines += [
            "**The centralised reference within the distinguishable strategy's best distance?**",
            "",
        ]
        lines += [f"- {s}" for s in centralised_check(map_label, rs)] + [""]
        lines += _table(rs, tlb)
    report.write_text("\n".join(lines) + "\n")
    return report


def _table(rows: list[dict[str, Any]], tlb: dict[tuple[str, int], float]) -> list[str]:
    head = (
        "| robots | strategy | complete | distance | lower bound | time | time bound "
        "| first target | all targets | all known | 99% covered | coverage | wall s |"
    )
    out = [head, "|" + "---|" * 13]
    for r in sorted(rows, key=lambda r: (int(r["robots"]), label(r))):
        out.append(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |".format(
                r["robots"],
                label(r),
                r["status"],
                _fmt(r.get("cumulative_distance")),
                _fmt(r.get("lower_bound")),
                _fmt(r.get("execution_time"), 1),
                _fmt(tlb.get((r["map"], int(r["robots"]))), 1),
                _fmt(r.get("time_first_target"), 1),
                _fmt(r.get("time_all_targets"), 1),
                _fmt(r.get("time_all_targets_known"), 1),
                _fmt(r.get("time_coverage_99"), 1),
                _fmt(r.get("coverage"), 4),
                _fmt(r.get("sweep_wall_seconds"), 1),
            )
        )
    return [*out, ""]
