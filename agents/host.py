"""An agent process: hosts one or more robots on one Zenoh session (``circumnav agents``).

The process is one *host*, with an id ``k``: it publishes its robots' joins and commands on
``.../host/<k>/cmd``, receives the answers on ``.../host/<k>/obs`` and holds the liveliness token
``.../alive/host/<k>`` (:mod:`circumnav.protocol.keys`), so that access control can grant it its
own keys and nothing else. Each robot keeps its own reliable link and its own session with the
oracle, so to the oracle it is indistinguishable from a robot alone in its process; sharing the
session is what lets hundreds of robots fit on one machine.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import msgpack

from circumnav.agents.link import ReliableLink, Retransmitter
from circumnav.agents.mission import Mission
from circumnav.agents.robot import Robot
from circumnav.agents.runtime import run_robot
from circumnav.agents.steering import BodySpec
from circumnav.agents.strategies import StrategyConfig, get_strategy
from circumnav.protocol import codec, keys
from circumnav.protocol.envelope import Batcher, decode_envelope
from circumnav.protocol.errors import DecodeError
from circumnav.protocol.faults import STREAM_LINK_ROBOT, Fault, FaultyTransport, fault_rng
from circumnav.protocol.gc_tuning import freeze_long_lived
from circumnav.protocol.transport import Transport, TransportConfig, open_transport_waiting

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LinkFaults:
    """Faults this process injects on its robots' commands, seeded from the run's fault seed."""

    loss: float = 0.0
    duplicate: float = 0.0
    seed: int = 0


def faulty_commands(
    tr: Transport, run: str, host: int, stream_id: int, faults: LinkFaults
) -> FaultyTransport:
    """``tr`` with its outgoing envelopes of commands lost or duplicated on purpose.

    Each fault is reported to the oracle, on a key the wrapper leaves alone, for the record.
    """
    report_key = keys.host_faults(run, host)

    def is_command(key: str) -> bool:
        return keys.is_command_key(run, key)

    def report(fault: Fault) -> None:
        data = msgpack.unpackb(fault.to_payload(), raw=False)
        data["key"] = fault.key
        tr.put(report_key, msgpack.packb(data, use_bin_type=True))

    return FaultyTransport(
        tr,
        fault_rng(faults.seed, STREAM_LINK_ROBOT, stream_id),
        loss=faults.loss,
        duplicate=faults.duplicate,
        match=is_command,
        on_fault=report,
    )


@dataclass(frozen=True)
class HostResult:
    """What became of the hosted robots."""

    robots: int
    failures: int
    retransmissions: int
    bad_replies: int
    #: Robots the oracle would not let join, with its reason: ``{robot: (code, reason)}``.
    refused: dict[int, tuple[str, str]] = field(default_factory=dict)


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
    host: int,
    strategy: str,
    config: StrategyConfig,
    transport_cfg: TransportConfig | None = None,
    transport: Transport | None = None,
    oracle_timeout: float = 60.0,
    retransmit: float = 1.0,
    batch: bool = True,
    link_faults: LinkFaults | None = None,
    body: BodySpec | None = None,
    mission: Mission | None = None,
) -> HostResult:
    """Run the robots ``ids`` with ``strategy``, as host ``host``, until each has finished.

    With ``batch`` the robots' messages travel in envelopes, one per loop turn
    (:mod:`circumnav.protocol.envelope`); without it, one envelope per message.
    ``link_faults`` loses or duplicates commands on purpose, to exercise the retransmissions.
    ``body``: the robots are discs (their moves are steered below the Robot API).
    ``mission``: the target search the robots are on (none by default).
    """
    fn = get_strategy(strategy)
    keys.check_run_id(run)
    own = transport is None
    if transport is None:
        assert transport_cfg is not None
        transport = await open_transport_waiting(transport_cfg, oracle_timeout)
    tr = transport
    if link_faults is not None and (link_faults.loss or link_faults.duplicate):
        tr = faulty_commands(transport, run, host, min(ids), link_faults)
    subs = []
    tokens = []
    links: dict[int, ReliableLink] = {}
    batcher = Batcher(tr.put, immediate=not batch)
    inbox = _Inbox(links)
    try:
        await wait_for_oracle(tr, run, oracle_timeout)
        subs.append(tr.subscribe(keys.host_obs(run, host), inbox.on_envelope))
        tokens.append(tr.declare_token(keys.host_alive(run, host)))
        cmd_key = keys.host_cmd(run, host)
        for rid in ids:
            put = (lambda k: lambda p: batcher.add(k, p))(cmd_key)
            links[rid] = ReliableLink(rid, put, run=run, retransmit=retransmit)
        resender = asyncio.create_task(Retransmitter(links.values()).run())
        # If the oracle goes away (the run ended, stalled, or the oracle died) nobody will ever
        # answer: stop instead of retransmitting for ever.
        oracle_gone = asyncio.Event()
        subs.append(
            tr.watch_liveliness(
                keys.oracle_alive(run),
                lambda _k, alive: None if alive else oracle_gone.set(),
                history=False,
            )
        )
        robots = [Robot(rid, links[rid], body=body, mission=mission) for rid in ids]
        freeze_long_lived()
        try:
            results = await _run_team(robots, fn, config, oracle_gone)
        finally:
            resender.cancel()
        return HostResult(
            robots=len(ids),
            failures=sum(1 for ok in results if not ok),
            retransmissions=sum(ln.retransmissions for ln in links.values()),
            bad_replies=inbox.bad + sum(ln.bad_replies for ln in links.values()),
            refused={rid: ln.refused for rid, ln in links.items() if ln.refused is not None},
        )
    finally:
        batcher.flush()  # what the robots queued last, while the transport is still open
        for s in subs:
            s.undeclare()
        for t in tokens:
            t.undeclare()
        if own:
            await transport.close()


class _Inbox:
    """Hands each message in an envelope from the oracle to its robot's link. Never raises."""

    def __init__(self, links: dict[int, ReliableLink]):
        self._links = links
        self.bad = 0

    def on_envelope(self, _key: str, payload: bytes) -> None:
        try:
            items = decode_envelope(payload)
        except DecodeError as exc:
            self.bad += 1
            log.warning("agents: dropped a bad envelope: %s", exc)
            return
        links = self._links
        for item in items:
            try:
                msg: Any = codec.decode(item)
            except DecodeError as exc:
                self.bad += 1
                log.warning("agents: dropped a bad message: %s", exc)
                continue
            link = links.get(getattr(msg, "robot", -1))
            if link is not None:
                link.on_message(msg)


async def _run_team(
    robots: list[Robot], fn: Any, config: StrategyConfig, oracle_gone: asyncio.Event
) -> list[bool]:
    """Run every robot's strategy to the end, or until the oracle is gone; whether each ended
    well (a robot stopped because the oracle went away counts as well if it had finished)."""
    team = asyncio.ensure_future(asyncio.gather(*(run_robot(r, fn, config) for r in robots)))
    gone = asyncio.create_task(oracle_gone.wait())
    try:
        either: set[asyncio.Future[Any]] = {team, gone}
        await asyncio.wait(either, return_when=asyncio.FIRST_COMPLETED)
        if team.done():
            return list(team.result())
        log.warning("agents: the oracle is gone; stopping robots %s", [r.id for r in robots])
        team.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await team
        return [r.finished for r in robots]
    except asyncio.CancelledError:  # Ctrl-C: stop the robots quietly, then say so
        team.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await team
        raise
    finally:
        gone.cancel()
