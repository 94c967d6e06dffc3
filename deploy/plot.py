"""``circumnav plot``: the paper's figure types (Sec 6, Figs 9-12 and 14-17) from a sweep table.

Every bar or point is the mean over seeds of the runs that completed (``status == ok``); the error
bar is the 95 % confidence interval of that mean (Student's t, ``n - 1`` degrees of freedom). With
a single seed there is no interval and no error bar. Robot counts are categories on bar charts and
a log-scale axis on line charts (the paper's counts run from 5 to 500).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from circumnav.deploy.table import is_baseline, latest_by_key, number

ERROR_BARS = "mean ± 95% CI over seeds (Student t); no bar with one seed"

# Which paper figure a map family's distinguishable plots correspond to.
_DIST_FIG = {"grid": "9a", "few": "9b", "chain": "10b", "world": "11b"}
_TIME_FIG = {"grid": "12a", "few": "12b", "chain": "12c", "world": "12d"}
_INDIST_FIG = {"grid": "a", "few": "b"}

METRIC_LABEL = {
    "cumulative_distance": "cumulative distance (all robots)",
    "execution_time": "execution time (virtual s)",
    "distance_all_obstacles_circumnavigated": "distance when every obstacle was circumnavigated",
    "time_all_obstacles_circumnavigated": "time when every obstacle was circumnavigated",
}


@dataclass(frozen=True)
class Stat:
    """Mean, 95 % CI half-width (0 with one value) and count of one group."""

    mean: float
    ci: float
    n: int


def ci95(values: Sequence[float]) -> float:
    """Half-width of the 95 % confidence interval of the mean (0 for fewer than two values)."""
    n = len(values)
    if n < 2:
        return 0.0
    from scipy import stats

    m = sum(values) / n
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))
    return float(stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n))


def stat(values: Sequence[float]) -> Stat:
    return Stat(sum(values) / len(values), ci95(values), len(values))


def usable(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The newest row of every point, kept only if the run completed."""
    return [r for r in latest_by_key(rows) if r.get("status") == "ok"]


def group(
    rows: Iterable[Mapping[str, Any]],
    keys: Sequence[str],
    metric: str,
    where: Callable[[Mapping[str, Any]], bool] = lambda r: True,
) -> dict[tuple[Any, ...], Stat]:
    """``{(key values): Stat}`` of ``metric`` over the rows matching ``where``."""
    acc: dict[tuple[Any, ...], list[float]] = defaultdict(list)
    for r in rows:
        if not where(r):
            continue
        v = number(r.get(metric))
        if v is not None:
            acc[tuple(r.get(k) for k in keys)].append(v)
    return {k: stat(v) for k, v in acc.items()}


@dataclass(frozen=True)
class Figure:
    """A drawn figure: where it is, which paper figure it mirrors, and what it shows."""

    path: Path
    paper: str
    title: str
    shows: str


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _slug(map_label: str) -> str:
    return map_label.replace(":", "-").replace("@", "-m")


