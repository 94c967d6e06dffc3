"""The live view's snapshot and publisher, driven through the oracle's wire (no transport).

Positions are checked against the map's coordinates by hand: two unit squares, robots walking
the first one's edges at speed 1, so a robot half-way along the edge (0,0)->(1,0) is at (0.5, 0).
"""

from __future__ import annotations

import asyncio
import json

import msgpack
import pytest

from circumnav.deploy.view_live import LiveFeed
from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.world.maps.model import Map
from circumnav.world.service.view import ViewPublisher
from circumnav.world.session import RunSettings, WorldSession
from circumnav.world.view_state import STATES, MessageLog, PathCursor, scene, snapshot

TWO_SQUARES = Map(obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)), ((3, 0), (4, 0), (4, 1), (3, 1))))
RUN = "v"


class Driver:
    def __init__(self, robots: int = 2):
        self.session = WorldSession(
            TWO_SQUARES, RunSettings(robots=robots, run_id=RUN), send=lambda _r, _p: None
        )
        self.seq = dict.fromkeys(range(robots), -1)

    def cmd(self, rid: int, action: m.Action) -> None:
        self.seq[rid] += 1
        payload = codec.encode(m.Command(rid, self.seq[rid], action))
        self.session.oracle.on_command(keys.robot_cmd(RUN, rid), payload)


def state(frame: dict, rid: int) -> str:
    return STATES[frame["robots"][rid][2]]


def xy(frame: dict, rid: int) -> tuple[float, float]:
    x, y = frame["robots"][rid][:2]
    return x, y


def test_a_robot_on_its_move_is_interpolated_and_the_others_stand_at_their_vertex() -> None:
    d = Driver()
    d.cmd(0, m.FollowBoundary())  # (0,0) -> (1,0), due at t = 1
    d.cmd(1, m.Observe())  # released at once: robot 1 computes again, the barrier holds
    f = snapshot(d.session, 0.25)
    assert xy(f, 0) == pytest.approx((0.25, 0.0))
    assert state(f, 0) == "boundary"
    assert xy(f, 1) == pytest.approx((0.0, 0.0))
    assert state(f, 1) == "computing"
    assert f["moving"] == 1
    d.cmd(1, m.Wait(timeout=10.0))  # the barrier completes: robot 0 arrives at t = 1
    after = snapshot(d.session, 1.0)
    assert xy(after, 0) == pytest.approx((1.0, 0.0))
    assert state(after, 0) == "computing"
    assert state(after, 1) == "waiting"
    # Asked about an earlier moment, a robot already released is put back along its move.
    early = snapshot(d.session, 0.5)
    assert xy(early, 0) == pytest.approx((0.5, 0.0))
    assert early["moving"] == 1


def test_markers_finish_and_the_circumnavigation_show() -> None:
    d = Driver(robots=1)
    d.cmd(0, m.PlaceMarker("start"))
    f = snapshot(d.session, 0.0)
    start = d.session.env.start_vertex
    assert f["markers"] == [[start, 0, 0]]
    for _ in range(4):
        d.cmd(0, m.FollowBoundary())
    f = snapshot(d.session, 4.0)
    assert f["circumnavigated"] == [0]
    assert snapshot(d.session, 3.5)["circumnavigated"] == []  # done at t = 4, not before
    d.cmd(0, m.Finish())
    assert state(snapshot(d.session, 4.0), 0) == "finished"


def test_the_path_cursor_hands_out_each_arrival_once_and_only_up_to_t() -> None:
    d = Driver(robots=1)
    cursor = PathCursor()
    got: list = []
    for k in range(4):
        d.cmd(0, m.FollowBoundary())
        for rid, first, flat in cursor.take(d.session.core.robots, float(k) + 0.5):
            assert rid == 0 and first == len(got) // 2
            got += flat
    path = d.session.core.robots[0].path
    # Arrival at t = 4 is later than the last t asked (3.5): not handed out yet.
    assert got == [x for when, v in path[:-1] for x in (when, v)]
    cursor.reset()
    (whole,) = cursor.take(d.session.core.robots, 10.0)
    assert whole[1] == 0 and whole[2] == [x for when, v in path for x in (when, v)]


def test_the_message_log_keeps_the_audience_and_labels_teams_by_their_lowest_id() -> None:
    d = Driver(robots=3)
    log = d.session.core.radio = MessageLog(d.session.core.radio)
    d.cmd(0, m.FollowBoundary())  # robot 0 leaves: robots 1 and 2 stay at the start
    d.cmd(2, m.Send(b"hi"))
    d.cmd(1, m.Wait(timeout=5.0))
    assert log.count == 1
    (entry,) = log.since(0)
    assert entry[1] == 2 and entry[3] == [1]
    assert log.team == {1: 1, 2: 1}
    f = snapshot(d.session, 0.0, messages=log)
    assert [r[3] for r in f["robots"]] == [0, 1, 1]
    assert f["messages"] == [entry]
    assert snapshot(d.session, 0.0, messages=log, messages_seen=log.count)["messages"] == []


