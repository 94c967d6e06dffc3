"""Behaviour is pinned: every golden case gives exactly its stored metrics.

See :mod:`tests.golden.cases`. Any difference -- one action, one message, the last bit of a
distance -- fails, and the message names the keys that changed. Only wall time, the run id and the
wire's retransmission counts are left out.
"""

from __future__ import annotations

from typing import Any

import pytest

from tests.golden.cases import CASES, Case, expected, run_case


def _diff(want: Any, got: Any, path: str = "") -> list[str]:
    if isinstance(want, dict) and isinstance(got, dict):
        out: list[str] = []
        for k in sorted(set(want) | set(got)):
            if k not in got:
                out.append(f"{path}{k}: missing")
            elif k not in want:
                out.append(f"{path}{k}: new ({got[k]!r})")
            else:
                out.extend(_diff(want[k], got[k], f"{path}{k}."))
        return out
    return [] if want == got else [f"{path[:-1]}: {want!r} -> {got!r}"]


@pytest.mark.parametrize(
    "case",
    [pytest.param(c, marks=pytest.mark.slow) if c.slow else c for c in CASES],
    ids=lambda c: c.name,
)
def test_metrics_unchanged(case: Case) -> None:
    got = run_case(case)
    diffs = _diff(expected(case), got)
    assert not diffs, f"{case.name} changed:\n" + "\n".join(diffs[:20])


def test_cases_have_distinct_names() -> None:
    names = [c.name for c in CASES]
    assert len(names) == len(set(names))


def test_fault_cases_complete() -> None:
    """Every case but the lone circumnavigation (which by design visits one obstacle) must
    complete, or it would pin a failure rather than behaviour; the fault cases exercise the
    tolerant protocol."""
    for case in CASES:
        if case.strategy != "circumnavigate":
            assert expected(case)["complete"], case.name
