"""The golden metrics hold through the distributed path too: the oracle and the agent processes
as real processes over real Zenoh on loopback (``circumnav run``), the same figures as in process.

Only ``strategy_failures`` is missing there: the oracle cannot see inside an agent process.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tests.golden.cases import CASES, MAPS, Case, expected, stable

pytestmark = pytest.mark.integration

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
#: One case of each kind: backtracking, the indistinguishable strategy, faults of every radio kind.
NAMES = ["grid16-dist-n8-h1", "room6-indist-n2", "grid16-dist-n6-mixed", "random20-dist-n6-crash"]


def _args(case: Case, out: Path) -> list[str]:
    args = [
        "run",
        "--map",
        str(MAPS / f"{case.map}.json"),
        "--robots",
        str(case.robots),
        "--strategy",
        case.strategy,
        "--backtrack",
        str(case.backtrack),
        "--seed",
        str(case.seed),
        "--out",
        str(out),
        "--robots-per-process",
        str(max(1, (case.robots + 1) // 2)),  # two agent processes: replies cross processes
    ]
    args += ["--wait-timeout", "none" if case.wait_timeout is None else str(case.wait_timeout)]
    if case.faults is not None:
        plan = out.parent / f"{case.name}-faults.yaml"
        plan.write_text(yaml.safe_dump(case.faults))
        args += ["--fault-plan", str(plan)]
    return args


@pytest.mark.parametrize("name", NAMES)
def test_distributed_run_matches_golden(name: str, tmp_path: Path) -> None:
    case = next(c for c in CASES if c.name == name)
    out = tmp_path / "run"
    proc = subprocess.run([*CLI, *_args(case, out)], capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = stable(json.loads((out / "metrics.json").read_text()))
    want = expected(case)
    want.pop("strategy_failures")
    # Over real processes an agent resends a command whose reply is slow in wall time (under
    # load), and the oracle counts each copy it receives: "received" is pinned in process
    # (test_golden_metrics.py), where nothing is resent; here "actions" pins the commands.
    assert got["actions"] == want["actions"]
    for wire in (got["wire"], want["wire"]):
        wire.pop("received")
    assert got == want
