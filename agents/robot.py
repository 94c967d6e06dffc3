"""The robot a strategy drives: act, await the observation, send and receive messages.

A strategy sees only this class: observations and messages. It never sees the world, whose truth
lives in the oracle (the card: ``agents/`` never imports ``world/``). Every method is one request
to the oracle, carried by a :class:`Link` -- over Zenoh in a real run, in memory in unit tests.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any, Protocol

import msgpack

from circumnav.protocol import messages as m

log = logging.getLogger(__name__)


class Link(Protocol):
    """Carries one robot's commands to the oracle and brings back the replies."""

    async def request(self, action: m.Action) -> m.Reply:
        """Send ``action`` and return the oracle's reply to it (retransmitting as needed)."""
        ...


class ActionRefused(Exception):
    """The oracle refused an action as illegal (the world is unchanged)."""

    def __init__(self, code: str, reason: str):
        self.code = code
        self.reason = reason
        super().__init__(f"{code}: {reason}")


class NotJoined(ActionRefused):
    """The oracle refused to let this robot join the run (``code``: ``no_robot``,
    ``not_yours`` or ``in_session``); it never acted."""


class Robot:
    """One robot as its strategy sees it.

    ``observation`` is the latest sensing at the current vertex and ``time`` the virtual time of the
    latest reply. ``actions`` counts requests, for the robot's own bookkeeping.
    """

    def __init__(self, robot_id: int, link: Link):
        self.id = robot_id
        self._link = link
        self.time = 0.0
        self.observation: m.Observation | None = None
        self.distance = 0.0
        self.actions = 0
        self.finished = False

    async def _do(self, action: m.Action) -> m.Result:
        reply = await self._link.request(action)
        self.actions += 1
        self.time = reply.time
        result = reply.result
        if isinstance(result, m.Refused):
            raise ActionRefused(result.code, result.reason)
        return result

    async def _sense(self, action: m.Action) -> m.Observation:
        result = await self._do(action)
        if not isinstance(result, m.Observation):
            raise ActionRefused("protocol", f"expected an observation, got {type(result).__name__}")
        self.observation = result
        self.distance += result.traveled
        return result

    async def observe(self) -> m.Observation:
        """Sense the current vertex (no virtual time passes)."""
        return await self._sense(m.Observe())

    async def follow_boundary(self) -> m.Observation:
        """Follow the boundary counter-clockwise to the next vertex."""
        return await self._sense(m.FollowBoundary())

    async def travel(self, rank: int) -> m.Observation:
        """Travel the bitangent of angular ``rank`` at the current vertex."""
        return await self._sense(m.TravelBitangent(rank))

    async def place_marker(self, kind: m.MarkerKind = "start") -> None:
        """Place this robot's starting marker, or a generic marker carrying its id."""
        await self._do(m.PlaceMarker(kind))
        self._note_marker(kind, self.id, placed=True)

    async def pick_marker(self, kind: m.MarkerKind = "start", owner: int | None = None) -> None:
        """Pick up a marker here; by default this robot's own starting marker."""
        who = self.id if owner is None else owner
        await self._do(m.PickMarker(kind, who))
        self._note_marker(kind, who, placed=False)

    def _note_marker(self, kind: str, owner: int, *, placed: bool) -> None:
        # Keep the cached observation truthful without an extra round trip: the robot saw its own
        # hand place or lift the marker.
        obs = self.observation
        if obs is None:
            return
        markers = list(obs.markers)
        view = m.MarkerView(kind, owner)  # type: ignore[arg-type]
        if placed:
            markers.append(view)
        elif view in markers:
            markers.remove(view)
        self.observation = m.Observation(
            obs.bitangents,
            tuple(markers),
            obs.robots,
            obs.colour,
            obs.arrival_rank,
            0.0,
            obs.convex,
        )

    async def send(self, data: Any, to: Sequence[int] | None = None) -> None:
        """Send ``data`` (any msgpack-able value) to the robots that can hear it now."""
        payload = msgpack.packb(data, use_bin_type=True)
        await self._do(m.Send(payload, tuple(to) if to is not None else None))

    async def send_raw(self, payload: bytes, to: Sequence[int] | None = None) -> None:
        """Send pre-encoded bytes."""
        await self._do(m.Send(payload, tuple(to) if to is not None else None))

    async def wait(self, timeout: float | None = None) -> list[tuple[int, Any]]:
        """Wait for messages (or ``timeout`` virtual seconds); returns ``(sender, data)`` pairs.

        A message whose data cannot be decoded is dropped with a log line: a bad message never
        crashes a robot.
        """
        result = await self._do(m.Wait(timeout))
        if not isinstance(result, m.Messages):
            raise ActionRefused("protocol", f"expected messages, got {type(result).__name__}")
        out: list[tuple[int, Any]] = []
        for d in result.messages:
            try:
                out.append((d.sender, msgpack.unpackb(d.data, raw=False, strict_map_key=False)))
            except Exception as exc:  # hostile or corrupted payload from another robot
                log.warning(
                    "robot %d: dropped undecodable message from %d: %s", self.id, d.sender, exc
                )
        return out

    async def finish(self) -> None:
        """Stop for good. Further actions are refused by the oracle."""
        await self._do(m.Finish())
        self.finished = True
