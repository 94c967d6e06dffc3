"""``circumnav run`` starts the oracle before it imports what only the oracle and the agents use.

Everything the launcher imports before its first process starts is on the critical path of a
run's wall time (a 576-robot run takes about 5 s, its launcher about 0.5 s of that). A fresh
interpreter runs the real command line up to the first process start, then reports what it had
imported.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

PROBE = """
import asyncio, json, os, sys
async def first_start(*args, **kwargs):
    print(json.dumps(sorted(m for m in sys.modules if m.startswith("circumnav"))), flush=True)
    os._exit(0)
asyncio.create_subprocess_exec = first_start
from circumnav.deploy import cli
cli.main(["run", "--map", "grid:4", "--robots", "3", "--strategy", "distinguishable",
          "--out", sys.argv[1], "--quiet"])
"""

#: Modules of the oracle and the agents (the robot's machinery pulls in the velocity obstacles),
#: and sub-commands other than ``run``.
NOT_BEFORE_START = (
    "circumnav.agents.robot",
    "circumnav.agents.avoidance",
    "circumnav.agents.strategies.distinguishable",
    "circumnav.deploy.sim",
    "circumnav.world.session",
    "circumnav.world.oracle",
    "circumnav.world.core",
    "circumnav.deploy.sweep_cli",
    "circumnav.deploy.replay_cli",
    "circumnav.deploy.log_cli",
    "circumnav.protocol.recording",
)


def test_the_launcher_starts_the_oracle_before_importing_its_machinery(tmp_path: Path) -> None:
    res = subprocess.run(
        [sys.executable, "-c", PROBE, str(tmp_path / "run")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    imported = set(json.loads(res.stdout.strip().splitlines()[-1]))
    # The probe got as far as starting a process: the run's own modules are there.
    assert {"circumnav.deploy.launch", "circumnav.deploy.run_main"} <= imported
    assert (tmp_path / "run" / "map.json").exists()
    assert sorted(imported.intersection(NOT_BEFORE_START)) == []
