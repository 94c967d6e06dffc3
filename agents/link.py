"""Robot-side reliable request/response over a lossy publish/subscribe link.

Every command carries ``(robot, seq)``; the robot retransmits it when no reply comes within a
timeout (with exponential back-off) and ignores replies to any other seq. The oracle applies each
seq exactly once and answers a duplicate with its cached reply, so retransmitting is always safe.

Only wall-clock time is used here: in virtual-clock mode a reply may legitimately take a long
wall time (the barrier waits for slower robots), which merely costs a few harmless duplicates.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable

from circumnav.protocol import codec
from circumnav.protocol import messages as m
from circumnav.protocol.errors import DecodeError

log = logging.getLogger(__name__)


class ReliableLink:
    """One robot's :class:`~circumnav.agents.robot.Link`, over any ``put`` function.

    ``put(payload)`` publishes on the robot's command key; the owner feeds every payload that
    arrives on the robot's reply key to :meth:`on_reply`.
    """

    def __init__(
        self,
        robot_id: int,
        put: Callable[[bytes], None],
        *,
        retransmit: float = 0.25,
        max_retransmit: float = 2.0,
    ):
        self.robot_id = robot_id
        self._put = put
        self._seq = -1
        self._waiting: asyncio.Future[m.Reply] | None = None
        self.retransmit = retransmit
        self.max_retransmit = max_retransmit
        self.retransmissions = 0
        self.bad_replies = 0

    def on_reply(self, payload: bytes) -> None:
        """A payload arrived on this robot's reply key. Never raises."""
        try:
            reply = codec.decode(payload, m.Reply)
        except DecodeError as exc:
            self.bad_replies += 1
            log.warning("robot %d: bad reply: %s", self.robot_id, exc)
            return
        if reply.robot != self.robot_id:
            self.bad_replies += 1
            return
        fut = self._waiting
        if reply.seq == self._seq and fut is not None and not fut.done():
            fut.set_result(reply)
        # else: a duplicate of an old reply (we retransmitted): drop it.

    async def request(self, action: m.Action) -> m.Reply:
        """Send ``action`` and return the reply, retransmitting until it comes."""
        self._seq += 1
        payload = codec.encode(m.Command(self.robot_id, self._seq, action))
        loop = asyncio.get_running_loop()
        fut: asyncio.Future[m.Reply] = loop.create_future()
        self._waiting = fut
        delay = self.retransmit
        self._put(payload)
        while True:
            try:
                return await asyncio.wait_for(asyncio.shield(fut), delay)
            except TimeoutError:
                self.retransmissions += 1
                self._put(payload)
                delay = min(delay * 2, self.max_retransmit)