def bars_by_robots(
    rows: Sequence[Mapping[str, Any]],
    *,
    map_label: str,
    strategy: str,
    metric: str,
    title: str,
    path: Path,
) -> bool:
    """Grouped bars: one group per robot count, one bar per backtracking height."""
    where = lambda r: r.get("map") == map_label and r.get("strategy") == strategy  # noqa: E731
    data = group(rows, ("robots", "backtrack"), metric, where)
    if not data:
        return False
    robots = sorted({k[0] for k in data})
    hs = sorted({k[1] for k in data})
    plt = _plt()
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(robots) + 3), 4.2))
    width = 0.8 / len(hs)
    cmap = plt.get_cmap("viridis")
    for j, h in enumerate(hs):
        xs, ys, es = [], [], []
        for i, n in enumerate(robots):
            s = data.get((n, h))
            if s is not None:
                xs.append(i + (j - (len(hs) - 1) / 2) * width)
                ys.append(s.mean)
                es.append(s.ci)
        ax.bar(
            xs,
            ys,
            width,
            yerr=es if any(es) else None,
            capsize=3,
            label=f"h = {h}",
            color=cmap(j / max(1, len(hs) - 1) * 0.85),
        )
    ax.set_xticks(range(len(robots)), [str(n) for n in robots])
    ax.set_xlabel("number of robots")
    ax.set_ylabel(METRIC_LABEL.get(metric, metric))
    ax.set_title(title)
    ax.legend(title="backtracking", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    _finish(fig, ax, path)
    return True


def lines_by_robots(
    series: Sequence[tuple[str, dict[int, Stat]]],
    *,
    ylabel: str,
    title: str,
    path: Path,
) -> bool:
    """Lines over robot count (log x), one per ``(label, {robots: Stat})`` series."""
    series = [(lab, d) for lab, d in series if d]
    if not series:
        return False
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    robots: set[int] = set()
    values = [s.mean for _, d in series for s in d.values()]
    for label, d in series:
        xs = sorted(d)
        robots.update(xs)
        es = [d[x].ci for x in xs]
        ax.errorbar(
            xs,
            [d[x].mean for x in xs],
            yerr=es if any(es) else None,
            marker="o",
            capsize=3,
            label=label,
        )
    if len(robots) > 1 and max(robots) / max(1, min(robots)) >= 4:
        ax.set_xscale("log")
    ax.set_xticks(sorted(robots), [str(n) for n in sorted(robots)])
    if min(values) > 0 and max(values) / min(values) > 20:
        ax.set_yscale("log")  # e.g. indistinguishable runs an order of magnitude longer
    ax.minorticks_off()
    ax.set_xlabel("number of robots")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _finish(fig, ax, path)
    return True


def _finish(fig: Any, ax: Any, path: Path) -> None:
    ax.text(
        1.0,
        -0.16,
        ERROR_BARS,
        transform=ax.transAxes,
        ha="right",
        va="top",
        fontsize=7,
        color="0.4",
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    _plt().close(fig)


def _by_robots(
    rows: Sequence[Mapping[str, Any]], metric: str, where: Callable[[Mapping[str, Any]], bool]
) -> dict[int, Stat]:
    return {k[0]: v for k, v in group(rows, ("robots",), metric, where).items()}


def _distinguishable_at(mp: str, h: int) -> Callable[[Mapping[str, Any]], bool]:
    def where(r: Mapping[str, Any]) -> bool:
        return r["map"] == mp and r["strategy"] == "distinguishable" and r["backtrack"] == h

    return where


def plot_all(rows: Iterable[Mapping[str, Any]], out: Path) -> list[Figure]:
    """Every figure of Figs 9-17 the table has data for (the main sweep's runs: no experiment
    group, unbounded sensor, default strategy parameters), as PNGs in ``out``."""
    rows = [r for r in usable(rows) if is_baseline(r)]
    maps = sorted({str(r["map"]) for r in rows}, key=lambda m: (m.split(":")[0], m))
    kind = {str(r["map"]): str(r.get("map_kind")) for r in rows}
    figs: list[Figure] = []
    for mp in maps:
        for draw in (_distinguishable_figs, _indistinguishable_figs, _comparison_fig):
            figs.extend(draw(rows, mp, kind[mp], out))
    return sorted(figs, key=lambda f: (_fig_number(f.paper), f.paper, str(f.path)))


def _distinguishable_figs(
    rows: Sequence[Mapping[str, Any]], mp: str, k: str, out: Path
) -> list[Figure]:
    """Figs 9-12: distance and time by robot count, one bar per h."""
    slug = _slug(mp)
    figs = []
    for metric, tag, fid, what, shows in (
        (
            "cumulative_distance",
            "distance",
            _DIST_FIG.get(k, "9-like"),
            "cumulative distance",
            "cumulative distance of all robots at the end of the run",
        ),
        (
            "execution_time",
            "time",
            _TIME_FIG.get(k, "12-like"),
            "execution time",
            "time until the last robot finished (virtual seconds)",
        ),
    ):
        title = f"Fig {fid}: {what}, distinguishable, {mp}"
        p = out / f"fig{fid}_{tag}_distinguishable_{slug}.png"
        if bars_by_robots(
            rows, map_label=mp, strategy="distinguishable", metric=metric, title=title, path=p
        ):
            shown = f"{shows}, grouped by robot count, one bar per backtracking height h"
            figs.append(Figure(p, f"Fig {fid}", title, shown))
    return figs


def _indistinguishable(mp: str) -> Callable[[Mapping[str, Any]], bool]:
    def where(r: Mapping[str, Any]) -> bool:
        return r.get("map") == mp and r.get("strategy") == "indistinguishable"

    return where


def _indistinguishable_figs(
    rows: Sequence[Mapping[str, Any]], mp: str, k: str, out: Path
) -> list[Figure]:
    """Figs 14 and 15: first visit against the end, distance and time."""
    ind = _indistinguishable(mp)
    slug, sub = _slug(mp), _INDIST_FIG.get(k, "")
    figs = []
    title = f"Fig 14{sub}: distance, indistinguishable, {mp}"
    p = out / f"fig14{sub}_distance_indistinguishable_{slug}.png"
    if lines_by_robots(
        [
            (
                "every obstacle circumnavigated (first visit)",
                _by_robots(rows, "distance_all_obstacles_circumnavigated", ind),
            ),
            ("every bitangent traveled (end)", _by_robots(rows, "cumulative_distance", ind)),
        ],
        ylabel="cumulative distance (all robots)",
        title=title,
        path=p,
    ):
        shows = (
            "cumulative distance when every obstacle had been "
            "circumnavigated against the distance when every bitangent had been traveled"
        )
        figs.append(Figure(p, f"Fig 14{sub}", title, shows))
    title = f"Fig 15{sub}: execution time, indistinguishable, {mp}"
    p = out / f"fig15{sub}_time_indistinguishable_{slug}.png"
    if lines_by_robots(
        [
            ("every bitangent traveled (end)", _by_robots(rows, "execution_time", ind)),
            (
                "every obstacle circumnavigated",
                _by_robots(rows, "time_all_obstacles_circumnavigated", ind),
            ),
        ],
        ylabel="time (virtual s)",
        title=title,
        path=p,
    ):
        shows = (
            "execution time with indistinguishable obstacles, and "
            "the time at which every obstacle had been circumnavigated"
        )
        figs.append(Figure(p, f"Fig 15{sub}", title, shows))
    return figs


def _comparison_fig(rows: Sequence[Mapping[str, Any]], mp: str, k: str, out: Path) -> list[Figure]:
    """Figs 16 and 17: distinguishable (one line per h) against indistinguishable."""
    hs = sorted(
        {r["backtrack"] for r in rows if r["map"] == mp and r["strategy"] == "distinguishable"}
    )
    series = [
        (
            f"distinguishable, h = {h}",
            _by_robots(rows, "execution_time", _distinguishable_at(mp, h)),
        )
        for h in hs
    ]
    series.append(("indistinguishable", _by_robots(rows, "execution_time", _indistinguishable(mp))))
    fid = {"grid": "16", "few": "17"}.get(k, "16-like")
    title = f"Fig {fid}: distinguishable vs indistinguishable, {mp}"
    p = out / f"fig{fid}_compare_{_slug(mp)}.png"
    both = len([s for s in series if s[1]]) >= 2 and bool(series[-1][1])
    if both and lines_by_robots(series, ylabel="execution time (virtual s)", title=title, path=p):
        shows = (
            "execution time with distinguishable obstacles (one line "
            "per h) against indistinguishable obstacles"
        )
        return [Figure(p, f"Fig {fid}", title, shows)]
    return []


def _fig_number(paper: str) -> int:
    digits = "".join(c for c in paper.split()[-1] if c.isdigit())
    return int(digits) if digits else 99
