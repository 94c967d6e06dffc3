"""The line-of-sight radio (world/radio/line_of_sight.py): who hears (against an independent
clear-line test, tests/helpers/sight_reference.py), the range, relays through discs (against
shapely distances), moving points, radio faults over it, and the settings that pick it."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.world.clock.scheduler import Scheduler
from circumnav.world.faults import FaultPlan, RadioFaults
from circumnav.world.geometry.layout import build_layout
from circumnav.world.geometry.visibility import free_region
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.radio.faulty import FaultyRadio
from circumnav.world.radio.line_of_sight import LineOfSightRadio
from circumnav.world.robots import Phase, RobotState
from circumnav.world.session import WorldSession
from circumnav.world.settings import RunSettings, radio_problem
from tests.helpers.sight_reference import ReferenceSight

Pt = tuple[float, float]
TWO_SQUARES = Map(obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)), ((3, 0), (4, 0), (4, 1), (3, 1))))


class FakeWorld:
    """Robots standing at given points (the radio's view of a world), and what it delivers."""

    def __init__(self, points: dict[int, Pt]):
        self.points = dict(points)
        self.robots = {i: RobotState(id=i, vertex=0) for i in points}
        self.at_vertex: dict[int, set[int]] = {}
        self.delivered: list[tuple[int, m.Delivered, float]] = []

    def position(self, robot: RobotState, t: float) -> Pt:
        return self.points[robot.id]

    def deliver(self, rid: int, message: m.Delivered, t: float) -> None:
        self.delivered.append((rid, message, t))

    def lose(self, rid: int, message: m.Delivered) -> None:
        pass

    def report_fault(self, robot: int, record: dict[str, Any], t: float) -> None:
        pass


def radio_for(world: FakeWorld, m_: Map, **kw: Any) -> LineOfSightRadio:
    return LineOfSightRadio(build_layout(m_.obstacles, m_.boundary), world.position, **kw)


# --- who hears ---------------------------------------------------------------------------------


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from([("grid", 9), ("random", 6), ("room", 3), ("courtyard", None)]),
    map_seed=st.integers(0, 30),
    seed=st.integers(0, 2**32 - 1),
    comm_range=st.one_of(st.none(), st.floats(1.0, 30.0)),
)
def test_audience_is_every_clear_line_within_range(
    kind: tuple[str, int | None], map_seed: int, seed: int, comm_range: float | None
) -> None:
    name, n = kind
    m_ = generate(name, obstacles=n, seed=map_seed) if n else generate(name, seed=map_seed)
    lay = build_layout(m_.obstacles, m_.boundary)
    free = free_region(lay)
    rng = np.random.default_rng(seed)
    minx, miny, maxx, maxy = free.bounds
    pts: list[Pt] = []
    while len(pts) < 30:
        if rng.random() < 0.4:  # at vertices: grazes and shared vertices on purpose
            x, y = lay.points[rng.integers(lay.n_vertices)]
            pts.append((float(x), float(y)))
            continue
        p = (float(rng.uniform(minx, maxx)), float(rng.uniform(miny, maxy)))
        if free.covers(Point(p)):
            pts.append(p)
    world = FakeWorld(dict(enumerate(pts)))
    radio = radio_for(world, m_, comm_range=comm_range)
    ref = ReferenceSight(m_.obstacles, m_.boundary)
    for s in rng.choice(len(pts), size=5, replace=False).tolist():
        got = list(radio.audience(world.robots[s], world))
        want = [
            r
            for r in range(len(pts))
            if r != s
            and ref.clear(pts[s], pts[r])
            and (comm_range is None or math.dist(pts[s], pts[r]) <= comm_range)
        ]
        assert got == want, (name, map_seed, s)
        for r in range(len(pts)):
            if r != s:
                assert radio.hears(world, radio.place(world.robots[s]), r, 0.0) == (r in want)


