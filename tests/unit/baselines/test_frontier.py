"""The frontier baseline: its coverage on maps without narrow gaps, drives that never cross an
obstacle, a lookahead that changes nothing, the range radio, and its grid's sharing."""

from __future__ import annotations

import math

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.agents.strategies.frontier.grid import FREE, OCCUPIED, OccupancyGrid
from circumnav.deploy.baselines import check_params
from circumnav.deploy.sim import simulate
from circumnav.protocol import messages as m
from circumnav.protocol.errors import ScenarioError
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.motion.places import Places, ReachBound
from circumnav.world.radio.range import RangeRadio
from circumnav.world.robots import RobotState
from circumnav.world.session import RunSettings, WorldSession


@pytest.mark.parametrize(
    "kind,n,robots", [("grid", 16, 1), ("grid", 16, 4), ("room", 4, 3), ("random", 6, 3)]
)
def test_frontier_covers_maps_without_narrow_gaps(kind: str, n: int, robots: int) -> None:
    r = simulate(generate(kind, obstacles=n, seed=1), "frontier", robots, comm_range=8.0)
    assert r["complete"] and r["strategy_failures"] == 0
    assert r["coverage"] >= 0.99
    assert r["refused"] == 0


def test_the_lookahead_changes_nothing() -> None:
    grid = generate("grid", obstacles=25, seed=2)
    batched = simulate(grid, "frontier", 4, comm_range=2.0, targets=2)
    one_by_one = simulate(grid, "frontier", 4, comm_range=2.0, targets=2, lookahead=0.0)
    keys = ("cumulative_distance", "execution_time", "coverage", "messages", "actions")
    assert {k: batched[k] for k in keys} == {k: one_by_one[k] for k in keys}
    assert batched["target_search"] == one_by_one["target_search"]
    assert batched["batches"] <= one_by_one["batches"]


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0, 10), st.floats(-5, 5), st.floats(-5, 5)), min_size=1, max_size=12
    ),
    st.floats(0, 3),
    st.floats(0.5, 2),
)
def test_the_reach_bound_is_its_definition(
    events: list[tuple[float, float, float]], reach: float, speed: float
) -> None:
    events.sort()
    grid = Map(obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)),))
    from circumnav.world.geometry.environment import build_environment

    places = Places(build_environment(grid))
    ids = [places.add((x, y)) for _, x, y in events]
    times = np.array([t for t, _, _ in events])
    got = ReachBound(places, speed, reach).releasable(times, np.array(ids)).tolist()
    for j, (tj, xj, yj) in enumerate(events):
        blocked = any(
            ti < tj and ti + max(0.0, math.hypot(xi - xj, yi - yj) - reach) / speed <= tj - 1e-9
            for ti, xi, yi in events
        )
        near_edge = any(
            ti < tj and abs(ti + max(0.0, math.hypot(xi - xj, yi - yj) - reach) / speed - tj) < 1e-9
            for ti, xi, yi in events
        )
        if not near_edge:
            assert got[j] == (not blocked)
    assert got[0]


TWO = Map(
    obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)), ((3, 0), (4, 0), (4, 1), (3, 1))),
    boundary=((-1, -1), (6, -1), (6, 3), (-1, 3)),
)


def _drive(xs: tuple[float, ...], ys: tuple[float, ...]) -> m.Scan:
    sent: list[bytes] = []
    session = WorldSession(
        TWO,
        RunSettings(robots=1, run_id="t", robot_model="pose"),
        send=lambda _r, p: sent.append(p),
    )
    core = session.core
    core.apply(0, 0, m.Drive(xs, ys))
    (reply,) = core.complete([0])
    assert isinstance(reply.result, m.Scan)
    return reply.result


