"""Waiting at a rendezvous for the messages of team mates, with an upper bound on the wait.

Point robots hear each other only on the same vertex at the same instant (Sec 2), so a robot that
expects a report waits where it is. ``timeout`` is :attr:`StrategyConfig.wait_timeout`: ``None``
waits as long as it takes (safe when the robot waited for is known to be alive and on its way, as
a scout or a gathering team mate always is); a number bounds the wait, after which the caller
carries on without the missing robot.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import Any

from circumnav.agents.robot import Robot
from circumnav.agents.strategies import share

log = logging.getLogger(__name__)

# How long every robot stands still at the start before looking who is there (virtual seconds).
MUSTER_DELAY = 1e-6

Accept = Callable[[int, share.Message], bool]
# (sender, raw data) -> whether the message is worth decoding; see listen().
Want = Callable[[int, Any], bool]


def sent_by(robot_id: int) -> Want:
    """The :data:`Want` filter for messages from ``robot_id`` only."""
    return lambda sender, _data: sender == robot_id


async def listen(
    robot: Robot, timeout: float | None, want: Want | None = None
) -> list[tuple[int, share.Message]] | None:
    """The next batch of valid messages, or ``None`` when ``timeout`` passed with nothing heard.

    Anything that does not decode as one of our messages is dropped here, with a log line.

    ``want(sender, data)``, if given, says from the raw data whether the caller could use a
    message at all (it must be true for every message the caller would act on). A message it
    rejects is not decoded -- the caller would drop it anyway, and decoding a shared stack is
    what a listener spends its time on in a large run. Such a message still ends the wait when
    nothing else valid was heard and ``timeout`` is set (it is then decoded and returned for the
    caller to ignore), exactly as without ``want``: a wait never depends on the filter.
    """
    start = robot.time
    while True:
        remaining = None if timeout is None else max(0.0, start + timeout - robot.time)
        batch = await robot.wait(remaining)
        if not batch:
            if timeout is None:
                continue
            return None
        out: list[tuple[int, share.Message]] = []
        skipped: list[tuple[int, Any]] = []
        for sender, data in batch:
            if want is not None and not want(sender, data):
                skipped.append((sender, data))
                continue
            msg = share.decode(data)
            if msg is None:
                log.info("robot %d: ignored a message from %s it cannot parse", robot.id, sender)
                continue
            out.append((sender, msg))
        if not out and timeout is not None:
            # Without the filter the first valid one would have ended this wait: keep that.
            for sender, data in skipped:
                msg = share.decode(data)
                if msg is not None:
                    out.append((sender, msg))
                    break
        if out:
            return out
        if timeout is not None and robot.time >= start + timeout:
            return None


async def hear(
    robot: Robot, accept: Accept, timeout: float | None, want: Want | None = None
) -> share.Message | None:
    """Wait for the first message that ``accept`` takes; ``None`` after ``timeout`` without one.

    Messages not accepted (stray, late, from other teams) are dropped: the timeout counts from
    the call, so a stream of them cannot keep the robot waiting longer than ``timeout``.
    ``want`` is :func:`listen`'s cheap filter on the raw data (true for anything ``accept`` may
    take).
    """
    start = robot.time
    while True:
        remaining = None if timeout is None else max(0.0, start + timeout - robot.time)
        if remaining is not None and remaining <= 0.0:
            return None
        batch = await listen(robot, remaining, want)
        if batch is None:
            return None
        for sender, msg in batch:
            if accept(sender, msg):
                return msg


async def muster(robot: Robot) -> list[int]:
    """The team at the start vertex: this robot and every robot standing there (Sec 3.1, 4.1).

    All robots start on the start vertex at time 0, but within one instant the order in which
    their first actions are served is the oracle's business: a scout might already be on its way
    when a slower robot looks round. So every robot stands still until ``2 * MUSTER_DELAY`` and
    counts who is present at ``MUSTER_DELAY``, an instant at which nobody can have left.
    """
    await robot.observe()
    await _pause(robot, MUSTER_DELAY)
    obs = await robot.observe()
    await _pause(robot, 2 * MUSTER_DELAY)
    return sorted({robot.id, *obs.robots})


async def _pause(robot: Robot, until: float) -> None:
    # Stand still until virtual time ``until``; nobody talks at the start, anything heard is noise.
    while robot.time < until:
        batch = await robot.wait(until - robot.time)
        if batch:
            log.info("robot %d: ignored %d message(s) at the start", robot.id, len(batch))


async def tell(robot: Robot, data: Any, to: Sequence[int], *, patience: int = 3) -> None:
    """Say ``data`` to the team mates ``to`` once they stand on this vertex.

    Team mates that moved in lockstep with this robot arrive at the same instant, but the oracle
    may serve this robot's actions of that instant before their arrival: a scout that gives up
    at once (Sec 4.3, a generic marker at the arrival vertex) would talk to an empty vertex. So
    if some of them are not here yet, it waits a moment (at most ``patience`` times) first.
    """
    for _ in range(patience):
        obs = await robot.observe()
        if set(to) <= set(obs.robots):
            break
        await _pause(robot, robot.time + MUSTER_DELAY)
    else:
        if robot.body is not None:
            await _muster(robot, to)
    await robot.send(data, to=list(to))


#: Discs: how long a speaker waits for team mates still on their way (virtual s), looking
#: every ``MUSTER_POLL`` s.
MUSTER_SECONDS = 120.0
MUSTER_POLL = 1.0


async def _muster(robot: Robot, to: Sequence[int]) -> None:
    """A disc robot's team mates do not arrive in lockstep: they leave a station in turn and
    give way on the road, so a scout back from its circuit may be the first there. It waits
    for them (bounded), as a real team would; told at once, a mate that came a minute later
    waited for a report already given and went on as if its scout had crashed."""
    until = robot.time + MUSTER_SECONDS
    while robot.time < until:
        await _pause(robot, min(until, robot.time + MUSTER_POLL))
        obs = await robot.observe()
        if set(to) <= set(obs.robots):
            return


# Fault tolerance (only with a wait_timeout; docs/algorithms.md, "Faults"): how often a message
# is said again to team mates that have not acknowledged it, and how long each time the speaker
# waits for the acknowledgements. Team mates stand on the same vertex, so in a run without loss
# every acknowledgement arrives at the same instant and no virtual time passes.
RETRIES = 8
ACK_PAUSE = 1e-3


async def tell_acked(
    robot: Robot,
    data: Any,
    to: Sequence[int],
    acked: Accept,
    *,
    retries: int = RETRIES,
    pause: float = ACK_PAUSE,
) -> None:
    """:func:`tell`, then say ``data`` again to those of ``to`` still here who did not ack it.

    ``acked(sender, msg)`` recognises an acknowledgement. A team mate who is no longer on the
    vertex heard the message (it only leaves after hearing it, or after giving up on this robot):
    it is not asked again. Bounded by ``retries``; without loss it costs one wait per batch of
    acknowledgements, all at the same instant.
    """
    await tell(robot, data, to)
    pending = set(to)

    def waiting_for(sender: int, _data: Any) -> bool:
        return sender in pending

    for attempt in range(retries + 1):
        deadline = robot.time + pause
        while pending and robot.time < deadline:
            batch = await listen(robot, deadline - robot.time, waiting_for)
            if batch is None:
                break
            for sender, msg in batch:
                if sender in pending and acked(sender, msg):
                    pending.discard(sender)
        if not pending:
            return
        obs = await robot.observe()
        pending &= set(obs.robots)
        if not pending or attempt == retries:
            return
        log.info("robot %d: saying it again to %s", robot.id, sorted(pending))
        await robot.send(data, to=sorted(pending))


async def ack(robot: Robot, to: int, kind: int, round_: int, travels: int) -> None:
    """Acknowledge a message of tag ``kind`` and this token to its sender."""
    await robot.send(share.encode(share.Ack(kind, round_, travels)), to=[to])
