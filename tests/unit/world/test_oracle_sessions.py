"""Commands are bound to their run, their robot's session and their robot's host.

The oracle hands each robot a nonce when it joins; a command without this run's id and that
nonce, or from a host that does not own the robot, is refused, counted and never answered or
applied. Driven with encoded payloads, as the wire delivers them.
"""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.world.hosts import HostTable
from circumnav.world.session import RunSettings, WorldSession
from tests.unit.world.test_oracle_wire import RUN, TWO_SQUARES, Driver


def _applied(d: Driver | HostDriver, rid: int = 0) -> int:
    """How many of robot ``rid``'s commands the oracle accepted."""
    return d.session.core.robots[rid].last_seq + 1


def test_a_command_before_joining_is_refused_and_not_answered() -> None:
    d = Driver(robots=1, join=False)
    d.nonce[0] = 12345  # a guess
    d.cmd(0, m.FollowBoundary())
    assert d.sent[0] == [] and _applied(d) == 0
    assert d.oracle.stats.refused_session == 1
    d.join(0)
    d.seq[0] = -1
    d.cmd(0, m.FollowBoundary())
    assert d.last(0).seq == 0 and _applied(d) == 1


def test_commands_of_another_run_or_session_are_refused() -> None:
    d = Driver(robots=1)
    d.cmd(0, m.Observe())
    nonce = d.nonce[0]
    other_run = codec.encode(m.Command(0, 1, m.FollowBoundary(), "other", nonce))
    old_session = codec.encode(m.Command(0, 1, m.FollowBoundary(), RUN, nonce ^ 1))
    d.raw(0, other_run)
    d.raw(0, old_session)
    assert len(d.sent[0]) == 1 and _applied(d) == 1
    stats = d.oracle.stats
    assert (stats.refused_run, stats.refused_session, stats.bad) == (1, 1, 0)
    d.cmd(0, m.FollowBoundary())  # the robot's own next command is unaffected
    assert d.last(0).seq == 1 and _applied(d) == 2


def test_a_replayed_earlier_run_changes_nothing() -> None:
    # Run A's commands (same seed, same run id), fed to run B whose robot has its own session.
    a = Driver(robots=1)
    recorded = [a.cmd(0, act) for act in (m.Observe(), m.FollowBoundary(), m.FollowBoundary())]
    b = Driver(robots=1)
    assert b.nonce[0] != a.nonce[0]
    for payload in recorded:
        b.raw(0, payload)
    assert b.sent[0] == [] and _applied(b) == 0
    assert b.oracle.stats.refused_session == 3


def test_joining_twice() -> None:
    d = Driver(robots=1, join=False)
    first = d.join(0, ticket=5)
    again = d.join(0, ticket=5)  # its Welcome was lost: the same session again
    assert isinstance(first, m.Welcome) and again == first
    other = d.join(0, ticket=6)  # a second process claiming the robot
    assert isinstance(other, m.JoinRefused) and other.code == "in_session"
    d.cmd(0, m.Observe())
    late = d.join(0, ticket=5)  # after it acted, not even its own ticket rejoins
    assert isinstance(late, m.JoinRefused) and late.code == "in_session"
    assert d.oracle.stats.joins == 1 and d.oracle.stats.refused_session == 2


def test_joins_for_no_robot_or_another_run() -> None:
    d = Driver(robots=1, join=False)
    d.oracle.on_command(keys.robot_cmd(RUN, 0), codec.encode(m.Join(7, RUN, 1)))
    assert d.sent[0] == []  # nothing goes to robot 0 (and no host to tell) ...
    assert d.oracle.stats.bad == 1  # ... and the unknown robot is counted
    d.raw(0, codec.encode(m.Join(0, "other-run", 1)))
    assert d.sent[0] == [] and d.oracle.stats.refused_run == 1 and not d.oracle.sessions


