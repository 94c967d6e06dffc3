"""The deployment plan: which host (agent process) owns which robots, in which run, where.

``plan.yaml``, written by ``circumnav deploy keys`` (and by ``circumnav run --secure`` into
``RUN/deploy/``)::

    run_id: exp1
    endpoint: tcp/10.0.0.1:7447
    tls: false
    hosts:
      0: {robots: [0, 1, 2, 3, 4]}
      1: {robots: [5, 6, 7, 8, 9]}

The oracle reads it (``circumnav oracle --plan``) to know, before anyone joins, which host may
act for which robot (:class:`circumnav.world.hosts.HostTable`); a host's robots are those it
owns here and no others.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from circumnav.protocol import keys
from circumnav.protocol.errors import ScenarioError, UserError
from circumnav.protocol.zenoh_config import check_endpoint

FILE_NAME = "plan.yaml"


@dataclass(frozen=True)
class DeploymentPlan:
    """One run's hosts and their robots."""

    run_id: str
    endpoint: str
    #: Host id -> the robot ids it owns (sorted).
    hosts: dict[int, tuple[int, ...]]
    tls: bool = False

    @property
    def robots(self) -> int:
        """How many robots the run has (ids ``0..robots-1``)."""
        return sum(len(r) for r in self.hosts.values())

    def owners(self) -> dict[int, list[int]]:
        """``{host: robot ids}``, as :class:`~circumnav.world.hosts.HostTable` takes it."""
        return {k: list(v) for k, v in self.hosts.items()}

    def as_dict(self) -> dict[str, Any]:
        """The YAML form."""
        return {
            "run_id": self.run_id,
            "endpoint": self.endpoint,
            "tls": self.tls,
            "hosts": {k: {"robots": list(v)} for k, v in sorted(self.hosts.items())},
        }

    def write(self, folder: Path) -> Path:
        """Write ``folder/plan.yaml``; return its path."""
        path = folder / FILE_NAME
        path.write_text(yaml.safe_dump(self.as_dict(), sort_keys=False, default_flow_style=None))
        return path


def split_plan(
    run_id: str, endpoint: str, ranges: list[tuple[int, int]], tls: bool = False
) -> DeploymentPlan:
    """A plan giving host ``k`` the inclusive robot-id range ``ranges[k]``."""
    hosts = {k: tuple(range(a, b + 1)) for k, (a, b) in enumerate(ranges)}
    return check_plan(DeploymentPlan(run_id, endpoint, hosts, tls), "plan")


def check_plan(plan: DeploymentPlan, where: str) -> DeploymentPlan:
    """``plan`` if it is consistent: a valid run id and endpoint, at least one host, and every
    robot id ``0..n-1`` owned by exactly one host; else a :class:`ScenarioError`."""
    try:
        keys.check_run_id(plan.run_id)
        check_endpoint(plan.endpoint)
    except UserError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    if not plan.hosts:
        raise ScenarioError(f"{where}: no hosts")
    seen: dict[int, int] = {}
    for host, robots in plan.hosts.items():
        if not robots:
            raise ScenarioError(f"{where}: host {host} owns no robots")
        for rid in robots:
            if rid in seen:
                raise ScenarioError(f"{where}: robot {rid} is in hosts {seen[rid]} and {host}")
            seen[rid] = host
    if sorted(seen) != list(range(len(seen))):
        missing = sorted(set(range(max(seen) + 1)) - set(seen))
        raise ScenarioError(
            f"{where}: robot ids must be 0..{len(seen) - 1}; {missing[0]} is missing"
        )
    return plan


def _host_id(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, str)) or not str(value).isdigit():
        raise ScenarioError(f"{where}: host id {value!r} must be a non-negative integer")
    return int(value)


def read_plan(path: Path) -> DeploymentPlan:
    """Read a ``plan.yaml``; every problem is a :class:`ScenarioError` naming the file."""
    where = str(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{where}: no such file") from None
    except OSError as exc:
        raise ScenarioError(f"{where}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(f"{where}: cannot read: not valid YAML{at}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: not a deployment plan")
    unknown = sorted(set(data) - {"run_id", "endpoint", "tls", "hosts"})
    if unknown:
        raise ScenarioError(f"{where}: unknown setting {unknown[0]!r}")
    missing = sorted({"run_id", "endpoint", "hosts"} - set(data))
    if missing:
        raise ScenarioError(f"{where}: missing {missing[0]!r}")
    hosts_in = data["hosts"]
    if not isinstance(hosts_in, dict):
        raise ScenarioError(f"{where}: hosts must be a mapping of host id to {{robots: [ids]}}")
    hosts: dict[int, tuple[int, ...]] = {}
    for k, entry in hosts_in.items():
        host = _host_id(k, where)
        robots = entry.get("robots") if isinstance(entry, dict) else None
        if not isinstance(robots, list) or not all(
            isinstance(r, int) and not isinstance(r, bool) and r >= 0 for r in robots
        ):
            raise ScenarioError(f"{where}: host {host}: robots must be a list of robot ids")
        hosts[host] = tuple(sorted(robots))
    tls = data.get("tls", False)
    if not isinstance(tls, bool):
        raise ScenarioError(f"{where}: tls must be true or false")
    plan = DeploymentPlan(str(data["run_id"]), str(data["endpoint"]), hosts, tls)
    return check_plan(plan, where)
