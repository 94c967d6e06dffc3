"""The oracle's wire rules, driven directly with encoded payloads (no transport, no strategies).

Covers: exactly-once under duplicated and dropped commands, garbage payloads, illegal actions,
acting after finishing, rendezvous-only communication, and the virtual-clock barrier.
"""

from __future__ import annotations

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.world.maps.model import Map
from circumnav.world.session import RunSettings, WorldSession

TWO_SQUARES = Map(obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)), ((3, 0), (4, 0), (4, 1), (3, 1))))
RUN = "t"


class Driver:
    """Feeds payloads to an oracle and collects what it sends back, per robot. Every robot
    joins first (``join=True``), as a real one does, and its commands carry its nonce."""

    def __init__(
        self, robots: int = 2, map_: Map = TWO_SQUARES, clock: str = "virtual", join: bool = True
    ):
        self.sent: dict[int, list[bytes]] = {i: [] for i in range(robots)}
        self.session = WorldSession(
            map_,
            RunSettings(robots=robots, run_id=RUN, clock=clock),
            send=lambda rid, p: self.sent[rid].append(p),
        )
        self.oracle = self.session.oracle
        self.seq = dict.fromkeys(range(robots), -1)
        self.nonce: dict[int, int] = {}
        if join:
            for rid in range(robots):
                self.join(rid)

    def join(self, rid: int, ticket: int = 1) -> m.Welcome | m.JoinRefused:
        self.raw(rid, codec.encode(m.Join(rid, RUN, ticket)))
        answer = codec.decode(self.sent[rid].pop())
        assert isinstance(answer, (m.Welcome, m.JoinRefused))
        if isinstance(answer, m.Welcome):
            self.nonce[rid] = answer.nonce
        return answer

    def raw(self, rid: int, payload: bytes, key_robot: int | None = None) -> None:
        self.oracle.on_command(
            keys.robot_cmd(RUN, rid if key_robot is None else key_robot), payload
        )

    def command(self, rid: int, seq: int, action: m.Action) -> bytes:
        """The encoded command of robot ``rid`` in its session."""
        return codec.encode(m.Command(rid, seq, action, RUN, self.nonce[rid]))

    def cmd(self, rid: int, action: m.Action, seq: int | None = None) -> bytes:
        if seq is None:
            self.seq[rid] += 1
            seq = self.seq[rid]
        payload = self.command(rid, seq, action)
        self.raw(rid, payload)
        return payload

    def last(self, rid: int) -> m.Reply:
        return codec.decode(self.sent[rid][-1], m.Reply)


def test_duplicate_command_is_applied_once_and_answered_from_cache() -> None:
    d = Driver(robots=1)
    d.cmd(0, m.Observe())
    first = d.cmd(0, m.FollowBoundary())
    assert len(d.sent[0]) == 2
    reply = d.last(0)
    assert reply.seq == 1 and reply.time == pytest.approx(1.0)
    # The same command again (the robot timed out and retransmitted): same bytes back, no move.
    d.raw(0, first)
    d.raw(0, first)
    assert d.sent[0][-1] == d.sent[0][1] == d.sent[0][-2]
    robot = d.session.core.robots[0]
    assert robot.distance == pytest.approx(1.0)
    assert d.oracle.stats.resent == 2
    assert d.session.core.counters.actions == 2


def test_dropped_reply_is_recovered_by_retransmission() -> None:
    d = Driver(robots=1)
    d.cmd(0, m.Observe())
    payload = d.cmd(0, m.FollowBoundary())
    d.sent[0].pop()  # the reply is lost on the way
    d.raw(0, payload)  # the robot retransmits
    assert d.last(0).seq == 1
    assert d.session.core.robots[0].distance == pytest.approx(1.0)


def test_stale_and_future_seqs_are_not_applied() -> None:
    d = Driver(robots=1)
    d.cmd(0, m.Observe())
    d.cmd(0, m.FollowBoundary())
    n = len(d.sent[0])
    d.cmd(0, m.FollowBoundary(), seq=0)  # stale
    d.cmd(0, m.FollowBoundary(), seq=7)  # from the future: out of order
    assert len(d.sent[0]) == n
    assert d.session.core.robots[0].distance == pytest.approx(1.0)
    assert d.oracle.stats.bad == 1 and d.oracle.stats.stale == 1


@given(st.binary(max_size=200))
@settings(max_examples=300, deadline=None)
def test_garbage_never_crashes_the_oracle(payload: bytes) -> None:
    d = Driver(robots=1)
    d.raw(0, payload)
    d.cmd(0, m.Observe())  # and it still works afterwards
    assert isinstance(d.last(0).result, m.Observation)


@pytest.mark.parametrize(
    "payload",
    [
        msgpack.packb([2, 40, 0, 0, [3, -1], RUN, 1]),
        msgpack.packb([2, 40, 0, 0, [6, "not bytes", None], RUN, 1]),
        msgpack.packb([2, 40, 99, 0, [1], RUN, 1]),  # a robot that does not exist
        msgpack.packb([2, 41, 0, 0, 0.0, [23]]),  # a Reply sent to the oracle
        msgpack.packb([2, 40, 0, 0, [7, float("inf")], RUN, 1]),
        msgpack.packb([2, 40, 0, 0, [1]]),  # no run id, no nonce
        msgpack.packb([1, 40, 0, 0, [1]]),  # schema version 1
        msgpack.packb({"robot": 0}),
        b"\xc1" * 10,
    ],
)
def test_hostile_payloads_are_counted_and_survived(payload: bytes) -> None:
    d = Driver(robots=1)
    d.raw(0, payload)
    assert d.oracle.stats.bad == 1
    assert d.sent[0] == []
    d.cmd(0, m.Observe())
    assert isinstance(d.last(0).result, m.Observation)


