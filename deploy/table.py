"""The results table of a sweep: one CSV row per run, columns the union of every row's keys.

Rows are appended as runs finish. A row that brings a new column (a failed run has fewer columns
than a finished one; a new metric may appear) rewrites the file with the widened header, so the
file is always a valid CSV that any tool reads. Reading gives numbers back as numbers.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

_FIRST = ["key", "map", "map_kind", "robots", "strategy", "backtrack", "seed", "status", "error"]


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def parse_cell(text: str) -> Any:
    """``""`` -> None, ``true``/``false`` -> bool, numbers -> int/float, else the text."""
    if text == "":
        return None
    if text in ("true", "True"):
        return True
    if text in ("false", "False"):
        return False
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _order(columns: Iterable[str]) -> list[str]:
    cols = list(dict.fromkeys(columns))
    first = [c for c in _FIRST if c in cols]
    return first + sorted(c for c in cols if c not in _FIRST)


class ResultsTable:
    """A CSV file of sweep rows (``key`` identifies the point)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def header(self) -> list[str]:
        if not self.path.exists():
            return []
        with self.path.open(newline="") as f:
            return next(csv.reader(f), [])

    def rows(self) -> list[dict[str, Any]]:
        """Every row in file order, cells parsed."""
        return read_rows(self.path)

    def finished_keys(self, *, include_failed: bool = True) -> set[str]:
        """Keys that have a row (failed rows count unless ``include_failed`` is false)."""
        return {
            str(r["key"])
            for r in self.rows()
            if r.get("key") and (include_failed or r.get("status") != "failed")
        }

    def append(self, row: Mapping[str, Any]) -> None:
        """Append one row; widen (rewrite) the file when the row brings new columns."""
        header = self.header()
        if header and set(row) <= set(header):
            with self.path.open("a", newline="") as f:
                csv.writer(f).writerow([_cell(row.get(c)) for c in header])
            return
        old = self.rows() if header else []
        cols = _order([*header, *row])
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            for r in [*old, row]:
                w.writerow([_cell(r.get(c)) for c in cols])
        os.replace(tmp, self.path)


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a results CSV, cells parsed (missing file: no rows)."""
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [{k: parse_cell(v) for k, v in r.items()} for r in csv.DictReader(f)]


def latest_by_key(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The last row of every key (a retried point's newest result), in first-seen order."""
    out: dict[str, dict[str, Any]] = {}
    for r in rows:
        out[str(r.get("key"))] = dict(r)
    return list(out.values())


def _blank(v: Any) -> bool:
    return v is None or v == ""


def is_baseline(row: Mapping[str, Any]) -> bool:
    """A run of a plan's main sweep: no experiment group, an unbounded sensor and the
    strategy's default parameters, point robots (older tables have none of these columns)."""
    radius = number(row.get("robot_radius"))
    return all(_blank(row.get(k)) for k in ("group", "sensor_range", "params")) and not radius


def number(v: Any) -> float | None:
    """A finite float, or None."""
    if isinstance(v, bool) or v is None:
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None
