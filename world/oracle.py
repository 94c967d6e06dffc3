"""The world oracle's wire side: decode, deduplicate, record, drive the clock, answer.

:class:`Oracle` is transport-agnostic: it is handed raw payloads (``on_command``) and a ``send``
function, so the same object serves the Zenoh service (:mod:`circumnav.world.service`) and the
in-memory harness (:mod:`circumnav.deploy.sim`).

Reliable request/response over a lossy link (the runtime issue): every command carries
``(robot, seq)``. The oracle applies each seq exactly once; a duplicate of the latest command is
answered by resending the cached reply (or ignored while that command is still pending); an older
seq is ignored. Nothing that arrives -- garbage, a forged robot id, a seq from the future -- can
crash it: bad input is counted, recorded and logged.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import msgpack

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.errors import DecodeError
from circumnav.world.clock.base import Clock
from circumnav.world.core import WorldCore
from circumnav.world.robots import Phase

log = logging.getLogger(__name__)

#: The largest reply the oracle sends: what a robot's codec accepts (``codec.MAX_PAYLOAD``).
MAX_REPLY = codec.MAX_PAYLOAD


class RecordSink(Protocol):
    """Where the oracle writes its recording (see :mod:`circumnav.protocol.recording`)."""

    def record(
        self, kind: str, key: str, payload: bytes, vtime: float, wall: float | None = None
    ) -> None: ...


@dataclass
class WireStats:
    """What arrived on the wire besides well-formed new commands."""

    received: int = 0
    bad: int = 0
    duplicates: int = 0
    resent: int = 0
    stale: int = 0
    replies: int = 0
    #: Replies over the payload cap, answered with a refusal instead (``wire.oversize``).
    oversize: int = 0


class Oracle:
    """Holds the run together: one :class:`WorldCore`, one :class:`Clock`, the wire rules."""

    def __init__(
        self,
        core: WorldCore,
        clock: Clock,
        *,
        run_id: str,
        send: Callable[[int, bytes], None],
        recorder: RecordSink | None = None,
        wall: Callable[[], float] = time.time,
    ):
        self.core = core
        self.clock = clock
        self.run_id = run_id
        self._send = send
        self._recorder = recorder
        self._wall = wall
        self.stats = WireStats()
        self._raw: dict[int, bytes] = {}
        self.stalled = False
        #: Why the run ended before it was complete, for ``metrics.json`` (``None``: it did not).
        self.ended: dict[str, Any] | None = None
        #: Per robot: how often its latest reply was re-sent since its last new command.
        self.resends: dict[int, int] = {}
        self.wall_started = wall()
        clock.on_apply = self._record_applied

    # ------------------------------------------------------------------ input

    def on_command(self, key: str, payload: bytes) -> None:
        """Handle one payload that arrived on a robot's command key. Never raises."""
        try:
            self._on_command(key, payload)
        except Exception:  # a bug must not take the whole run down; it is logged loudly
            log.exception("oracle: unexpected error handling a message on %s", key)
            self.stats.bad += 1

    def _on_command(self, key: str, payload: bytes) -> None:
        self.stats.received += 1
        core = self.core
        try:
            cmd = codec.decode(payload, m.Command)
        except DecodeError as exc:
            self._bad(key, payload, str(exc))
            return
        rid = cmd.robot
        key_robot = keys.robot_of_key(key)
        if key_robot is not None and key_robot != rid:
            self._bad(key, payload, f"robot {rid} on robot {key_robot}'s key")
            return
        robot = core.robots.get(rid)
        if robot is None:
            self._bad(key, payload, f"no robot {rid} in this run")
            return
        if cmd.seq <= robot.last_seq:
            self._duplicate(robot.id, cmd.seq, key, payload)
            return
        if self.stalled:
            self._answer_now(rid, cmd.seq, m.Refused("stalled", "the run is over: it stalled"))
            return
        if robot.phase is Phase.FINISHED or robot.phase is Phase.CRASHED:
            # Acting after finishing (or after being declared dead) is refused, not applied.
            self._answer_now(
                rid, cmd.seq, m.Refused(robot.phase.value, "this robot is out of the run")
            )
            return
        if cmd.seq != robot.last_seq + 1 or robot.phase is not Phase.COMPUTING:
            self._bad(key, payload, f"seq {cmd.seq} out of order (last {robot.last_seq})")
            return
        robot.last_seq = cmd.seq
        robot.cached_reply = None
        self.resends.pop(rid, None)
        robot.joined = True
        self._raw[rid] = payload
        self.clock.submit(rid, cmd.seq, cmd.action)
        self.pump()

    def bad_payload(self, key: str, payload: bytes, why: str) -> None:
        """Count, log and record a payload that could not be accepted (e.g. a bad envelope)."""
        self._bad(key, payload, why)

    def _bad(self, key: str, payload: bytes, why: str) -> None:
        self.stats.bad += 1
        log.warning("oracle: bad message on %s: %s", key, why)
        self.record("rx-bad", key, payload, self.clock.now())

    def _duplicate(self, rid: int, seq: int, key: str, payload: bytes) -> None:
        robot = self.core.robots[rid]
        self.record("rx-dup", key, payload, robot.local_time)
        if seq == robot.last_seq and robot.cached_reply is not None:
            self.stats.duplicates += 1
            self.stats.resent += 1
            self.resends[rid] = self.resends.get(rid, 0) + 1
            self._send(rid, robot.cached_reply)
            self.record(
                "tx-dup", keys.robot_obs(self.run_id, rid), robot.cached_reply, robot.local_time
            )
        elif seq == robot.last_seq:
            self.stats.duplicates += 1  # still pending: the reply will come when it is due
        else:
            self.stats.stale += 1

    def _answer_now(self, rid: int, seq: int, result: m.Result) -> None:
        robot = self.core.robots[rid]
        payload = codec.encode(m.Reply(rid, seq, robot.local_time, result))
        if seq == robot.last_seq:
            robot.cached_reply = payload  # a retransmission of it gets the same answer
        self._send(rid, payload)
        self.record("tx", keys.robot_obs(self.run_id, rid), payload, robot.local_time)

    def _record_applied(self, rid: int) -> None:
        raw = self._raw.pop(rid, None)
        if raw is not None:
            robot = self.core.robots[rid]
            self.record("rx", keys.robot_cmd(self.run_id, rid), raw, robot.local_time)

    def resend_overdue(self) -> int:
        """Re-send the latest reply of every robot the barrier is waiting for.

        Called when the clock has made no progress for a while: a reply lost on the way would
        otherwise hold the virtual clock's barrier until the robot's own retransmission back-off
        expires. A robot that already has the reply ignores the copy.
        """
        n = 0
        for rid in self.clock.awaited():
            robot = self.core.robots[rid]
            if robot.cached_reply is not None:
                self._send(rid, robot.cached_reply)
                self.record(
                    "tx-dup", keys.robot_obs(self.run_id, rid), robot.cached_reply, robot.local_time
                )
                self.stats.resent += 1
                self.resends[rid] = self.resends.get(rid, 0) + 1
                n += 1
        return n

    def robot_lost(self, rid: int) -> None:
        """A robot's process is gone (liveliness lost, or it never joined): take it out."""
        robot = self.core.robots.get(rid)
        if robot is None or not robot.live:
            return
        log.warning("oracle: robot %d lost at virtual time %.3f", rid, self.clock.now())
        self.clock.crash(rid)
        self.record(
            "event",
            keys.robot_alive(self.run_id, rid),
            codec_event("crashed", rid, at=robot.finish_time),
            robot.local_time,
        )
        self.pump()

    # ------------------------------------------------------------------ output

    def pump(self) -> None:
        """Step the clock as far as it goes and send every reply it produces."""
        clock = self.clock
        robots = self.core.robots
        while replies := clock.step():
            for reply in replies:
                payload = codec.encode_reply(reply)
                if len(payload) > MAX_REPLY:
                    payload = self._oversize(reply, len(payload))
                robots[reply.robot].cached_reply = payload
                self.stats.replies += 1
                self.record("tx", keys.robot_obs(self.run_id, reply.robot), payload, reply.time)
                self._send(reply.robot, payload)
        if clock.stalled() and not self.stalled:
            log.warning("oracle: every live robot waits forever; the run is stalled")
            self.stalled = True
            waiting = [r for r in self.core.live_robots if self.core.robots[r].pending is not None]
            self.ended = {"how": "stalled", "time": clock.now(), "waiting": waiting}
            # Tell the waiting robots, so that their processes end instead of waiting for ever.
            for rid in self.core.live_robots:
                pending = self.core.robots[rid].pending
                if pending is not None:
                    self._answer_now(rid, pending.seq, m.Refused("stalled", "the run stalled"))

    def _oversize(self, reply: m.Reply, size: int) -> bytes:
        """A reply over the payload cap would never be accepted, and re-sending it would go on
        for ever: the robot gets a refusal instead, and the run counts it (``wire.oversize``)."""
        self.stats.oversize += 1
        why = f"the reply to seq {reply.seq} would be {size} bytes, over {MAX_REPLY}"
        log.error("oracle: robot %d: %s; refused instead", reply.robot, why)
        return codec.encode(
            m.Reply(reply.robot, reply.seq, reply.time, m.Refused("too_large", why))
        )

    def record(self, kind: str, key: str, payload: bytes, vtime: float) -> None:
        """Write one record of ``kind`` into the run's recording (if it has one)."""
        if self._recorder is not None:
            self._recorder.record(kind, key, payload, vtime, self._wall())

    # ------------------------------------------------------------------ state

    @property
    def done(self) -> bool:
        """No robot can act any more: all finished or crashed, the run is stalled, or it was
        ended early (:attr:`ended`: the watchdog, a time limit)."""
        return self.stalled or self.ended is not None or self.core.n_live == 0

    def status(self) -> m.Status:
        """The operator's view of the run, for progress bars and live views."""
        core = self.core
        done_obstacles, n_obstacles = core.obstacle_progress()
        finished = core.n_finished
        return m.Status(
            time=self.execution_time(),
            obstacles=n_obstacles,
            obstacles_circumnavigated=done_obstacles,
            coverage=0.0,
            robots=len(core.robots),
            robots_finished=finished,
            actions=core.counters.actions,
            done=self.done,
        )

    def execution_time(self) -> float:
        """Latest virtual time reached by any robot."""
        return max((r.local_time for r in self.core.robots.values()), default=0.0)


def codec_event(what: str, robot: int, at: float | None = None) -> bytes:
    """A small msgpack record of an oracle event, for the recording.

    ``at`` is the exact virtual time the event took effect (the record's own time is the
    robot's, in whole nanoseconds); a realtime replay needs it.
    """
    data: dict[str, Any] = {"event": what, "robot": robot}
    if at is not None:
        data["at"] = at
    return msgpack.packb(data, use_bin_type=True)  # type: ignore[no-any-return]