def test_a_robot_cannot_speak_for_another() -> None:
    d = Driver(robots=2)
    d.raw(1, d.command(1, 0, m.Observe()), key_robot=0)
    assert d.oracle.stats.bad == 1 and d.sent[1] == []
    # Also on a key the oracle has seen (and parsed) before, for its own robot.
    d.raw(0, d.command(0, 0, m.Observe()))
    d.raw(1, d.command(1, 0, m.Observe()), key_robot=0)
    assert d.oracle.stats.bad == 2 and d.sent[1] == []


def test_illegal_actions_are_refused_and_change_nothing() -> None:
    d = Driver(robots=1)
    obs = None
    d.cmd(0, m.Observe())
    obs = d.last(0).result
    assert isinstance(obs, m.Observation)
    for action, code in [
        (m.TravelBitangent(len(obs.bitangents)), "no_bitangent"),
        (m.TravelBitangent(2**63), "no_bitangent"),
        (m.PickMarker("start", 0), "no_marker"),
        (m.PickMarker("generic", 0), "no_marker"),
    ]:
        d.cmd(0, action)
        result = d.last(0).result
        assert isinstance(result, m.Refused) and result.code == code
    d.cmd(0, m.PlaceMarker("start"))
    d.cmd(0, m.PlaceMarker("start"))
    result = d.last(0).result
    assert isinstance(result, m.Refused) and result.code == "marker_in_use"
    core = d.session.core
    assert core.robots[0].distance == 0.0
    assert [mk.owner for mk in core.markers[core.env.start_vertex]] == [0]
    assert d.last(0).time == 0.0


def test_picking_another_robots_start_marker_is_refused() -> None:
    d = Driver(robots=2)
    d.cmd(0, m.PlaceMarker("start"))
    d.cmd(1, m.PickMarker("start", 0))
    result = d.last(1).result
    assert isinstance(result, m.Refused) and result.code == "not_yours"


def test_acting_after_finishing_is_refused() -> None:
    d = Driver(robots=1)
    d.cmd(0, m.Finish())
    assert isinstance(d.last(0).result, m.Finished)
    d.cmd(0, m.FollowBoundary())
    result = d.last(0).result
    assert isinstance(result, m.Refused) and result.code == "finished"
    assert d.session.core.robots[0].distance == 0.0


def test_messages_are_heard_only_at_a_rendezvous() -> None:
    d = Driver(robots=3)
    for r in range(3):
        d.cmd(r, m.Observe())
    d.cmd(2, m.FollowBoundary())  # robot 2 leaves the start vertex at t=0, arrives at t=1
    d.cmd(1, m.Wait(timeout=5.0))
    d.cmd(0, m.Wait(timeout=0.5))
    assert d.last(0).time == pytest.approx(0.5)
    # Robot 2's arrival at t=1 is released in the same batch: no robot can reach its vertex
    # before t=1.5 (the lookahead), so it cannot change what robot 2 senses.
    arrived = d.last(2)
    assert isinstance(arrived.result, m.Observation) and arrived.time == pytest.approx(1.0)
    d.cmd(2, m.Wait(timeout=3.0))
    d.cmd(0, m.Send(b"hello"))  # at t=0.5 robot 2 is on its way: it cannot hear
    r1 = d.last(1)
    assert isinstance(r1.result, m.Messages)
    assert [x.data for x in r1.result.messages] == [b"hello"] and r1.time == pytest.approx(0.5)
    d.cmd(0, m.Wait(timeout=10.0))
    d.cmd(1, m.Wait(timeout=10.0))
    r2 = d.last(2)
    assert isinstance(r2.result, m.Messages) and r2.result.timed_out and r2.result.messages == ()
    assert r2.time == pytest.approx(4.0)
    assert d.session.core.counters.delivered == 1


def test_same_instant_ties_run_in_robot_id_order() -> None:
    # Robot 2 departs and robot 0 sends at the same virtual instant: robot 0's command runs
    # first (time, robot id, seq), so robot 2 was still there and hears it.
    d = Driver(robots=3)
    for r in range(3):
        d.cmd(r, m.Observe())
    d.cmd(2, m.FollowBoundary())
    d.cmd(1, m.Wait(timeout=5.0))
    d.cmd(0, m.Send(b"x"))
    assert d.session.core.robots[2].inbox == [m.Delivered(0, b"x")]


def test_virtual_time_advances_only_when_every_robot_is_blocked() -> None:
    d = Driver(robots=2)
    d.cmd(0, m.Observe())
    assert d.sent[0] == []  # robot 1 has not sent its first command: the barrier holds
    d.cmd(1, m.Observe())
    assert len(d.sent[0]) == 1 and len(d.sent[1]) == 1
    d.cmd(0, m.FollowBoundary())
    assert len(d.sent[0]) == 1  # robot 1 is still computing
    d.cmd(1, m.Wait(timeout=10.0))
    assert d.last(0).time == pytest.approx(1.0)


def test_robots_meeting_at_a_vertex_see_each_other() -> None:
    d = Driver(robots=2)
    d.cmd(0, m.Observe())
    d.cmd(1, m.Observe())
    d.cmd(0, m.FollowBoundary())
    d.cmd(1, m.FollowBoundary())
    a, b = d.last(0).result, d.last(1).result
    assert isinstance(a, m.Observation) and isinstance(b, m.Observation)
    assert a.robots == (1,) and b.robots == (0,)


def test_a_lost_robot_leaves_the_barrier() -> None:
    d = Driver(robots=2)
    d.cmd(0, m.Observe())
    assert d.sent[0] == []
    d.oracle.robot_lost(1)
    assert len(d.sent[0]) == 1
    d.cmd(0, m.Finish())
    assert d.oracle.done
