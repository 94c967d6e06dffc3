"""The paper's findings (Sec 6, and Sec 5 checked on Sec 6's runs), each judged from a sweep table.

Every check returns a :class:`Finding` decided by the shared rules of
:mod:`circumnav.deploy.findings.rules` (fixed before any data: shares of agreeing units, a
tolerance and non-overlapping confidence intervals for every difference, "does not help"
failing both ways). The Sec 6.1 and 6.2 checks see the completed runs of the main plan only
(no experiment group, unbounded sensor, default strategy parameters); the checks of the video
experiments, of Sec 6.4 and of the theorems see every row, because completing is part of what
they judge. Nothing here is tuned to make a claim hold.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from circumnav.deploy.findings import distinguishable, experiments, indistinguishable
from circumnav.deploy.findings.rules import (
    HARM,
    RULES_TEXT,
    TOLERANCE,
    Finding,
    completed,
    verdict_of,
)
from circumnav.deploy.table import is_baseline, latest_by_key

#: Checks over the main plan's completed runs, in the paper's order.
PLAN_CHECKS = distinguishable.CHECKS + indistinguishable.CHECKS
#: Checks over every row (experiment groups, completeness).
ALL_ROW_CHECKS = experiments.CHECKS

__all__ = [
    "ALL_ROW_CHECKS",
    "HARM",
    "PLAN_CHECKS",
    "RULES_TEXT",
    "TOLERANCE",
    "Finding",
    "check_findings",
    "verdict_of",
]


def check_findings(rows: Iterable[Mapping[str, Any]]) -> list[Finding]:
    """Every finding, judged from ``rows`` (the newest row of each key counts)."""
    latest = latest_by_key(rows)
    plan = completed(r for r in latest if is_baseline(r))
    return [c(plan) for c in PLAN_CHECKS] + [c(latest) for c in ALL_ROW_CHECKS]
