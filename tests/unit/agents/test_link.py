"""The robot side of the reliable request/response: resends, and no chain reaction on copies."""

from __future__ import annotations

import asyncio
import time

import pytest

from circumnav.agents import link as link_module
from circumnav.agents.link import ReliableLink
from circumnav.protocol import codec
from circumnav.protocol import messages as m


def _reply(seq: int) -> bytes:
    return codec.encode(m.Reply(robot=0, seq=seq, time=float(seq), result=m.Done()))


async def _second_request(sent: list[bytes]) -> tuple[ReliableLink, asyncio.Task[m.Reply]]:
    ln = ReliableLink(0, sent.append, retransmit=10.0)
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
        ln = ReliableLink(0, sent.append, retransmit=1.0, max_retransmit=4.0)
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
