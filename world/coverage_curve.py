"""Coverage over time (docs/baselines.md), for reports: the covered share of the free area
after each first visit of a place, from the robots' recorded paths.

Computed at the end of a run, when asked (``RunSettings.coverage_curve``): it cuts every visited
place's visibility polygon out of the free area once more, in the order of first visits.
"""

from __future__ import annotations

from typing import Any

#: Points of the curve at most (later points of a busy stretch are kept; the last is always).
MAX_POINTS = 400


def first_visits(core: Any) -> list[tuple[float, int]]:
    """``(virtual time, place)`` of each place's first visit, in time order."""
    first: dict[int, float] = {}
    for robot in core.robots.values():
        for t, place in robot.path:
            if place not in first or t < first[place]:
                first[place] = t
    return sorted((t, p) for p, t in first.items())


def coverage_curve(core: Any, tracker: Any) -> list[list[float]]:
    """``[[t, coverage], ...]``: coverage right after each first visit (``tracker``: a fresh
    coverage tracker of the run's kind)."""
    out: list[list[float]] = []
    for t, place in first_visits(core):
        tracker.visit(place)
        c = tracker.coverage()
        if out and out[-1][0] == t:
            out[-1][1] = c
        elif not out or c > out[-1][1]:
            out.append([t, c])
    if len(out) > MAX_POINTS:
        step = len(out) / MAX_POINTS
        keep = sorted({int(i * step) for i in range(MAX_POINTS)} | {len(out) - 1})
        out = [out[i] for i in keep]
    return out
