"""How a run ended: the exit status and the one line (deploy/outcome.py), and the summary."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from circumnav.deploy.outcome import Outcome, incomplete_line, judge
from circumnav.deploy.summary import summary_table

BASE = {"robots": 3, "obstacles": 4, "obstacles_reachable": 4, "robots_crashed": []}


def test_complete_interrupted_and_incomplete() -> None:
    assert judge({**BASE, "complete": True}) == Outcome(0)
    assert judge({**BASE, "complete": False, "interrupted": True}).status == 130
    o = judge({**BASE, "complete": False, "obstacles_circumnavigated": 2})
    assert o == Outcome(3, "every robot finished, with 2 of 4 obstacles circumnavigated")


def test_reasons_name_who_waited_and_who_is_left() -> None:
    stalled = {"how": "stalled", "time": 12.5, "waiting": [1, 2]}
    o = judge({**BASE, "obstacles_circumnavigated": 1, "ended": stalled})
    assert o.why.startswith("stalled at virtual time 12.5: robot(s) 1, 2 wait for a message")
    o = judge({**BASE, "obstacles_circumnavigated": 0, "robots_crashed": [0, 1, 2]})
    assert o.why == "no robot is left: all 3 crashed, with 0 of 4 obstacles circumnavigated"
    o = judge({**BASE, "obstacles_circumnavigated": 4, "ended": {"how": "no_progress", "why": "x"}})
    assert o.why == "x"
    line = incomplete_line(o, Path("runs/a/metrics.json"))
    assert line == "run incomplete: x; metrics in runs/a/metrics.json"


def _backtrack_cell(metrics: dict) -> str:
    console = Console(width=100, record=True)
    console.print(summary_table(metrics))
    (row,) = [ln for ln in console.export_text().splitlines() if "backtrack h" in ln]
    return row.split()[-2]


def test_summary_shows_a_dash_for_backtrack_when_the_strategy_has_none() -> None:
    assert _backtrack_cell({"strategy": "distinguishable", "backtrack": 1}) == "1"
    assert _backtrack_cell({"strategy": "indistinguishable", "backtrack": 1}) == "-"
    assert _backtrack_cell({"strategy": "circumnavigate", "backtrack": 0}) == "-"


def test_an_agent_process_that_ended_badly_is_named_with_its_log(tmp_path: Path) -> None:
    from circumnav.deploy.run_main import agent_failures

    (tmp_path / "agents-1.log").write_text("starting\nerror: the router refused this session\n")
    lines = agent_failures([0, 2, -9], tmp_path)
    assert lines == [
        "agent process 1 exited with status 2: error: the router refused this session "
        f"(see {tmp_path / 'agents-1.log'})",
        f"agent process 2 was killed (see {tmp_path / 'agents-2.log'})",
    ]
    assert agent_failures([0, 0], tmp_path) == []