def test_addressed_messages_test_only_their_addressees() -> None:
    world = FakeWorld(
        {0: (-1.0, 0.5), 1: (-1.0, 3.0), 2: (2.0, 0.5), 3: (-2.0, 0.5), 4: (-3.0, 0.5)}
    )
    world.robots[3].phase = Phase.CRASHED
    radio = radio_for(world, TWO_SQUARES)
    tested: list[int] = []
    position = world.position

    def spy(robot: RobotState, t: float) -> Pt:
        tested.append(robot.id)
        return position(robot, t)

    radio._position = spy  # the radio asks where robots are only for the lines it tests
    assert list(radio.audience(world.robots[0], world, among=[2, 1, 0, 3, 99])) == [1]
    assert sorted(set(tested)) == [0, 1, 2]
    tested.clear()
    assert list(radio.audience(world.robots[0], world)) == [1, 4]  # 2: behind the square
    assert sorted(set(tested)) == [0, 1, 2, 4]


def test_range_is_closed_and_measured_between_centres() -> None:
    world = FakeWorld({0: (-1.0, 3.0), 1: (2.0, 3.0), 2: (float(np.nextafter(2.0, 3.0)), 3.0)})
    radio = radio_for(world, TWO_SQUARES, comm_range=3.0)
    assert list(radio.audience(world.robots[0], world)) == [1]
    unbounded = radio_for(world, TWO_SQUARES)
    assert list(unbounded.audience(world.robots[0], world)) == [1, 2]


def test_finished_and_crashed_robots_do_not_hear() -> None:
    world = FakeWorld({0: (-1.0, 3.0), 1: (2.0, 3.0), 2: (5.0, 3.0), 3: (6.0, 3.0)})
    world.robots[1].phase = Phase.FINISHED
    world.robots[2].phase = Phase.CRASHED
    world.robots[3].moving = True  # moving robots do
    radio = radio_for(world, TWO_SQUARES)
    assert list(radio.audience(world.robots[0], world)) == [3]
    assert not radio.hears(world, (-1.0, 3.0), 1, 0.0)


# --- relays -------------------------------------------------------------------------------------


def test_discs_on_the_line_relay_and_are_counted() -> None:
    world = FakeWorld(
        {
            0: (-5.0, 3.0),  # sender
            1: (9.0, 3.0),  # addressee, behind two discs
            2: (-2.0, 3.2),  # on the line (0.2 off)
            3: (4.0, 2.6),  # on the line (0.4 off)
            4: (1.0, 3.5),  # tangent to the line: does not occlude
            5: (2.0, 5.0),  # off the line
        }
    )
    radio = radio_for(world, Map(obstacles=()), robot_radius=0.5)
    heard = list(radio.audience(world.robots[0], world))
    assert heard == [1, 2, 3, 4, 5]  # bodies never block: they relay
    msg = m.Delivered(0, b"x")
    radio.transmit(world, world.robots[0], 1, msg, 0.0)
    assert (radio.relays, radio.relayed) == (2, 1)
    radio.transmit(world, world.robots[0], 5, msg, 0.0)  # a clear line: no relay
    assert (radio.relays, radio.relayed) == (2, 1)
    assert [d[0] for d in world.delivered] == [1, 5]
    points = radio_for(world, Map(obstacles=()))  # points have no body
    points.audience(world.robots[0], world)
    points.transmit(world, world.robots[0], 1, msg, 0.0)
    assert (points.relays, points.relayed) == (0, 0)


def test_an_obstacle_still_blocks_a_relayed_line() -> None:
    world = FakeWorld({0: (-1.0, 0.5), 1: (5.0, 0.5), 2: (2.0, 0.5)})
    radio = radio_for(world, TWO_SQUARES, robot_radius=0.3)
    assert list(radio.audience(world.robots[2], world)) == []  # squares on both sides
    assert list(radio.audience(world.robots[0], world)) == []


