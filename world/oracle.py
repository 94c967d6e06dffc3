"""The world oracle's wire side: decode, deduplicate, record, drive the clock, answer.

:class:`Oracle` is transport-agnostic: it is handed raw payloads (``on_command``) and a ``send``
function, so the same object serves the Zenoh service (:mod:`circumnav.world.service`) and the
in-memory harness (:mod:`circumnav.deploy.sim`).

Reliable request/response over a lossy link (the runtime issue): every command carries
``(robot, seq)``. The oracle applies each seq exactly once; a duplicate of the latest command is
answered by resending the cached reply (or ignored while that command is still pending); an older
seq is ignored. Nothing that arrives -- garbage, a forged robot id, a seq from the future -- can
crash it: bad input is counted, recorded and logged.

Sessions: a robot first sends :class:`~circumnav.protocol.messages.Join`; the oracle answers with
a random session nonce (:class:`~circumnav.protocol.messages.Welcome`), and every command must
carry this run's id and that nonce. A command from another run (``wire.refused_run``) or another
session (``wire.refused_session``) is refused, as is one arriving from a host that does not own
the robot (``wire.refused_foreign``, see :mod:`circumnav.world.hosts`). Refused messages are
recorded (``rx-refused``) and never answered.
"""

from __future__ import annotations

import logging
import secrets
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
from circumnav.world.hosts import HostTable
from circumnav.world.robots import Phase

log = logging.getLogger(__name__)

#: The largest reply the oracle sends: what a robot's codec accepts (``codec.MAX_PAYLOAD``).
MAX_REPLY = codec.MAX_PAYLOAD
#: The refusal code of every command once a search with ``stop_when_found`` is over.
MISSION_OVER = "mission_over"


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
    #: Sessions started (a robot's first Join).
    joins: int = 0
    #: Joins and commands for a robot that the sending host does not own.
    refused_foreign: int = 0
    #: Joins and commands of another run (a replay from another run's recording).
    refused_run: int = 0
    #: Commands without this session's nonce, and joins of a robot already in a session.
    refused_session: int = 0
    #: Replies over the payload cap, answered with a refusal instead (``wire.oversize``).
    oversize: int = 0


@dataclass(frozen=True)
class RobotSession:
    """A robot's session: the nonce its commands carry, the joiner's ticket, its host."""

    nonce: int
    ticket: int
    host: int | None


def new_nonce() -> int:
    """A random session nonce (63 bits, never 0)."""
    return secrets.randbits(63) or 1


#: Command keys whose robot id is remembered at most (then the memory starts afresh).
KEY_CACHE = 4096

