"""Fig 20: time against the number of robots for disc robots, beside point robots (Sec 6.3).

The paper's reading: with a body, adding robots first shortens the exploration, then lengthens
it once the team saturates the free space (robots wait for each other in the corridors). One
map, one backtracking height; one line per robot radius (0: points). Means over seeds of the
runs that completed; a team size whose runs did not all complete says so on the plot, so a
missing point is never silent.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from circumnav.deploy.plot import ERROR_BARS, Figure, Stat, _finish, _plt, _slug, group, usable
from circumnav.deploy.table import latest_by_key, number

FIG20_GROUP = "fig20"


def _radius(r: Mapping[str, Any]) -> float:
    return number(r.get("robot_radius")) or 0.0


def fig20_series(rows: Iterable[Mapping[str, Any]]) -> dict[float, dict[int, Stat]]:
    """``{radius: {robots: Stat of execution_time}}`` over the Fig 20 group's completed runs."""
    runs = [dict(r, radius=_radius(r)) for r in usable(rows) if r.get("group") == FIG20_GROUP]
    data = group(runs, ("radius", "robots"), "execution_time")
    out: dict[float, dict[int, Stat]] = {}
    for (radius, robots), s in data.items():
        n = number(robots)
        if n is not None:
            out.setdefault(float(radius), {})[int(n)] = s
    return out


def fig20_missing(rows: Iterable[Mapping[str, Any]]) -> dict[float, dict[int, int]]:
    """``{radius: {robots: how many runs did not complete}}`` (incomplete or failed)."""
    out: dict[float, dict[int, int]] = {}
    for r in latest_by_key(rows):
        n = number(r.get("robots"))
        if r.get("group") != FIG20_GROUP or r.get("status") == "ok" or n is None:
            continue
        per = out.setdefault(_radius(r), {})
        per[int(n)] = per.get(int(n), 0) + 1
    return out


def _label(radius: float) -> str:
    return "point robots" if radius == 0 else f"discs, R = {radius:g}"


def plot_discs(rows: Iterable[Mapping[str, Any]], out: Path) -> list[Figure]:
    """Fig 20 if the table has its runs; returns what was drawn."""
    rows = list(rows)
    series, missing = fig20_series(rows), fig20_missing(rows)
    if not any(series.values()):
        return []
    first = next(r for r in usable(rows) if r.get("group") == FIG20_GROUP)
    mp, h = first.get("map"), first.get("backtrack")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for k, radius in enumerate(sorted(series)):
        pts = series[radius]
        xs = sorted(pts)
        es = [pts[x].ci for x in xs]
        ax.errorbar(xs, [pts[x].mean for x in xs], yerr=es if any(es) else None, marker="o",
                    capsize=3, color=f"C{k}", label=_label(radius))  # fmt: skip
        for n, count in sorted(missing.get(radius, {}).items()):
            # At the foot of the plot, at that team size: the point is missing for a reason.
            ax.annotate(
                f"{count} not complete",
                (n, 0),
                xycoords=("data", "axes fraction"),
                xytext=(0, 4),
                textcoords="offset points",
                rotation=90,
                fontsize=6,
                color=f"C{k}",
            )
    ax.set_xlabel("number of robots")
    ax.set_ylabel("execution time (virtual s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    title = f"Fig 20: time against team size, {mp}, h = {h}"
    ax.set_title(title, fontsize=9)
    path = out / f"fig20_discs_{_slug(str(mp))}.png"
    _finish(fig, ax, path)
    return [
        Figure(
            path,
            "Fig 20",
            title,
            "execution time against the number of robots for disc robots and for point robots "
            "(" + ERROR_BARS + "; a size with runs that did not complete is marked)",
        )
    ]
