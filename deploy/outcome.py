"""How a run ended, as ``circumnav run``'s exit status and one line for the person.

| status | meaning |
|---|---|
| 0 | complete: every reachable obstacle circumnavigated and every robot finished (or a search
  with `--stop-when-found` ended when the team knew every target) |
| 3 | ended incomplete: stalled, every robot crashed, no progress, a time limit, or every robot
  finished with obstacles left |
| 2 | bad input (a :class:`~circumnav.protocol.errors.UserError`, before or while starting) |
| 130 | interrupted (Ctrl-C, SIGTERM to the launcher or to the oracle) |

Status 3 comes with one line naming why (which robots waited for what, or that no robot is left)
and where the metrics are. The reasons come from ``metrics.json`` alone, so a run folder can be
judged again later (:func:`judge`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

COMPLETE = 0
INCOMPLETE = 3
BAD_INPUT = 2
INTERRUPTED = 130


@dataclass(frozen=True)
class Outcome:
    """The exit status of a run and, for status 3, why."""

    status: int
    why: str = ""


def judge(metrics: dict[str, Any]) -> Outcome:
    """The outcome of a run from its metrics (see the module docstring)."""
    if metrics.get("interrupted"):
        return Outcome(INTERRUPTED, "interrupted")
    if metrics.get("complete") or metrics.get("mission_over_at") is not None:
        # A search that stopped when found (--stop-when-found) did what it was asked.
        return Outcome(COMPLETE)
    return Outcome(INCOMPLETE, _why(metrics))


def _why(metrics: dict[str, Any]) -> str:
    ended = metrics.get("ended") or {}
    how = ended.get("how")
    crashed = [
        c.get("robot") if isinstance(c, dict) else c for c in metrics.get("robots_crashed", [])
    ]
    robots = int(metrics.get("robots") or 0)
    left = _obstacles_left(metrics)
    if how == "stalled":
        waiting = list(ended.get("waiting") or [])
        return (
            f"stalled at virtual time {float(ended.get('time', 0.0)):.4g}: robot(s) "
            f"{_ids(waiting)} wait for a message with no timeout that no robot can send"
            f" (--wait-timeout none){left}"
        )
    if how in ("no_progress", "wall_limit"):
        return f"{ended.get('why', how)}{left}"
    if robots and len(crashed) >= robots:
        return f"no robot is left: all {robots} crashed{left}"
    finished = [r for r in range(robots) if r not in set(crashed)]
    text = f"every robot finished{left}" if finished else "no robot finished"
    if crashed:
        text += f"; robot(s) {_ids(sorted(crashed))} crashed"
    return text


def _obstacles_left(metrics: dict[str, Any]) -> str:
    done = metrics.get("obstacles_circumnavigated")
    total = metrics.get("obstacles_reachable", metrics.get("obstacles"))
    if done is None or total is None or done >= total:
        return ""
    return f", with {done} of {total} obstacles circumnavigated"


def _ids(ids: list[Any], most: int = 8) -> str:
    shown = ", ".join(str(i) for i in ids[:most])
    return shown + (f" and {len(ids) - most} more" if len(ids) > most else "")


def incomplete_line(outcome: Outcome, metrics_path: Path) -> str:
    """The one line printed for status 3."""
    return f"run incomplete: {outcome.why}; metrics in {metrics_path}"
