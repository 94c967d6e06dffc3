"""Robot-side reliable request/response over a lossy publish/subscribe link.

Every command carries ``(robot, seq)``; the robot retransmits it when no reply comes within a
timeout (with exponential back-off) and ignores replies to any other seq. The oracle applies each
seq exactly once and answers a duplicate with its cached reply, so retransmitting is always safe.

Before its first command the link joins the run (:class:`~circumnav.protocol.messages.Join`,
retransmitted the same way) and every command then carries the run id and the session nonce the
oracle handed out. A refused join ends the robot (:class:`~circumnav.agents.robot.NotJoined`).

Only wall-clock time is used here: in virtual-clock mode a reply may legitimately take a long
wall time (the barrier waits for slower robots), which merely costs a few harmless duplicates.
"""

from __future__ import annotations

import asyncio
import logging
import math
import secrets
import time
from collections.abc import Callable, Iterable
from typing import Any

from circumnav.agents.robot import NotJoined
from circumnav.protocol import codec
from circumnav.protocol import messages as m
from circumnav.protocol.errors import DecodeError

log = logging.getLogger(__name__)


#: Wall seconds within which copies of the previous reply trigger at most one resend.
NUDGE_GAP = 0.05


class ReliableLink:
    """One robot's :class:`~circumnav.agents.robot.Link`, over any ``put`` function.

    ``put(payload)`` publishes on the robot's command key; the owner feeds every payload that
    arrives on the robot's reply key to :meth:`on_reply`. Retransmission is driven from outside
    by a :class:`Retransmitter` shared by every link of a process (one timer for hundreds of
    robots, instead of one per request); without one, the link simply waits.
    """

    def __init__(
        self,
        robot_id: int,
        put: Callable[[bytes], None],
        *,
        run: str,
        retransmit: float = 1.0,
        max_retransmit: float = 4.0,
    ):
        self.robot_id = robot_id
        self.run = run
        self._put = put
        self._seq = -1
        self._ticket = secrets.randbits(63) or 1
        #: The session nonce from the oracle's Welcome (``None``: not joined yet).
        self.nonce: int | None = None
        #: ``(code, reason)`` if the oracle refused to let this robot join.
        self.refused: tuple[str, str] | None = None
        self._waiting: asyncio.Future[Any] | None = None
        self._payload = b""
        self._due = math.inf
        self._delay = retransmit
        self.retransmit = retransmit
        self.max_retransmit = max_retransmit
        self.retransmissions = 0
        self.bad_replies = 0
        self._sent_at = -math.inf  # wall time the current command was last sent

    def on_reply(self, payload: bytes) -> None:
        """A payload arrived for this robot. Never raises."""
        try:
            msg: Any = codec.decode(payload)
        except DecodeError as exc:
            self.bad_replies += 1
            log.warning("robot %d: bad reply: %s", self.robot_id, exc)
            return
        self.on_message(msg)

    def on_message(self, msg: Any) -> None:
        """A decoded message arrived for this robot (a Reply, a Welcome, a JoinRefused)."""
        kind = type(msg)
        if kind is m.Reply:
            self._on_reply(msg)
        elif kind is m.Welcome or kind is m.JoinRefused:
            self._on_join_answer(msg)
        else:
            self.bad_replies += 1

    def _on_join_answer(self, msg: m.Welcome | m.JoinRefused) -> None:
        if msg.robot != self.robot_id or msg.ticket != self._ticket:
            return  # another joiner's answer (two processes claiming one robot)
        fut = self._waiting
        if self.nonce is None and fut is not None and not fut.done():
            self._due = math.inf
            fut.set_result(msg)

    def _on_reply(self, reply: m.Reply) -> None:
        if reply.robot != self.robot_id:
            self.bad_replies += 1
            return
        fut = self._waiting
        if self.nonce is None:
            return  # not joined yet: no command of ours can have been answered
        if reply.seq == self._seq and fut is not None and not fut.done():
            self._due = math.inf
            fut.set_result(reply)
        elif reply.seq == self._seq - 1 and fut is not None and not fut.done():
            # The oracle re-sent our previous reply: it is still waiting for our current
            # command, which must have been lost. Resend it now rather than at the next timeout.
            # But only once per burst: a link that duplicates messages also delivers copies
            # of the previous reply, and answering each copy with a command that the link copies
            # again, which the oracle answers with copies of its cached reply, is a chain
            # reaction (measured: 20 million duplicates for 431 actions at 50% duplication).
            # The oracle's own re-sends are at least 0.1 s apart, so they still get through.
            now = time.monotonic()
            if now - self._sent_at >= NUDGE_GAP:
                self.retransmissions += 1
                self._sent_at = now
                self._put(self._payload)
        # else: a duplicate of an old reply (we retransmitted): drop it.

    def _send(self, payload: bytes) -> asyncio.Future[Any]:
        self._payload = payload
        fut: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._waiting = fut
        self._delay = self.retransmit
        self._sent_at = time.monotonic()
        self._due = self._sent_at + self._delay
        self._put(payload)
        return fut

    async def join(self) -> None:
        """Join the run (once): raise :class:`NotJoined` if the oracle refuses."""
        if self.refused is not None:
            raise NotJoined(*self.refused)
        if self.nonce is not None:
            return
        answer = await self._send(codec.encode(m.Join(self.robot_id, self.run, self._ticket)))
        if isinstance(answer, m.JoinRefused):
            self.refused = (answer.code, answer.reason)
            raise NotJoined(answer.code, answer.reason)
        self.nonce = answer.nonce

    async def request(self, action: m.Action) -> m.Reply:
        """Send ``action`` and return the reply (the retransmitter resends it as needed)."""
        if self.nonce is None:
            await self.join()
        assert self.nonce is not None
        self._seq += 1
        cmd = m.Command(self.robot_id, self._seq, action, self.run, self.nonce)
        return await self._send(codec.encode(cmd))  # type: ignore[no-any-return]

    def poll(self, now: float) -> None:
        """Retransmit the pending command if its reply is overdue (exponential back-off).

        In virtual-clock mode a reply can take long for good reasons (the barrier waits for the
        rest of the team), so the delay doubles up to ``max_retransmit``: a pending duplicate
        costs the oracle almost nothing, and a lost reply is also re-sent by the oracle itself.
        """
        if now >= self._due:
            self.retransmissions += 1
            self._sent_at = now
            self._put(self._payload)
            self._delay = min(self._delay * 2, self.max_retransmit)
            self._due = now + self._delay


class Retransmitter:
    """Polls a set of links and retransmits overdue commands; one per process."""

    def __init__(self, links: Iterable[ReliableLink], period: float = 0.05):
        self._links = list(links)
        self._period = period

    async def run(self) -> None:
        """Poll forever (cancel the task to stop)."""
        while True:
            await asyncio.sleep(self._period)
            now = time.monotonic()
            for link in self._links:
                link.poll(now)