@settings(max_examples=60, deadline=None)
@given(
    pts=st.lists(
        st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=3, max_size=25, unique=True
    ),
    radius=st.floats(0.05, 3.0),
)
def test_relay_counts_agree_with_shapely(pts: list[Pt], radius: float) -> None:
    # Bodies do not overlap (the disc motion enforces it), so neither do the scene's: a disc
    # closer than 2R to an earlier one is left out (hypothesis had found three discs within
    # 1e-208 of each other, a scene no run can make, on which the relay count is moot).
    apart: list[Pt] = []
    for p in pts:
        if all(math.dist(p, q) >= 2 * radius for q in apart):
            apart.append(p)
    assume(len(apart) >= 3)
    pts = apart
    world = FakeWorld(dict(enumerate(pts)))
    radio = radio_for(world, Map(obstacles=()), robot_radius=radius)
    heard = list(radio.audience(world.robots[0], world))
    assert heard == list(range(1, len(pts)))
    for r in heard:
        before = radio.relays
        radio.transmit(world, world.robots[0], r, m.Delivered(0, b""), 0.0)
        line = LineString([pts[0], pts[r]])
        want = sum(
            1 for k in range(1, len(pts)) if k != r and line.distance(Point(pts[k])) < radius
        )
        # A disc whose distance is within rounding of the radius may go either way.
        near = sum(
            1
            for k in range(1, len(pts))
            if k != r and abs(line.distance(Point(pts[k])) - radius) < 1e-9
        )
        assert abs(radio.relays - before - want) <= near


# --- in a world: moving points, radio faults ----------------------------------------------------

RUN = "t"
NONCE = 77


class Driver:
    """Feeds commands to an oracle on two squares with the line-of-sight radio."""

    def __init__(
        self, robots: int, plan: FaultPlan | None = None, map_: Map = TWO_SQUARES, **kw: Any
    ):
        self.sent: dict[int, list[m.Reply]] = {i: [] for i in range(robots)}
        self.faults: list[dict[str, Any]] = []
        self.session = WorldSession(
            map_,
            RunSettings(robots=robots, run_id=RUN, seed=5, radio="line-of-sight", **kw),
            send=lambda rid, p: self.sent[rid].append(codec.decode(p, m.Reply)),
            recorder=self,
            faults=plan,
        )
        self.seq = dict.fromkeys(range(robots), -1)
        for rid in range(robots):  # the sessions (joining is tested in test_oracle_wire)
            self.session.oracle.admit(rid, NONCE)
            self.cmd(rid, m.Observe())

    def record(self, kind: str, key: str, payload: bytes, vtime: float, wall: Any = None) -> None:
        if kind == "fault":
            self.faults.append(msgpack.unpackb(payload))

    def cmd(self, rid: int, action: m.Action) -> None:
        self.seq[rid] += 1
        payload = codec.encode(m.Command(rid, self.seq[rid], action, RUN, NONCE))
        self.session.oracle.on_command(keys.robot_cmd(RUN, rid), payload)

    def last(self, rid: int) -> m.Reply:
        return self.sent[rid][-1]


def test_a_point_walking_an_edge_hears_along_it() -> None:
    d = Driver(3)
    d.cmd(0, m.FollowBoundary())  # (0, 0) -> (1, 0), there at t = 1
    d.cmd(1, m.FollowBoundary())
    d.cmd(2, m.Wait(10.0))  # robot 2 stays at (0, 0)
    d.cmd(1, m.FollowBoundary())  # (1, 0) -> (1, 1) during [1, 2]
    d.cmd(0, m.Wait(0.5))
    core = d.session.core
    assert core.robots[0].local_time == 1.5
    assert core.robots[1].moving
    assert core.motion.position(core.robots[1], 1.5) == (1.0, 0.5)
    d.cmd(0, m.Send(b"hi"))  # at t = 1.5 from (1, 0): along both edges
    assert d.last(2).result == m.Messages((m.Delivered(0, b"hi"),))
    assert d.last(2).time == 1.5
    d.cmd(0, m.Wait(10.0))
    d.cmd(2, m.Wait(10.0))
    assert d.last(1).time == 2.0  # arrived at (1, 1)
    d.cmd(1, m.Wait(1.0))  # the message waited in its inbox
    assert d.last(1).result == m.Messages((m.Delivered(0, b"hi"),))