#: Log lines per kind of bad or refused input before the oracle only counts them (a flood of
#: hostile messages must not become a flood of log lines).
LOG_FIRST = 20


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
        hosts: HostTable | None = None,
        send_host: Callable[[int, bytes], None] | None = None,
        nonces: Callable[[], int] = new_nonce,
    ):
        self.core = core
        self.clock = clock
        self.run_id = run_id
        self._send = send
        self._send_host = send_host
        self._recorder = recorder
        self._wall = wall
        #: Who owns which robot (``None``: no hosts, as in the in-process harness).
        self.hosts = hosts
        self._nonces = nonces
        self.sessions: dict[int, RobotSession] = {}
        self.stats = WireStats()
        self._logged: dict[str, int] = {}
        self._raw: dict[int, bytes] = {}
        #: The robot named by each command key seen (``None``: a host's key), parsed once.
        self._key_robot: dict[str, int | None] = {}
        #: Each robot's recording channels (commands, replies), built once.
        self._cmd_key: dict[int, str] = {}
        self._obs_key: dict[int, str] = {}
        self.stalled = False
        #: Why the run ended before it was complete, for ``metrics.json`` (``None``: it did not).
        self.ended: dict[str, Any] | None = None
        #: A search with ``stop_when_found`` whose team knows every target (the run is over).
        self.mission_over = False
        #: Per robot: how often its latest reply was re-sent since its last new command.
        self.resends: dict[int, int] = {}
        self.wall_started = wall()
        clock.on_apply = self._record_applied

    # ------------------------------------------------------------------ input

    def on_command(self, key: str, payload: bytes, host: int | None = None) -> None:
        """Handle one payload (a Join or a Command) that arrived on ``key``, from host ``host``
        (``None``: no hosts, as in the in-process harness and a replay). Never raises."""
        try:
            self._on_message(key, payload, host)
        except Exception:  # a bug must not take the whole run down; it is logged loudly
            log.exception("oracle: unexpected error handling a message on %s", key)
            self.stats.bad += 1

    def _on_message(self, key: str, payload: bytes, host: int | None) -> None:
        try:
            msg: Any = codec.decode(payload)
        except DecodeError as exc:
            self.stats.received += 1
            self._bad(key, payload, str(exc))
            return
        kind = type(msg)
        if kind is m.Command:
            self.stats.received += 1
            self._on_command(key, payload, msg, host)  # type: ignore[arg-type]
        elif kind is m.Join:
            self._on_join(key, payload, msg, host)  # type: ignore[arg-type]
        else:
            self.stats.received += 1
            self._bad(key, payload, f"a {kind.__name__} is not a command")

    def _on_command(self, key: str, payload: bytes, cmd: m.Command, host: int | None) -> None:
        core = self.core
        rid = cmd.robot
        key_robot = self._key_robot.get(key, -1)
        if key_robot == -1:
            key_robot = keys.robot_of_command_key(self.run_id, key)
            if len(self._key_robot) > KEY_CACHE:  # only hostile keys vary this much
                self._key_robot.clear()
            self._key_robot[key] = key_robot
        if key_robot is not None and key_robot != rid:
            self._bad(key, payload, f"robot {rid} on robot {key_robot}'s key")
            return
        robot = core.robots.get(rid)
        if robot is None:
            self._bad(key, payload, f"no robot {rid} in this run")
            return
        if not self._bound(key, payload, cmd, host):
            return
        if cmd.seq <= robot.last_seq:
            self._duplicate(robot.id, cmd.seq, key, payload)
            return
        if self.stalled:
            self._answer_now(rid, cmd.seq, m.Refused("stalled", "the run is over: it stalled"))
            return
        if self.mission_over:
            self._answer_now(rid, cmd.seq, m.Refused(MISSION_OVER, "every target is known"))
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

    def _bound(self, key: str, payload: bytes, cmd: m.Command, host: int | None) -> bool:
        """True if ``cmd`` comes from its robot's host, in this run, in the robot's session."""
        rid = cmd.robot
        owner = self.hosts.owner(rid) if self.hosts is not None and host is not None else None
        if owner is not None and owner != host:
            self._refuse("foreign", key, payload, f"host {host} sent robot {rid}'s command")
            return False
        if cmd.run != self.run_id:
            self._refuse("run", key, payload, f"a command of run {cmd.run[:64]!r}")
            return False
        session = self.sessions.get(rid)
        if session is None or cmd.nonce != session.nonce:
            self._refuse("session", key, payload, f"robot {rid}'s command without its nonce")
            return False
        return True

    def _on_join(self, key: str, payload: bytes, join: m.Join, host: int | None) -> None:
        rid = join.robot
        if join.run != self.run_id:
            self._refuse("run", key, payload, f"a join to run {join.run[:64]!r}")
            return
        robot = self.core.robots.get(rid)
        if robot is None:
            self._bad(key, payload, f"no robot {rid} in this run")
            n = len(self.core.robots)
            self._answer_join(
                host,
                rid,
                m.JoinRefused(rid, join.ticket, "no_robot", f"this run has robots 0..{n - 1}"),
            )
            return
        if host is not None and self.hosts is not None and not self.hosts.claim(host, rid):
            owner = self.hosts.owner(rid)
            why = f"robot {rid} is host {owner}'s" if owner is not None else "not in the plan"
            self._refuse("foreign", key, payload, f"host {host} joined {why}")
            self._answer_join(host, rid, m.JoinRefused(rid, join.ticket, "not_yours", why))
            return
        session = self.sessions.get(rid)
        if session is None:
            self.admit(rid, self._nonces(), join.ticket, host)
            self._answer_join(host, rid, m.Welcome(rid, join.ticket, self.sessions[rid].nonce))
        elif session.ticket == join.ticket and robot.last_seq < 0:
            self.stats.duplicates += 1  # a retransmitted join: its Welcome was lost
            self._answer_join(host, rid, m.Welcome(rid, join.ticket, session.nonce))
        else:
            self._refuse("session", key, payload, f"robot {rid} has joined already")
            self._answer_join(
                host, rid, m.JoinRefused(rid, join.ticket, "in_session", "it has joined already")
            )

    def admit(self, rid: int, nonce: int, ticket: int = 0, host: int | None = None) -> None:
        """Start robot ``rid``'s session with ``nonce`` (at a join; a replay restores the
        recorded one)."""
        self.sessions[rid] = RobotSession(nonce, ticket, host)
        self.stats.joins += 1
        robot = self.core.robots[rid]
        extra: dict[str, Any] = {"nonce": nonce}
        if host is not None:
            extra["host"] = host
        event = codec_event("joined", rid, **extra)
        self.record("event", keys.robot_alive(self.run_id, rid), event, robot.local_time)

    def _answer_join(self, host: int | None, rid: int, answer: m.Welcome | m.JoinRefused) -> None:
        payload = codec.encode(answer)
        if host is not None and self._send_host is not None:
            self._send_host(host, payload)
        elif rid in self.core.robots:  # no hosts (in process): the robot's own link
            self._send(rid, payload)

    def bad_payload(self, key: str, payload: bytes, why: str) -> None:
        """Count, log and record a payload that could not be accepted (e.g. a bad envelope)."""
        self._bad(key, payload, why)

    def _bad(self, key: str, payload: bytes, why: str) -> None:
        self.stats.bad += 1
        self._log("bad", "oracle: bad message on %s: %s", key, why)
        self.record("rx-bad", key, payload, self.clock.now())

    def _refuse(self, what: str, key: str, payload: bytes, why: str) -> None:
        counter = f"refused_{what}"
        setattr(self.stats, counter, getattr(self.stats, counter) + 1)
        self._log(counter, "oracle: refused a message on %s: %s", key, why)
        self.record("rx-refused", key, payload, self.clock.now())

    def _log(self, kind: str, fmt: str, *args: object) -> None:
        n = self._logged.get(kind, 0) + 1
        self._logged[kind] = n
        if n <= LOG_FIRST:
            log.warning(fmt, *args)
        elif n == LOG_FIRST + 1 or n % 10_000 == 0:
            log.warning("oracle: %d messages of kind %s so far (only counted now)", n, kind)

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
            key = self._cmd_key.get(rid)
            if key is None:
                key = self._cmd_key[rid] = keys.robot_cmd(self.run_id, rid)
            self.record("rx", key, raw, robot.local_time)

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
        record_chains = clock.records_chains
        while replies := clock.step():
            silent = clock.silent
            for reply in replies:
                if silent and id(reply) in silent:
                    # Not sent: the robot's boundary chain went on. A realtime replay must know
                    # where in the run it was released (the virtual clock's are recomputed).
                    if record_chains:
                        raw = codec.encode(reply)
                        self.record("tx-chain", self.obs_key(reply.robot), raw, reply.time)
                    continue
                payload = codec.encode_reply(reply)
                if len(payload) > MAX_REPLY:
                    payload = self._oversize(reply, len(payload))
                robots[reply.robot].cached_reply = payload
                self.stats.replies += 1
                self.record("tx", self.obs_key(reply.robot), payload, reply.time)
                self._send(reply.robot, payload)
        if self.core.mission_over and not self.mission_over:
            log.info("oracle: the team knows every target; the run is over")
            self.mission_over = True
            self.ended = {"how": MISSION_OVER, "time": clock.now()}
            for rid in self.core.live_robots:
                robot = self.core.robots[rid]
                # A robot between two steps of its boundary chain has no pending action, only
                # the next step buffered (which the clock will not apply now): answer it too.
                seq = robot.pending.seq if robot.pending is not None else None
                if seq is None and robot.chain is not None:
                    seq = robot.chain.seq
                if seq is not None:
                    self._answer_now(rid, seq, m.Refused(MISSION_OVER, "targets known"))
            return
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

    def obs_key(self, rid: int) -> str:
        """Robot ``rid``'s recording channel of replies (:func:`keys.robot_obs`)."""
        key = self._obs_key.get(rid)
        if key is None:
            key = self._obs_key[rid] = keys.robot_obs(self.run_id, rid)
        return key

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


def codec_event(what: str, robot: int, at: float | None = None, **extra: Any) -> bytes:
    """A small msgpack record of an oracle event, for the recording.

    ``at`` is the exact virtual time the event took effect (the record's own time is the
    robot's, in whole nanoseconds); a realtime replay needs it. ``extra``: more fields (a
    join's nonce and host).
    """
    data: dict[str, Any] = {"event": what, "robot": robot, **extra}
    if at is not None:
        data["at"] = at
    return msgpack.packb(data, use_bin_type=True)  # type: ignore[no-any-return]
