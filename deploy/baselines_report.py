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


def figure(
    out: Path,
    figs: Path,
    map_label: str,
    rows: list[dict[str, Any]],
    tlb: dict[tuple[str, int], float],
) -> str:
    """The map's figure (four panels); its file name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(20, 4.6))
    series: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        series[label(r)].append(r)
    for name, rs in sorted(series.items()):
        rs = sorted(rs, key=lambda r: int(r["robots"]))
        n = [int(r["robots"]) for r in rs]
        style = "--" if "reference" in name or "baseline" in name else "-"
        axes[0].plot(n, [r["cumulative_distance"] for r in rs], style, marker="o", label=name)
        axes[1].plot(n, [r["execution_time"] for r in rs], style, marker="o", label=name)
        axes[2].plot(n, [r["time_all_targets"] for r in rs], style, marker="o", label=name)
    ok = [r for r in rows if r.get("lower_bound")]
    if ok:
        axes[0].axhline(ok[0]["lower_bound"], color="k", lw=1, ls=":", label="lower bound")
    bounds = sorted((n, v) for (m, n), v in tlb.items() if m == map_label)
    if bounds:
        axes[1].plot([b[0] for b in bounds], [b[1] for b in bounds], "k:", label="time lower bound")
    for ax, title in zip(
        axes[:3], ("cumulative distance", "execution time", "time to all 3 targets"), strict=True
    ):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("robots")
        ax.set_title(title)
    sizes = sorted({int(r["robots"]) for r in rows})
    pick = 20 if 20 in sizes else sizes[len(sizes) // 2]
    for r in sorted((r for r in rows if int(r["robots"]) == pick), key=label):
        c = curves(out, r)
        if c:
            axes[3].step([p[0] for p in c], [p[1] for p in c], where="post", label=label(r))
    axes[3].set_xscale("symlog", linthresh=1.0)
    axes[3].set_xlabel("virtual time")
    axes[3].set_title(f"coverage over time, {pick} robots")
    axes[3].set_ylim(0, 1.02)
    axes[0].legend(fontsize=7)
    axes[3].legend(fontsize=7)
    fig.suptitle(map_label)
    fig.tight_layout()
    name = f"{map_label.replace(':', '-')}.png"
    fig.savefig(figs / name, dpi=90)
    plt.close(fig)
    return name


def verdicts(map_label: str, rows: list[dict[str, Any]]) -> list[str]:
    """Where the distributed strategies win and lose on one map, in words (fixed rules)."""
    out: list[str] = []
    by_n: dict[int, dict[str, dict[str, Any]]] = defaultdict(dict)
    for r in rows:
        if r["status"] != "failed":
            by_n[int(r["robots"])][label(r)] = r
    for n in sorted(by_n):
        runs = by_n[n]
        paper = [r for name, r in runs.items() if r["strategy"] in PAPER]
        cen = runs.get("centralised reference")
        fro = runs.get("frontier baseline")
        if not paper:
            continue
        best_d = min(paper, key=lambda r: r["cumulative_distance"])
        best_t = min(paper, key=lambda r: r["execution_time"])
        d_best, t_best = _fmt(best_d["cumulative_distance"]), _fmt(best_t["execution_time"])
        parts = [
            f"**{n} robots**: the best of the paper's strategies travels {d_best} "
            f"({label(best_d)}) and ends at {t_best} ({label(best_t)})"
        ]
        for name, ref in (("the centralised reference", cen), ("the frontier baseline", fro)):
            if ref is None:
                continue
            dr = best_d["cumulative_distance"] / ref["cumulative_distance"]
            tr = best_t["execution_time"] / ref["execution_time"]
            word_d = "less" if dr < 1 else "more"
            word_t = "sooner" if tr < 1 else "later"
            parts.append(
                f"against {name} it travels {_ratio(dr)} {word_d} and ends {_ratio(tr)} {word_t}"
            )
        found = [r for r in paper if r.get("time_all_targets") is not None]
        if found and fro is not None and fro.get("time_all_targets") is not None:
            best_f = min(found, key=lambda r: r["time_all_targets"])
            fr = best_f["time_all_targets"] / fro["time_all_targets"]
            parts.append(
                f"it finds all targets {_ratio(fr)} {'sooner' if fr < 1 else 'later'} "
                f"than the frontier baseline ({label(best_f)})"
            )
        out.append("; ".join(parts) + ".")
    return out


def _ratio(r: float) -> str:
    return f"{(1 / r if r < 1 else r):.2f}x"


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


def write_report(out: Path, report: Path, *, command: str, load: str = "") -> Path:
    """Write ``report`` (markdown) and its figures beside it from the runs in ``out``."""
    rows = [r for r in read_rows(out / "results.csv")]
    figs = report.parent / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    tlb = time_bounds(out, rows)
    lines = [
        "# Baselines: the paper's strategies against a centralised planner and frontier "
        "exploration",
        "",
        f"Made by `{command}`{' (' + load + ')' if load else ''}. Every figure comes from runs "
        "through the distributed path (an oracle process and agent processes over Zenoh), one "
        "seed per point, with 3 seeded targets. See docs/baselines.md for what each baseline is "
        "and what the metrics mean.",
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
        "| first target | all targets | all known | coverage | wall s |"
    )
    out = [head, "|" + "---|" * 12]
    for r in sorted(rows, key=lambda r: (int(r["robots"]), label(r))):
        out.append(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |".format(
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
                _fmt(r.get("coverage"), 4),
                _fmt(r.get("sweep_wall_seconds"), 1),
            )
        )
    return [*out, ""]
