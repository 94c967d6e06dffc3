"""The summary table ``circumnav run`` prints at the end of a run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.table import Table


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e5 else f"{v:.6g}"
    if v is None:
        return "-"
    return str(v)


#: Strategies that have no backtracking height (Sec 3.5 is the distinguishable strategy's).
_NO_BACKTRACK = ("indistinguishable", "circumnavigate")


def _uses_backtrack(metrics: dict[str, Any]) -> bool:
    # A distinguishable run on a map without colours runs Sec 4, which has no h either.
    if metrics.get("strategy") in _NO_BACKTRACK:
        return False
    return metrics.get("distinguishable", True) is not False


def summary_table(metrics: dict[str, Any], out_dir: Path | None = None) -> Table:
    """A two-column table of the run's headline measures."""
    title = "circumnav run" + (f" -> {out_dir}" if out_dir is not None else "")
    t = Table(title=title, show_header=False)
    t.add_column("measure", style="bold")
    t.add_column("value", justify="right")
    msgs = metrics.get("messages", {})
    lb = metrics.get("lower_bounds") or {}
    rows = [
        ("complete", metrics.get("complete")),
        ("strategy", metrics.get("strategy")),
        ("robots", metrics.get("robots")),
        ("backtrack h", metrics.get("backtrack") if _uses_backtrack(metrics) else None),
        ("seed", metrics.get("seed")),
        (
            "obstacles circumnavigated",
            f"{metrics.get('obstacles_circumnavigated')}/{metrics.get('obstacles')}",
        ),
        ("coverage", f"{metrics.get('coverage', 0.0):.2%}"),
        ("cumulative distance", metrics.get("cumulative_distance")),
        ("lower bound", lb.get("total")),
        ("distance / lower bound", metrics.get("distance_ratio")),
        ("execution time (virtual)", metrics.get("execution_time")),
        ("all obstacles circumnavigated at", metrics.get("time_all_obstacles_circumnavigated")),
        (
            "bitangents traveled",
            f"{metrics.get('bitangents_traveled')}/{metrics.get('bitangents')}",
        ),
        (
            "messages sent/delivered/dropped",
            f"{msgs.get('sent')}/{msgs.get('delivered')}/{msgs.get('dropped')}",
        ),
        ("robot actions", metrics.get("actions")),
        ("robots crashed", len(metrics.get("robots_crashed", []))),
        ("wall seconds", metrics.get("wall_seconds")),
    ]
    for k, v in rows:
        t.add_row(k, _fmt(v))
    return t
