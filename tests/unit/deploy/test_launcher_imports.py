"""``circumnav run`` starts the oracle before it imports what only the oracle and the agents use,
and an agent process imports none of the world.

Everything the launcher imports before its first process starts is on the critical path of a
run's wall time (a 576-robot run takes about 5 s, its launcher about 0.5 s of that), and on 2
cores so is every agent process's start-up. A fresh interpreter runs the real command line up
to the first process start (or, for ``agents``, up to hosting the robots), then reports what
it had imported.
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


AGENTS_PROBE = """
import json, os, sys
from circumnav.agents import host
def host_robots(*args, **kwargs):  # where the process starts its robots' sessions
    mods = sorted(m for m in sys.modules if m.startswith(("circumnav", "shapely", "typer")))
    print(json.dumps(mods))
    sys.stdout.flush()
    os._exit(0)
host.host_robots = host_robots
from circumnav.deploy import cli
cli.main(["agents", "--config", sys.argv[1], "--process", "0"])
"""

#: The oracle's machinery and the in-process harness: an agent process only hosts robots.
NOT_IN_AGENTS = (
    "circumnav.deploy.sim",
    "circumnav.world.session",
    "circumnav.world.oracle",
    "circumnav.world.core",
    "circumnav.world.geometry.environment",
    "shapely",
    "typer._adapters",  # typer's parse (pydantic): the launcher's lines skip it (deploy/cli.py)
)


def _imported(probe: str, arg: Path) -> set[str]:
    res = subprocess.run(
        [sys.executable, "-c", probe, str(arg)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    return set(json.loads(res.stdout.strip().splitlines()[-1]))


def test_an_agent_process_imports_none_of_the_world(tmp_path: Path) -> None:
    _imported(PROBE, tmp_path / "run")  # writes run.yaml, as the launcher does
    imported = _imported(AGENTS_PROBE, tmp_path / "run" / "run.yaml")
    assert {"circumnav.agents.robot", "circumnav.agents.host"} <= imported
    assert sorted(imported.intersection(NOT_IN_AGENTS)) == []


def test_the_launcher_starts_the_oracle_before_importing_its_machinery(tmp_path: Path) -> None:
    imported = _imported(PROBE, tmp_path / "run")
    # The probe got as far as starting a process: the run's own modules are there.
    assert {"circumnav.deploy.launch", "circumnav.deploy.run_main"} <= imported
    assert (tmp_path / "run" / "map.json").exists()
    assert sorted(imported.intersection(NOT_BEFORE_START)) == []
