"""An agent process: hosts one or more robots on one Zenoh session (``circumnav agents``).

Each robot keeps its own keys, its own liveliness token and its own reliable link, so to the
oracle it is indistinguishable from a robot alone in its process; sharing the session is what lets
hundreds of robots fit on one machine.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Sequence
from dataclasses import dataclass

from circumnav.agents.link import ReliableLink, Retransmitter
from circumnav.agents.robot import Robot
from circumnav.agents.runtime import run_robot
from circumnav.agents.strategies import StrategyConfig, get_strategy
from circumnav.protocol import keys
from circumnav.protocol.transport import Transport, TransportConfig, open_transport

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class HostResult:
    """What became of the hosted robots."""

    robots: int
    failures: int
    retransmissions: int
    bad_replies: int


async def wait_for_oracle(transport: Transport, run: str, timeout: float) -> None:
    """Block until the oracle's liveliness token is visible (or raise TimeoutError)."""
    seen = asyncio.Event()

    def on_alive(key: str, alive: bool) -> None:
        if alive:
            seen.set()

    sub = transport.watch_liveliness(keys.oracle_alive(run), on_alive, history=True)
    try:
        await asyncio.wait_for(seen.wait(), timeout)
    finally:
        sub.undeclare()


async def host_robots(
    ids: Sequence[int],
    *,
    run: str,
    strategy: str,
    config: StrategyConfig,
    transport_cfg: TransportConfig | None = None,
    transport: Transport | None = None,
    oracle_timeout: float = 60.0,
    retransmit: float = 1.0,
) -> HostResult:
    """Run the robots ``ids`` with ``strategy`` until each has finished."""
    fn = get_strategy(strategy)
    keys.check_run_id(run)
    own = transport is None
    if transport is None:
        assert transport_cfg is not None
        transport = open_transport(transport_cfg, asyncio.get_running_loop())
    tr = transport
    subs = []
    tokens = []
    links: dict[int, ReliableLink] = {}
    try:
        await wait_for_oracle(tr, run, oracle_timeout)
        for rid in ids:
            cmd_key = keys.robot_cmd(run, rid)
            link = ReliableLink(
                rid, (lambda k: lambda p: tr.put(k, p))(cmd_key), retransmit=retransmit
            )
            links[rid] = link
            subs.append(
                tr.subscribe(
                    keys.robot_obs(run, rid), (lambda ln: lambda _k, p: ln.on_reply(p))(link)
                )
            )
            tokens.append(tr.declare_token(keys.robot_alive(run, rid)))
        resender = asyncio.create_task(Retransmitter(links.values()).run())
        try:
            results = await asyncio.gather(
                *(run_robot(Robot(rid, links[rid]), fn, config) for rid in ids)
            )
        finally:
            resender.cancel()
        return HostResult(
            robots=len(ids),
            failures=sum(1 for ok in results if not ok),
            retransmissions=sum(ln.retransmissions for ln in links.values()),
            bad_replies=sum(ln.bad_replies for ln in links.values()),
        )
    finally:
        for s in subs:
            s.undeclare()
        for t in tokens:
            t.undeclare()
        if own:
            await tr.close()