def test_the_scene_has_every_vertex_and_polygon_in_walking_order() -> None:
    env = WorldSession(TWO_SQUARES, RunSettings(robots=1), send=lambda _r, _p: None).env
    sc = scene(env, 1)
    xy = sc["vertices"]
    assert len(xy) == 2 * env.n_vertices
    for obstacle, ids in sc["polygons"]:
        assert ids == list(env.obstacle_vertices(obstacle))
        for a, b in zip(ids, ids[1:] + ids[:1], strict=True):
            assert env.next_vertex(a) == b
    assert sc["bounds"] == [0.0, 0.0, 4.0, 1.0]


def test_the_launcher_feed_rebuilds_paths_and_asks_for_a_keyframe_after_a_lost_frame() -> None:
    d = Driver(robots=1)
    frames: list[bytes] = []
    pub = ViewPublisher(d.session, RUN, lambda key, p: frames.append(p), rate=10)
    asked: list[int] = []
    feed = LiveFeed(lambda: asked.append(1))
    for k in range(6):
        d.cmd(0, m.FollowBoundary())
        pub.publish()
        if k != 2:  # frame 2 is lost on the way
            feed.on_payload(pub.key, frames[-1])
        if k == 3:
            assert asked, "a gap in the sequence must ask for a keyframe"
            pub.request_keyframe()
    first = msgpack.unpackb(frames[0], raw=False)
    assert first["key"] and first["scene"]["robots"] == 1
    assert not msgpack.unpackb(frames[1], raw=False)["key"]
    assert msgpack.unpackb(frames[4], raw=False)["key"]  # the one asked for
    path = d.session.core.robots[0].path
    t = d.session.clock.now()
    expected = [x for when, v in path if when <= t for x in (when, v)]
    assert feed.paths[0] == expected
    feed.on_payload(pub.key, b"\x00garbage")  # ignored
    feed.on_payload(pub.key, msgpack.packb({"type": "frame"}))
    assert feed.paths[0] == expected


def test_a_view_rate_must_be_positive() -> None:
    d = Driver(robots=1)
    with pytest.raises(ValueError):
        ViewPublisher(d.session, RUN, lambda k, p: None, rate=0)


class SlowPage:
    """A page whose socket takes each message only when the test lets it."""

    def __init__(self) -> None:
        self.got: list[dict] = []
        self.gate = asyncio.Event()
        self.commands: asyncio.Queue = asyncio.Queue()

    async def send(self, message: dict | str) -> None:
        await self.gate.wait()
        self.gate.clear()
        self.got.append(message if isinstance(message, dict) else json.loads(message))


async def test_a_slow_page_gets_the_newest_frame_and_every_path_entry_but_not_every_frame() -> None:
    d = Driver(robots=1)
    frames: list[bytes] = []
    pub = ViewPublisher(d.session, RUN, lambda key, p: frames.append(p), rate=10)
    feed = LiveFeed(lambda: None)
    d.cmd(0, m.FollowBoundary())
    pub.publish()
    feed.on_payload(pub.key, frames[-1])
    page = SlowPage()
    task = asyncio.create_task(feed.serve(page))  # type: ignore[arg-type]
    await asyncio.sleep(0)
    page.gate.set()  # the hello goes out
    await asyncio.sleep(0.01)
    for _ in range(5):  # five frames while the page's socket is full
        d.cmd(0, m.FollowBoundary())
        pub.publish()
        feed.on_payload(pub.key, frames[-1])
        await asyncio.sleep(0)
    for _ in range(3):
        page.gate.set()
        await asyncio.sleep(0.01)
    feed.finish()
    for _ in range(3):
        page.gate.set()
        await asyncio.sleep(0.01)
    await asyncio.wait_for(task, 1.0)
    kinds = [g["type"] for g in page.got]
    assert kinds[0] == "hello" and kinds[-1] == "end"
    sent = [g for g in page.got if g["type"] == "frame"]
    assert len(sent) < 6, "frames that came while the page was busy must be dropped"
    assert sent[-1]["seq"] == 5, "the page gets the newest frame"
    path: list = []
    for _rid, _first, flat in page.got[0]["paths"]:
        path = list(flat)
    for f in sent:
        for _rid, first, flat in f["paths"]:
            del path[2 * first :]
            path += flat
    assert (
        path
        == feed.paths[0]
        == [
            x
            for when, v in d.session.core.robots[0].path
            if when <= d.session.clock.now()
            for x in (when, v)
        ]
    )
