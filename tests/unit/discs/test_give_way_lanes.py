"""Giving way in a crowd (world/motion/disc/give_way.py, field.py), against independent checks.

* A standing body whose own side is blocked keeps stepping across the mover's way until it is
  out of it (choosing its side afresh each step it went back and forth on the spot, and the
  mover jammed behind it). "Out of the way" is checked by the distance from its centre to the
  mover's straight way, computed here, not by :func:`blockers`.
* A rest slot keeps a pitch from the lanes other robots will walk out by (their walks back to
  their stations), checked with shapely's distance, not the field's own test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from circumnav.world.geometry.cspace.environment import build_disc_environment
from circumnav.world.maps.generators import generate
from circumnav.world.motion.disc.bodies import Body
from circumnav.world.motion.disc.field import NoRoom, SlotField
from circumnav.world.motion.disc.give_way import BLOCKS, sidestep
from circumnav.world.motion.disc.walls import Walls

R = 0.3
STEP = 0.1
ENV = build_disc_environment(generate("grid", obstacles=9, seed=1), R)
WALLS = Walls(ENV.layout)
# An open stretch below the grid (its squares and diamonds lie in y >= -1).
Y0 = -6.0


def _off_way(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    return float(LineString([a, b]).distance(Point(p)))


@given(
    st.floats(-0.3, 0.3),  # where along the way the body stands
    st.floats(0.0, 0.3),  # its lateral offset (its own side: +y)
    st.floats(0.42, 0.58),  # how far its own-side step would come to the body blocking it
    st.floats(-1.0, 1.0),  # where that body sits along the way, relative to it (x)
)
@settings(max_examples=300, deadline=None)
def test_a_body_whose_own_side_is_blocked_crosses_the_way_and_clears_it(along, lateral, gap, dx):
    start, way = (-1.5, Y0), (1.5, Y0)
    body = Body(1, along, Y0 + lateral)
    # The blocker: just too near the body's own-side step, and a diameter from the body itself.
    step_to = (along, Y0 + lateral + STEP)
    dx = dx * gap
    blocker = (step_to[0] + dx, step_to[1] + math.sqrt(max(gap * gap - dx * dx, 0.0)))
    if math.dist(blocker, body.pos) < 2 * R:
        return
    seen = []
    for _ in range(40):
        if _off_way(body.pos, start, way) >= BLOCKS * R:
            break
        p = sidestep(body, start, way, STEP, [blocker], R, WALLS)
        assert p is not None
        seen.append(p)
        body.x, body.y = p
    assert _off_way(body.pos, start, way) >= BLOCKS * R, f"still in the way after {seen[-4:]}"
    assert math.dist(body.pos, blocker) >= 2 * R * (1 - 1e-9)


FIELD = SlotField(ENV.layout, R, R, 8)


@given(
    st.lists(
        st.tuples(st.floats(-5.0, -1.5), st.floats(-5.0, -1.5), st.floats(-5.0, -1.5)),
        min_size=1,
        max_size=4,
    )
)
@settings(max_examples=60, deadline=None)
def test_a_rest_slot_keeps_a_pitch_from_the_lanes_of_others(walks):
    v = ENV.start_vertex
    station = ENV.position(v)
    q = ENV.layout.points[ENV.touched_vertex(v)]
    n = np.array(station) - np.array(q, dtype=float)
    normal = tuple(n / np.linalg.norm(n))
    lines = [[station, (x0, y0), (x1, y0)] for x0, y0, x1 in walks]
    a = np.array([p for line in lines for p in line[:-1]], dtype=float)
    b = np.array([p for line in lines for p in line[1:]], dtype=float)
    try:
        slot, _ = FIELD.find_slot(station, normal, [], lanes=(a, b))
    except NoRoom:
        return
    pitch = 2 * R + FIELD.gap
    for line in lines:
        assert LineString(line).distance(Point(slot)) >= pitch * (1 - 1e-9)


def test_every_start_slot_sees_the_station_and_every_other_slot() -> None:
    """The team hears its scout (at the station) and each other by line of sight: the start
    formation keeps them all in sight (checked with shapely against the raw obstacles)."""
    from shapely.geometry import Polygon

    from circumnav.world.motion.disc.motion import DiscMotion

    m = generate("grid", obstacles=81, seed=0)
    env = build_disc_environment(m, R)
    mo = DiscMotion(env, robots=50, max_speed=1.0, control_step=0.1, seed=0)
    station, _ = mo._station(env.start_vertex)
    solids = [Polygon(o) for o in m.obstacles]
    pts = [station, *(b.pos for b in mo.bodies.values())]
    for i, a in enumerate(pts):
        for b in pts[i + 1 :]:
            line = LineString([a, b])
            assert not any(line.crosses(s) or line.within(s) for s in solids), (a, b)


def test_a_body_pushed_past_the_start_of_its_segment_is_not_put_on_it() -> None:
    """On the segment's line but behind its start, a body is off its path (pursuit brings it
    back, at its speed); put on the path there, it jumped to the start at the next step."""
    from circumnav.world.geometry.cspace.curves import Segment
    from circumnav.world.motion.disc.legs import Leg
    from circumnav.world.motion.disc.stepper import Stepper

    seg = Segment((1.0, 0.0), (3.0, 0.0))
    for x, want in ((0.5, False), (1.0, True), (2.0, True), (3.5, False)):
        b = Body(0, x, 0.0, legs=[Leg(seg, True)], moving=True, on_path=False)
        Stepper._on_line(b)
        assert b.on_path is want, x
        if want:
            assert seg.point_at(b.s) == (x, 0.0)


@given(st.integers(5, 9), st.floats(0.0, 1.0), st.floats(0.62, 0.8))
@settings(max_examples=40, deadline=None)
def test_a_walk_to_a_slot_may_pass_robots_that_step_aside(n, turn, ring):
    """A ring of robots waiting their turn round the station shuts the station in for a walk
    planned round them; planned through them (they step aside), a slot is found, and it keeps
    a pitch from every one of them (checked with plain distances)."""
    v = ENV.start_vertex
    station = ENV.position(v)
    q = ENV.layout.points[ENV.touched_vertex(v)]
    nrm = np.array(station) - np.array(q, dtype=float)
    normal = tuple(nrm / np.linalg.norm(nrm))
    ringed = [
        (
            station[0] + ring * math.cos(2 * math.pi * (k + turn) / n),
            station[1] + ring * math.sin(2 * math.pi * (k + turn) / n),
        )
        for k in range(n)
    ]
    ringed = [p for p in ringed if float(WALLS.clearance(np.array([p]))[0]) >= R]
    slot, walk = FIELD.find_slot(station, normal, [], through=ringed)
    pitch = 2 * R + FIELD.gap
    assert all(math.dist(slot, p) >= pitch * (1 - 1e-9) for p in ringed)
    assert walk[-1] == slot


def test_a_search_for_sight_of_a_team_round_a_corner_gives_up_within_its_budget():
    """Mates on two sides of an obstacle cannot all be seen from one spot: the search for a
    slot in sight of all of them ends within its budget (the oracle then settles for sight of
    the station; searched to the end, 38 such searches took 170 s of a 5-robot run)."""
    import re

    from circumnav.world.motion.disc.field import TEAM_SIGHT_VISITS

    v = ENV.start_vertex
    station = ENV.position(v)
    q = np.array(ENV.layout.points[ENV.touched_vertex(v)], dtype=float)
    nrm = np.array(station) - q
    normal = tuple(nrm / np.linalg.norm(nrm))
    # Beside the start square's right side and above its top (it spans -1..1): a spot that
    # sees both lies up and to the right, where the square hides the station on its left.
    far = [(2.0, 0.0), (0.0, 2.0)]
    see = np.array([station, *far], dtype=float)
    with pytest.raises(NoRoom) as e:
        FIELD.find_slot(station, normal, [], see=see, budget=TEAM_SIGHT_VISITS)
    visits = int(re.search(r"within (\d+) cells", str(e.value)).group(1))
    assert visits <= TEAM_SIGHT_VISITS
