"""The robot a strategy drives: act, await the observation, send and receive messages.

A strategy sees only this class: observations and messages. It never sees the world, whose truth
lives in the oracle (the card: ``agents/`` never imports ``world/``). Every method is one request
to the oracle, carried by a :class:`Link` -- over Zenoh in a real run, in memory in unit tests.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from typing import Any, Protocol

import msgpack

from circumnav.agents.mission import (
    KNOWLEDGE,
    MISSION_OVER,
    NOTHING,
    Knowledge,
    Mission,
    MissionAccomplished,
)
from circumnav.agents.steering import BodySpec, Steerer
from circumnav.protocol import messages as m

log = logging.getLogger(__name__)


def _is_move(action: m.Action) -> bool:
    return isinstance(action, (m.FollowBoundary, m.TravelBitangent))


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


#: The msgpack extension code of a fragment of a large message.
FRAGMENT = 17
#: One boundary step (the action most often sent: built once).
_STEP = m.FollowBoundary()
#: Fragments per message at most (a message of up to 64 MiB).
MAX_FRAGMENTS = 64
#: Messages a listener puts together at once at most (older incomplete ones are dropped).
MAX_PARTIAL = 16


class Fragments:
    """Splits large messages into fragments, and puts heard fragments together again.

    A fragment is a msgpack extension value (code :data:`FRAGMENT`) holding
    ``[serial, index, count, bytes]``; ``(sender, serial)`` names the message.
    """

    def __init__(self) -> None:
        self._serial = 0
        self._partial: dict[tuple[int, int], dict[int, bytes]] = {}

    def split(self, payload: bytes) -> list[bytes]:
        """``payload`` as fragments, each well within ``MAX_MESSAGE``."""
        size = m.MAX_MESSAGE - 64
        count = -(-len(payload) // size)
        if count > MAX_FRAGMENTS:
            raise ActionRefused("too_large", f"a message of {len(payload)} bytes is too large")
        self._serial += 1
        return [
            msgpack.packb(
                msgpack.ExtType(
                    FRAGMENT,
                    msgpack.packb([self._serial, i, count, payload[i * size : (i + 1) * size]]),
                ),
                use_bin_type=True,
            )
            for i in range(count)
        ]

    def add(self, sender: int, ext: msgpack.ExtType) -> bytes | None:
        """Keep a heard fragment; the whole message once its last fragment is here.

        Raises ``ValueError`` on anything that is not a well-formed fragment."""
        if ext.code != FRAGMENT:
            raise ValueError(f"unknown extension {ext.code}")
        serial, index, count, piece = msgpack.unpackb(ext.data, raw=False)
        if not (
            type(serial) is int
            and type(index) is int
            and type(count) is int
            and isinstance(piece, bytes)
            and 0 <= index < count <= MAX_FRAGMENTS
        ):
            raise ValueError("malformed fragment")
        key = (sender, serial)
        got = self._partial.setdefault(key, {})
        got[index] = piece
        if len(got) < count:
            while len(self._partial) > MAX_PARTIAL:
                del self._partial[next(iter(self._partial))]
            return None
        del self._partial[key]
        return b"".join(got[i] for i in range(count))


class Robot:
    """One robot as its strategy sees it.

    ``observation`` is the latest sensing at the current vertex and ``time`` the virtual time of the
    latest reply. ``actions`` counts requests, for the robot's own bookkeeping.
    """

    def __init__(
        self,
        robot_id: int,
        link: Link,
        body: BodySpec | None = None,
        mission: Mission | None = None,
    ):
        self.id = robot_id
        self._link = link
        self.time = 0.0
        self.observation: m.Observation | None = None
        self.distance = 0.0
        self.actions = 0
        self.finished = False
        self.fragments = Fragments()
        #: A disc robot's body (``None``: a point robot). Its moves are steered below this
        #: API: the strategy sees one request and one observation per move, as for points.
        self.body = body
        self._steerer = Steerer(robot_id, body) if body is not None else None
        self._steering_declared = False
        #: Control steps this robot chose a velocity for.
        self.control_steps = 0
        #: The targets this robot knows of (a search; see :mod:`circumnav.agents.mission`).
        self.knowledge = Knowledge(mission or Mission())

    async def _do(self, action: m.Action) -> m.Result:
        if self._steerer is not None and not self._steering_declared and _is_move(action):
            assert self.body is not None
            await self._link.request(m.Steering(self.body.attention()))
            self._steering_declared = True
        if self.knowledge.active and not isinstance(action, m.Finish):
            await self._declare()
        reply = await self._link.request(action)
        while isinstance(reply.result, m.Steer) and self._steerer is not None:
            vx, vy = self._steerer.velocity(reply.result)
            self.control_steps += 1
            reply = await self._link.request(m.Velocity(vx, vy))
        self.actions += 1
        self.time = reply.time
        result = reply.result
        if isinstance(result, m.Refused):
            if result.code == MISSION_OVER and not isinstance(action, m.Finish):
                raise MissionAccomplished(f"robot {self.id}: the team knows every target")
            raise ActionRefused(result.code, result.reason)
        return result

    async def _sense(self, action: m.Action) -> m.Observation:
        result = await self._do(action)
        if not isinstance(result, m.Observation):
            raise ActionRefused("protocol", f"expected an observation, got {type(result).__name__}")
        self.observation = result
        self.distance += result.traveled
        self.actions += len(result.passed)  # the boundary steps of a chain (one reply)
        if result.targets:
            await self._learnt(result.targets)
        return result

    async def _declare(self) -> None:
        """Tell the oracle the targets learnt since the last declaration (no virtual time)."""
        new = self.knowledge.undeclared()
        if new:
            reply = await self._link.request(m.Declare(new))
            self.time = reply.time

    async def _learnt(self, views: Sequence[m.TargetView] = ()) -> None:
        """Targets were sensed or heard of; with every one known and ``stop_when_found``, tell
        the robots that can hear, declare and turn off (:class:`MissionAccomplished`)."""
        self.knowledge.saw(views)
        if not self.knowledge.stop:
            return
        await self._declare()
        reply = await self._link.request(m.Send(self.knowledge.wrap(None), None))
        self.time = reply.time
        raise MissionAccomplished(f"robot {self.id} knows every target")

    async def drive(self, xs: Sequence[float], ys: Sequence[float], dwell: float = 0.0) -> m.Scan:
        """A pose-aware robot drives along waypoints (team frame) and senses (the frontier
        baseline's body; see :class:`~circumnav.protocol.messages.Drive`)."""
        result = await self._do(m.Drive(tuple(xs), tuple(ys), dwell))
        if not isinstance(result, m.Scan):
            raise ActionRefused("protocol", f"expected a scan, got {type(result).__name__}")
        self.distance += result.traveled
        if result.targets:
            await self._learnt(result.targets)
        return result

    async def observe(self) -> m.Observation:
        """Sense the current vertex (no virtual time passes)."""
        return await self._sense(m.Observe())

    async def follow_boundary(self, count: int = 1, *, until_marker: bool = False) -> m.Observation:
        """Follow the boundary counter-clockwise to the next vertex, or over ``count`` vertices,
        stopping early at the first one with a marker if ``until_marker``. The observation is
        the one where the robot stopped; its ``passed`` holds the bitangents of every vertex
        passed before it. A point robot asks for it in actions of up to
        :data:`~circumnav.protocol.messages.MAX_CHAIN` vertices; a disc, whose moves are
        steered, one vertex at a time (``until_marker`` is then checked here; a step refused
        as ``blocked`` raises, as a single step does)."""
        if count < 1:
            raise ValueError(f"count must be at least 1, got {count}")
        passed: list[tuple[m.BitangentView, ...]] = []
        traveled = 0.0
        left = count
        while True:
            n = min(left, m.MAX_CHAIN) if self.body is None else 1
            obs = await self._sense(m.FollowBoundary(n, until_marker) if n > 1 else _STEP)
            passed.extend(obs.passed)
            traveled += obs.traveled
            left -= len(obs.passed) + 1
            if left <= 0 or (until_marker and obs.markers):
                break  # (a target in view only paused it: the robot has learnt of it now)
            passed.append(obs.bitangents)
        if len(passed) == len(obs.passed):
            return obs
        return dataclasses.replace(obs, passed=tuple(passed), traveled=traveled)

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
        await self.send_raw(msgpack.packb(data, use_bin_type=True), to)

    async def send_raw(self, payload: bytes, to: Sequence[int] | None = None) -> None:
        """Send pre-encoded bytes; more than :data:`~circumnav.protocol.messages.MAX_MESSAGE`
        go as fragments, all in the same instant, that the listeners put together again. The
        targets this robot knows, if any, ride along (:mod:`circumnav.agents.mission`)."""
        payload = self.knowledge.wrap(payload)
        addressees = tuple(to) if to is not None else None
        pieces = self.fragments.split(payload) if len(payload) > m.MAX_MESSAGE else [payload]
        for piece in pieces:
            await self._do(m.Send(piece, addressees))

    async def wait(self, timeout: float | None = None) -> list[tuple[int, Any]]:
        """Wait for messages (or ``timeout`` virtual seconds); returns ``(sender, data)`` pairs.

        A message whose data cannot be decoded is dropped with a log line: a bad message never
        crashes a robot. Fragments of a large message are kept until the whole message is here;
        a wait that brought only fragments goes on waiting (within ``timeout``).
        """
        start = self.time
        while True:
            remaining = None if timeout is None else max(0.0, start + timeout - self.time)
            result = await self._do(m.Wait(remaining))
            if not isinstance(result, m.Messages):
                raise ActionRefused("protocol", f"expected messages, got {type(result).__name__}")
            out: list[tuple[int, Any]] = []
            partial = False
            knowledge_only = False
            for d in result.messages:
                try:
                    data = msgpack.unpackb(d.data, raw=False, strict_map_key=False)
                    if isinstance(data, msgpack.ExtType) and data.code != KNOWLEDGE:
                        whole = self.fragments.add(d.sender, data)
                        if whole is None:
                            partial = True
                            continue
                        data = msgpack.unpackb(whole, raw=False, strict_map_key=False)
                    data = self.knowledge.unwrap(data)
                    if data is NOTHING:
                        knowledge_only = True
                        continue
                    out.append((d.sender, data))
                except Exception as exc:  # hostile or corrupted payload from another robot
                    log.warning(
                        "robot %d: dropped undecodable message from %d: %s", self.id, d.sender, exc
                    )
            if self.knowledge.active:
                await self._learnt()
            # A wait that only brought fragments or knowledge goes on (within ``timeout``).
            if out or not (partial or knowledge_only) or result.timed_out:
                return out
            if timeout is not None and self.time >= start + timeout:
                return out

    async def finish(self) -> None:
        """Stop for good. Further actions are refused by the oracle."""
        await self._do(m.Finish())
        self.finished = True
