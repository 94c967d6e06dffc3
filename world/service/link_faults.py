"""Link faults in the oracle process: its replies lost or duplicated on purpose, and the fault
reports of the other processes (commands their transports dropped, agent processes killed)."""

from __future__ import annotations

from collections.abc import Callable

import msgpack

from circumnav.protocol import keys
from circumnav.protocol.faults import STREAM_LINK_ORACLE, FaultyTransport, fault_rng
from circumnav.protocol.transport import Transport
from circumnav.world.fault_log import FaultLog
from circumnav.world.faults import FaultPlan
from circumnav.world.service.plugin import RunContext


def faulty_replies(
    tr: Transport, plan: FaultPlan, run_seed: int, run_id: str, log: Callable[[], FaultLog | None]
) -> Transport:
    """``tr``, with the replies it carries lost or duplicated as ``plan`` says (if it says so).

    ``log`` gives the run's fault log once it exists (the transport is made before the session).
    """
    if not plan.link_active:
        return tr

    def on_fault(fault: object) -> None:
        fl = log()
        if fl is not None:
            fl.reply_fault(fault)  # type: ignore[arg-type]

    return FaultyTransport(
        tr,
        fault_rng(plan.seed_for(run_seed), STREAM_LINK_ORACLE),
        loss=plan.link_loss,
        duplicate=plan.link_duplicate,
        match=lambda k: keys.is_reply_key(run_id, k),
        on_fault=on_fault,
    )


class FaultReports:
    """Listens to the other processes' fault reports and accounts them in the fault log.

    Hosts report the commands their transports dropped or duplicated, each on its own key and
    only about its own command key; only the operator (the launcher) reports a killed process,
    whose robots are then taken out at once.
    """

    def __init__(self, ctx: RunContext, log: FaultLog):
        self._ctx = ctx
        self._log = log
        ctx.subscribe(keys.all_host_faults(ctx.run_id), self.on_report)
        ctx.subscribe(keys.operator_faults(ctx.run_id), self.on_report)

    def on_report(self, key: str, payload: bytes) -> None:
        """A command envelope a host's transport dropped or duplicated (``{"fault", "index",
        "payload", "key"}``), or an agent process killed (``{"fault": "kill", "process",
        "robots"}``). Never raises."""
        oracle = self._ctx.session.oracle
        run = self._ctx.run_id
        try:
            report = msgpack.unpackb(payload, raw=False)
            source = keys.fault_report_source(run, key)
            if report["fault"] == "kill":
                if source != "operator":
                    raise ValueError(f"a kill reported by {source}, not the operator")
                for rid in self._log.killed_process(key, payload, report):
                    oracle.robot_lost(rid)
            else:
                host = keys.host_of_faults_key(run, key)
                if host is None or str(report["key"]) != keys.host_cmd(run, host):
                    raise ValueError("a host reports faults on its own command key only")
                self._log.command_fault(payload, report)
        except Exception as exc:
            oracle.bad_payload(key, payload, f"bad fault report: {exc}")
        self._ctx.wake.set()

    def tick(self, now: float) -> None:
        """Nothing to do on a tick: reports arrive by themselves."""

    def close(self) -> None:
        """Nothing to release (the runtime undeclares the subscription)."""