def test_a_point_walking_a_tilted_edge_hears_all_along_it() -> None:
    """Interpolated positions on a tilted edge are off its line by rounding, on either side;
    the radio knows the edge, so the walker hears every message from the edge's start."""
    tilted = Map(obstacles=(((0.0, 0.0), (3.0, 1.0), (2.0, 4.0)),))
    d = Driver(2, map_=tilted)
    d.cmd(1, m.FollowBoundary())  # (0, 0) -> (3, 1) during [0, sqrt(10)]
    for k in range(45):  # sends at 0.07, 0.14, ..., 3.15 < sqrt(10)
        d.cmd(0, m.Wait(0.07))
        assert d.last(0).time < math.sqrt(10.0) and d.session.core.robots[1].moving, k
        d.cmd(0, m.Send(b"x"))
    d.cmd(0, m.Wait(10.0))
    d.cmd(1, m.Wait(1.0))
    got = d.last(1).result
    assert isinstance(got, m.Messages) and len(got.messages) == 45


def test_moving_points_are_heard_where_they_are() -> None:
    d = Driver(2)
    d.cmd(1, m.FollowBoundary())  # (0, 0) -> (1, 0) during [0, 1]
    d.cmd(0, m.Wait(0.5))
    radio = d.session.radio
    assert isinstance(radio, LineOfSightRadio)
    core = d.session.core
    sender = core.robots[0]
    assert sender.local_time == 0.5
    assert core.motion.position(core.robots[1], 0.5) == (0.5, 0.0)
    assert list(radio.audience(sender, core)) == [1]
    assert radio.hears(core, (0.5, 0.5), 1, 0.5) is False  # from inside the square: no
    assert radio.hears(core, (0.5, -2.0), 1, 0.5) is True  # from below: yes


def test_radio_loss_over_line_of_sight() -> None:
    d = Driver(2, FaultPlan(radio_loss=1.0))
    d.cmd(0, m.Send(b"hi"))
    d.cmd(1, m.Wait(5.0))
    d.cmd(0, m.Wait(10.0))
    assert d.last(1).result == m.Messages((), timed_out=True)
    assert d.session.core.counters.dropped == 1
    assert d.faults == [{"fault": "radio-loss", "sender": 0, "to": 1}]


def test_a_delayed_message_needs_the_line_when_it_arrives() -> None:
    plan = FaultPlan(radio_delay=2.5, delay_distribution="fixed")
    # Robot 1 walks to (1, 0): it left the sender's vertex, but the line along the edge is
    # still clear at t = 2.5, so the message arrives (the rendezvous radio would lose it).
    d = Driver(2, plan)
    d.cmd(0, m.Send(b"hi"))
    d.cmd(1, m.FollowBoundary())
    d.cmd(0, m.Wait(10.0))
    d.cmd(1, m.Wait(10.0))
    assert d.last(1).result == m.Messages((m.Delivered(0, b"hi"),))
    assert d.last(1).time == pytest.approx(2.5)
    # Robot 1 walks on to (1, 1), behind the square's corner seen from (0, 0): lost late.
    d = Driver(2, plan)
    d.cmd(0, m.Send(b"hi"))
    d.cmd(1, m.FollowBoundary())
    d.cmd(0, m.Wait(10.0))
    d.cmd(1, m.FollowBoundary())
    d.cmd(1, m.Wait(5.0))
    counts = d.session.fault_log.radio.counts  # type: ignore[union-attr]
    assert counts.late == 1 and counts.delivered == 0
    assert any(f["fault"] == "radio-late" for f in d.faults)


