"""Fig 22: exploring with a bounded sensor range (Sec 6.4), against the unbounded sensor.

Two panels over the sensor range R (one map, one team): the coverage (seen area / free area) and
the share of the map's obstacles circumnavigated, one line per strategy, each with its unbounded
run as a dashed line. Means over seeds of the runs that completed; error bars are the 95 %
confidence interval (as every figure of :mod:`circumnav.deploy.plot`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from circumnav.deploy.plot import ERROR_BARS, Figure, Stat, _finish, _plt, _slug, group, usable
from circumnav.deploy.table import number

RANGE_GROUP = "range"


def _circ_share(r: Mapping[str, Any]) -> float | None:
    c, n = number(r.get("obstacles_circumnavigated")), number(r.get("obstacles"))
    return c / n if c is not None and n else None


def range_series(
    rows: Iterable[Mapping[str, Any]], metric: str
) -> dict[str, tuple[dict[float, Stat], Stat | None]]:
    """``{strategy: ({R: Stat}, unbounded Stat)}`` of ``metric`` over the range group's runs
    (``metric`` ``"circumnavigated"`` is the share of obstacles circumnavigated)."""
    runs: list[dict[str, Any]] = [dict(r) for r in usable(rows) if r.get("group") == RANGE_GROUP]
    if metric == "circumnavigated":
        for r in runs:
            r["circumnavigated"] = _circ_share(r)
    out: dict[str, tuple[dict[float, Stat], Stat | None]] = {}
    data = group(runs, ("strategy", "sensor_range"), metric)
    for strategy in sorted({k[0] for k in data}):
        bounded = {float(k[1]): s for k, s in data.items() if k[0] == strategy and number(k[1])}
        free = next((s for k, s in data.items() if k[0] == strategy and number(k[1]) is None), None)
        out[str(strategy)] = (bounded, free)
    return out


def plot_range(rows: Iterable[Mapping[str, Any]], out: Path) -> list[Figure]:
    """Fig 22 if the table has bounded-range runs; returns what was drawn."""
    rows = list(rows)
    cov = range_series(rows, "coverage")
    if not any(b for b, _ in cov.values()):
        return []
    circ = range_series(rows, "circumnavigated")
    runs = [r for r in usable(rows) if r.get("group") == RANGE_GROUP]
    mp, n, h = runs[0].get("map"), runs[0].get("robots"), runs[0].get("backtrack")
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.2))
    for ax, series, label in (
        (axes[0], cov, "coverage (seen / free area)"),
        (axes[1], circ, "obstacles circumnavigated (share)"),
    ):
        for k, (strategy, (bounded, free)) in enumerate(sorted(series.items())):
            color = f"C{k}"
            xs = sorted(bounded)
            es = [bounded[x].ci for x in xs]
            ax.errorbar(
                xs,
                [bounded[x].mean for x in xs],
                yerr=es if any(es) else None,
                marker="o",
                capsize=3,
                color=color,
                label=f"{strategy}, bounded range",
            )
            if free is not None:
                ax.axhline(free.mean, color=color, ls="--", lw=1, label=f"{strategy}, unbounded")
        ax.set_xlabel("sensor range R")
        ax.set_ylabel(label)
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    title = f"Fig 22: bounded vs unbounded sensor, {mp}, {n} robots, h = {h}"
    fig.suptitle(title)
    path = out / f"fig22_range_{_slug(str(mp))}.png"
    _finish(fig, axes[1], path)
    return [
        Figure(
            path,
            "Fig 22",
            title,
            "coverage and the share of obstacles circumnavigated against the sensor range R, "
            "with the unbounded sensor's as dashed lines (" + ERROR_BARS + ")",
        )
    ]
