"""The robot side of the reliable request/response: resends, and no chain reaction on copies."""

from __future__ import annotations

import asyncio
import time

import pytest

from circumnav.agents import link as link_module
from circumnav.agents.link import ReliableLink
from circumnav.agents.robot import NotJoined
from circumnav.protocol import codec
from circumnav.protocol import messages as m

RUN = "r1"
NONCE = 4242


def _reply(seq: int) -> bytes:
    return codec.encode(m.Reply(robot=0, seq=seq, time=float(seq), result=m.Done()))


def _welcome(sent: list[bytes], ln: ReliableLink, nonce: int = NONCE) -> None:
    """Answer the Join the link sent last."""
    join = codec.decode(sent[-1], m.Join)
    assert join.robot == 0 and join.run == RUN
    ln.on_reply(codec.encode(m.Welcome(0, join.ticket, nonce)))


async def _joined(sent: list[bytes], **kwargs: float) -> ReliableLink:
    ln = ReliableLink(0, sent.append, run=RUN, **kwargs)  # type: ignore[arg-type]
    task = asyncio.ensure_future(ln.join())
    await asyncio.sleep(0)
    _welcome(sent, ln)
    await task
    sent.clear()
    return ln


async def _second_request(sent: list[bytes]) -> tuple[ReliableLink, asyncio.Task[m.Reply]]:
    ln = await _joined(sent, retransmit=10.0)
    first = asyncio.ensure_future(ln.request(m.Observe()))
    await asyncio.sleep(0)
    ln.on_reply(_reply(0))
    assert (await first).seq == 0
    second = asyncio.ensure_future(ln.request(m.FollowBoundary()))
    await asyncio.sleep(0)
    return ln, second


def test_copies_of_the_previous_reply_resend_the_command_once_per_burst() -> None:
    async def main() -> None:
        sent: list[bytes] = []
        ln, second = await _second_request(sent)
        assert len(sent) == 2
        for _ in range(50):  # a duplicating link delivers the old reply again and again
            ln.on_reply(_reply(0))
        assert len(sent) == 2 and ln.retransmissions == 0  # within the gap: nothing resent
        ln.on_reply(_reply(1))
        assert (await second).seq == 1

    asyncio.run(main())


def test_the_oracles_re_sent_reply_still_resends_a_lost_command(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    async def main() -> None:
        sent: list[bytes] = []
        ln, second = await _second_request(sent)
        # The oracle re-sends the previous reply after a silence (at least 0.1 s): the current
        # command was lost, so it goes out again at once -- once per re-send.
        clock = [time.monotonic() + 0.2]
        monkeypatch.setattr(link_module.time, "monotonic", lambda: clock[0])
        ln.on_reply(_reply(0))
        ln.on_reply(_reply(0))
        assert len(sent) == 3 and sent[2] == sent[1] and ln.retransmissions == 1
        clock[0] += 0.3
        ln.on_reply(_reply(0))
        assert len(sent) == 4 and ln.retransmissions == 2
        ln.on_reply(_reply(1))
        assert (await second).seq == 1

    asyncio.run(main())


def test_timeout_retransmission_backs_off() -> None:
    async def main() -> None:
        sent: list[bytes] = []
        ln = await _joined(sent, retransmit=1.0, max_retransmit=4.0)
        task = asyncio.ensure_future(ln.request(m.Observe()))
        await asyncio.sleep(0)
        t = time.monotonic()
        ln.poll(t + 0.5)
        assert len(sent) == 1
        ln.poll(t + 1.1)
        ln.poll(t + 2.0)  # next one is due 2 s after the first retransmission
        ln.poll(t + 3.2)
        assert len(sent) == 3 and ln.retransmissions == 2
        ln.on_reply(_reply(0))
        await task

    asyncio.run(main())


def test_the_first_request_joins_and_commands_carry_run_and_nonce() -> None:
    async def main() -> None:
        sent: list[bytes] = []
        ln = ReliableLink(0, sent.append, run=RUN)
        task = asyncio.ensure_future(ln.request(m.Observe()))
        await asyncio.sleep(0)
        assert len(sent) == 1 and isinstance(codec.decode(sent[0]), m.Join)
        ln.on_reply(_reply(0))  # a reply before the session: not ours, dropped
        ticket = codec.decode(sent[0], m.Join).ticket
        ln.on_reply(codec.encode(m.Welcome(0, ticket + 1, 99)))  # another joiner's welcome
        await asyncio.sleep(0)
        assert ln.nonce is None and len(sent) == 1
        _welcome(sent, ln)
        await asyncio.sleep(0)
        cmd = codec.decode(sent[-1], m.Command)
        assert (cmd.robot, cmd.seq, cmd.run, cmd.nonce) == (0, 0, RUN, NONCE)
        ln.on_reply(_reply(0))
        assert (await task).seq == 0

    asyncio.run(main())


def test_a_lost_welcome_is_recovered_by_retransmitting_the_join() -> None:
    async def main() -> None:
        sent: list[bytes] = []
        ln = ReliableLink(0, sent.append, run=RUN, retransmit=1.0)
        task = asyncio.ensure_future(ln.join())
        await asyncio.sleep(0)
        ln.poll(time.monotonic() + 1.5)
        assert len(sent) == 2 and sent[0] == sent[1]  # the same Join, the same ticket
        _welcome(sent, ln)
        await task
        assert ln.nonce == NONCE

    asyncio.run(main())


def test_a_refused_join_ends_the_robot_for_good() -> None:
    async def main() -> None:
        sent: list[bytes] = []
        ln = ReliableLink(0, sent.append, run=RUN)
        task = asyncio.ensure_future(ln.request(m.Observe()))
        await asyncio.sleep(0)
        ticket = codec.decode(sent[0], m.Join).ticket
        ln.on_reply(codec.encode(m.JoinRefused(0, ticket, "not_yours", "robot 0 is host 1's")))
        with pytest.raises(NotJoined, match="not_yours"):
            await task
        with pytest.raises(NotJoined):  # no second try: the answer stands
            await asyncio.wait_for(ln.request(m.Observe()), 2.0)
        assert len(sent) == 1 and ln.refused == ("not_yours", "robot 0 is host 1's")

    asyncio.run(main())
