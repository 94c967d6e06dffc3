"""What the faults of a run did, for the recording and the ``faults`` section of the metrics.

Faults are injected in several places -- the radio decorator and the crash schedule in the
world, the transports on both sides of the link, the launcher killing an agent process -- and
all of them are accounted here, so that the oracle and the world's rules have no fault branches.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import msgpack

from circumnav.protocol import keys
from circumnav.protocol.faults import Fault
from circumnav.world.core import WorldCore
from circumnav.world.faults import CrashSchedule, FaultPlan, RadioFaults

#: ``record(kind, key, payload, vtime)``: the oracle's recording.
Record = Callable[[str, str, bytes, float], None]


class FaultLog:
    """Counts and records every fault of a run made under ``plan``."""

    def __init__(
        self,
        plan: FaultPlan,
        core: WorldCore,
        *,
        run_id: str,
        now: Callable[[], float],
        radio: RadioFaults | None = None,
        crashes: CrashSchedule | None = None,
    ):
        self.plan = plan
        self._core = core
        self._run = run_id
        self._now = now
        self.radio = radio
        self.crashes = crashes
        self.record: Record = lambda _kind, _key, _payload, _vtime: None
        #: Link faults injected on replies (the oracle's transport) and on commands (reported by
        #: the agents), and agent processes killed on purpose (reported by the launcher).
        self.link = {
            "replies": {"drop": 0, "duplicate": 0},
            "commands": {"drop": 0, "duplicate": 0},
        }
        self.killed: list[dict[str, Any]] = []
        core.on_fault = self.world_fault

    def _vtime(self, key: str) -> float:
        rid = keys.robot_of_key(key)
        robot = self._core.robots.get(rid) if rid is not None else None
        return robot.local_time if robot is not None else self._now()

    def world_fault(self, robot: int, record: dict[str, Any], vtime: float) -> None:
        """A fault the world injected (radio, crash): record it."""
        payload = msgpack.packb(record, use_bin_type=True)
        self.record("fault", keys.robot_faults(self._run, robot), payload, vtime)

    def reply_fault(self, fault: Fault) -> None:
        """The oracle's own transport dropped or duplicated one of its replies on purpose."""
        self.link["replies"][fault.kind] += 1
        self.record("fault", fault.key, fault.to_payload(), self._vtime(fault.key))

    def killed_process(self, key: str, payload: bytes, report: dict[str, Any]) -> list[int]:
        """The launcher killed an agent process: record it once; return its robots (to be taken
        out), or ``[]`` for a repeat of a report already acted on."""
        process = int(report["process"])
        robots = [int(r) for r in report["robots"]]
        if any(k["process"] == process for k in self.killed):
            return []
        self.killed.append({"process": process, "robots": robots})
        self.record("fault", key, payload, self._now())
        return robots

    def command_fault(self, payload: bytes, report: dict[str, Any]) -> None:
        """An agent process's transport dropped or duplicated a command (or an envelope)."""
        kind = report["fault"]
        where = str(report["key"])
        if kind not in ("drop", "duplicate"):
            raise ValueError(f"unknown fault {kind!r}")
        if not keys.in_run(self._run, where):
            raise ValueError(f"fault on {where!r}, outside this run")
        self.link["commands"][kind] += 1
        self.record("fault", where, payload, self._vtime(where))

    def as_dict(self) -> dict[str, Any]:
        """The ``faults`` section of ``metrics.json``."""
        out: dict[str, Any] = {
            "plan": self.plan.as_dict(),
            "link": {k: dict(v) for k, v in self.link.items()},
            "killed_processes": list(self.killed),
            "crashed": [
                {"robot": r, "at": t} for r, t in (self.crashes.done if self.crashes else [])
            ],
        }
        if self.radio is not None:
            out["radio"] = self.radio.as_dict()
        return out