def test_the_fault_decorator_asks_for_the_line_at_arrival_time() -> None:
    """A delayed message is heard only if the line is clear *when it arrives*: robot 1 is in
    sight when the message is sent and behind the first square when it arrives."""

    class Moving(FakeWorld):
        lost: list[int]

        def position(self, robot: RobotState, t: float) -> Pt:
            if robot.id == 1:
                return (-1.0, 3.0) if t < 2.0 else (2.0, 0.5)
            return self.points[robot.id]

        def lose(self, rid: int, message: m.Delivered) -> None:
            self.lost.append(rid)

    plan = FaultPlan(radio_delay=2.5, delay_distribution="fixed")
    for arrives_at, heard in ((1.5, True), (2.5, False)):
        world = Moving({0: (-1.0, 0.5), 1: (-1.0, 3.0)})
        world.lost = lost = []
        inner = radio_for(world, TWO_SQUARES)
        scheduler = Scheduler()
        faulty = FaultyRadio(
            inner, RadioFaults(replace(plan, radio_delay=arrives_at), 0), scheduler
        )
        assert list(faulty.audience(world.robots[0], world)) == [1]
        faulty.transmit(world, world.robots[0], 1, m.Delivered(0, b"hi"), 0.0)
        assert world.delivered == [] and lost == []
        scheduler.run_world_events()
        assert [(r, t) for r, _, t in world.delivered] == ([(1, arrives_at)] if heard else [])
        assert lost == ([] if heard else [1])


def test_the_live_views_message_log_decorates_line_of_sight() -> None:
    from circumnav.world.view_state import MessageLog

    d = Driver(3)
    log = d.session.core.radio = MessageLog(d.session.core.radio)
    d.cmd(0, m.FollowBoundary())  # robot 0 walks to (1, 0): still in sight along the edge
    d.cmd(2, m.Send(b"hi"))
    d.cmd(1, m.Wait(timeout=5.0))  # the barrier: now the commands apply
    (entry,) = log.since(0)
    assert entry[1] == 2 and entry[3] == [0, 1]
    assert d.session.metrics()["radio"]["kind"] == "line-of-sight"


# --- settings -----------------------------------------------------------------------------------


def test_the_default_radio_follows_the_body() -> None:
    assert RunSettings().radio_kind == "rendezvous"
    assert RunSettings(robot_radius=0.3).radio_kind == "line-of-sight"
    assert RunSettings(robot_radius=0.3, radio="rendezvous").radio_kind == "rendezvous"
    assert RunSettings(radio="line-of-sight").radio_kind == "line-of-sight"


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"radio": "wifi"}, "radio must be one of"),
        ({"radio": "line-of-sight", "comm_range": -1.0}, "comm_range must be a positive"),
        ({"radio": "line-of-sight", "comm_range": float("nan")}, "comm_range must be a positive"),
        ({"radio": "line-of-sight", "comm_range": 0.0}, "comm_range must be a positive"),
        ({"comm_range": 5.0}, "setting of the line-of-sight radio"),
        ({"radio": "rendezvous", "comm_range": 5.0}, "setting of the line-of-sight radio"),
    ],
)
def test_bad_radio_settings_are_named(kw: dict[str, Any], needle: str) -> None:
    problem = radio_problem(RunSettings(**kw))
    assert problem is not None and needle in problem
    with pytest.raises(ValueError, match=needle):
        WorldSession(TWO_SQUARES, RunSettings(**kw), send=lambda r, p: None)


def test_good_radio_settings_pass() -> None:
    assert radio_problem(RunSettings(radio="line-of-sight", comm_range=4.0)) is None
    assert radio_problem(RunSettings(robot_radius=0.2, comm_range=4.0)) is None
    assert radio_problem(RunSettings()) is None