class HostDriver:
    """An oracle with hosts: answers are captured per host, as the routes would send them."""

    def __init__(self, plan: dict[int, list[int]] | None, robots: int = 2):
        self.to_host: dict[int, list[bytes]] = {}
        self.to_robot: dict[int, list[bytes]] = {}
        self.session = WorldSession(
            TWO_SQUARES,
            RunSettings(robots=robots, run_id=RUN),
            send=lambda rid, p: self.to_robot.setdefault(rid, []).append(p),
            hosts=HostTable(plan),
            send_host=lambda h, p: self.to_host.setdefault(h, []).append(p),
        )
        self.oracle = self.session.oracle

    def send(self, host: int, msg: object) -> None:
        self.oracle.on_command(keys.host_cmd(RUN, host), codec.encode(msg), host)

    def join(self, host: int, rid: int) -> m.Welcome | m.JoinRefused:
        self.send(host, m.Join(rid, RUN, 9))
        answer = codec.decode(self.to_host[host].pop())
        assert isinstance(answer, (m.Welcome, m.JoinRefused))
        return answer


def test_a_host_cannot_join_or_command_another_hosts_robot() -> None:
    d = HostDriver({0: [0], 1: [1]})
    refused = d.join(1, 0)
    assert isinstance(refused, m.JoinRefused) and refused.code == "not_yours"
    welcome = d.join(0, 0)
    assert isinstance(welcome, m.Welcome)
    # Host 1 even knows robot 0's nonce (it could have sniffed it without access control):
    # still refused, because the command did not come from robot 0's host.
    d.send(1, m.Command(0, 0, m.FollowBoundary(), RUN, welcome.nonce))
    assert _applied(d, 0) == 0
    assert d.oracle.stats.refused_foreign == 2
    d.send(0, m.Command(0, 0, m.FollowBoundary(), RUN, welcome.nonce))
    assert _applied(d, 0) == 1


def test_without_a_plan_the_first_host_to_join_owns_the_robot() -> None:
    d = HostDriver(None)
    assert isinstance(d.join(3, 1), m.Welcome)
    assert d.oracle.hosts is not None and d.oracle.hosts.owner(1) == 3
    refused = d.join(4, 1)
    assert isinstance(refused, m.JoinRefused) and refused.code == "not_yours"
    assert d.oracle.stats.refused_foreign == 1


def test_a_plan_gives_no_robot_to_a_host_it_does_not_name() -> None:
    d = HostDriver({0: [0, 1]})
    refused = d.join(5, 1)
    assert isinstance(refused, m.JoinRefused) and refused.code == "not_yours"
    partial = HostDriver({0: [0]})  # a plan that leaves robot 1 to nobody
    assert isinstance(partial.join(0, 1), m.JoinRefused)
    d.send(5, m.Join(9, RUN, 1))  # no such robot: the host is told so
    answer = codec.decode(d.to_host[5].pop())
    assert isinstance(answer, m.JoinRefused) and answer.code == "no_robot"


def test_plans_are_checked() -> None:
    with pytest.raises(ValueError, match="robot 1"):
        HostTable({0: [0, 1], 1: [1]})


@settings(max_examples=200, deadline=None)
@given(
    run=st.sampled_from([RUN, "other", ""]),
    nonce_delta=st.integers(-3, 3),
    seq=st.integers(0, 5),
    robot=st.integers(0, 1),
)
def test_only_the_exact_session_is_ever_applied(
    run: str, nonce_delta: int, seq: int, robot: int
) -> None:
    d = Driver(robots=2)
    real = m.Command(robot, 0, m.FollowBoundary(), RUN, d.nonce[robot])
    forged = dataclasses.replace(real, run=run, nonce=max(0, d.nonce[robot] + nonce_delta), seq=seq)
    d.raw(robot, codec.encode(forged))
    exact = forged.run == RUN and forged.nonce == d.nonce[robot] and forged.seq == 0
    assert _applied(d, robot) == (1 if exact else 0)