def test_a_drive_stops_before_a_segment_into_an_obstacle() -> None:
    # From the start (0, 0): down, right under both squares, then up through the second one.
    scan = _drive((0.0, 2.0, 2.5), (-0.5, -0.5, 0.5))
    assert scan.blocked is False
    assert (scan.x, scan.y) == (2.5, 0.5)
    scan = _drive((0.0, 3.5, 3.5), (-0.5, -0.5, 0.5))
    assert scan.blocked is True
    assert (scan.x, scan.y) == (3.5, -0.5)  # it did not enter the square
    assert scan.traveled == pytest.approx(0.5 + 3.5)


def test_a_scan_is_relative_to_the_start_and_sees_what_the_polygon_sees() -> None:
    scan = _drive((), ())
    assert (scan.x, scan.y) == (0.0, 0.0)  # the team frame's origin is the start point
    assert len(scan.ring_x) == len(scan.ring_y) == len(scan.solid) >= 3
    assert any(scan.solid) and not all(scan.solid)  # walls, and the shadow of the far square


class _World:
    def __init__(self, robots: dict[int, RobotState]):
        self.robots = robots
        self.at_vertex: dict[int, set[int]] = {}


def test_the_range_radio_reaches_exactly_the_robots_in_range() -> None:
    where = {0: (0.0, 0.0), 1: (3.0, 4.0), 2: (3.0, 4.01), 3: (1.0, 0.0)}
    robots = {i: RobotState(id=i, vertex=0) for i in where}
    radio = RangeRadio(lambda r, _t: where[r.id], comm_range=5.0)
    assert list(radio.audience(robots[0], _World(robots))) == [1, 3]  # 5.0 is in, 5.01 is not
    everyone = RangeRadio(lambda r, _t: where[r.id], comm_range=None)
    assert list(everyone.audience(robots[0], _World(robots))) == [1, 2, 3]


def test_grids_merge_aligned_and_refuse_what_is_malformed() -> None:
    a, b = OccupancyGrid(0.5), OccupancyGrid(0.5)
    b.ensure(20.0, 20.0, 25.0, 25.0)  # grown: another origin, the same lattice
    b.mark(21.0, 21.0, OCCUPIED)
    b.mark(-1.0, -1.0, FREE)
    assert a.merge(msgpack.unpackb(msgpack.packb(b.pack()), raw=False))
    i, j = a.index(21.0, 21.0)
    assert a.cells[i, j] == OCCUPIED and a.cells[a.index(-1.0, -1.0)] == FREE
    bad = b.pack()
    for broken in (
        {**bad, "c": 0.25},  # another cell size
        {**bad, "o": [0.1, 0.0]},  # off the lattice
        {**bad, "z": b"garbage"},
        {**bad, "s": [10**6, 10**6]},
        {"o": 1},
    ):
        assert not a.merge(broken)


@pytest.mark.parametrize(
    "params,message",
    [({"cell": -1}, "cell must be a positive number"), ({"speed": 2}, "unknown frontier")],
)
def test_bad_frontier_parameters_are_one_line_errors(params: dict, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        check_params("frontier", params)


def test_frontier_targets_are_found_only_in_view() -> None:
    r = simulate(TWO_WITH_TARGET, "frontier", 1, params={"max_legs": 1})
    # One leg from the start: the target behind the far square is not in view yet.
    assert r["targets_found"] == 0
    r = simulate(TWO_WITH_TARGET, "frontier", 1)
    assert r["targets_found"] == 1 and math.isfinite(r["time_all_targets"])


TWO_WITH_TARGET = Map(TWO.obstacles, TWO.boundary, targets=((5.5, 0.5),))


def test_the_team_spreads_out_instead_of_moving_as_a_convoy() -> None:
    """Robots that start together with one map choose the same frontier; with priorities by
    id they part (each travels its own distance) and the team finishes sooner than one."""
    grid = generate("grid", obstacles=16, seed=1)
    alone = simulate(grid, "frontier", 1, comm_range=8.0)
    team = simulate(grid, "frontier", 4, comm_range=8.0)
    distances = team["robot_distance"]
    assert len({round(d, 6) for d in distances}) == 4
    assert team["execution_time"] < 0.8 * alone["execution_time"]
    assert team["coverage"] >= 0.99
