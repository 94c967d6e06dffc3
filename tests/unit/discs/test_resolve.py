"""Non-penetration (world/motion/disc/resolve.py) against independent checks; sliding along
walls; standing robots stepping aside (give_way.py).

``swept_apart`` against dense sampling of the two straight motions; ``resolve`` on random
crowds: whatever the bodies propose, the settled positions keep a diameter between every pair
(that did not overlap at the start), every settled sweep keeps it too (sampled), and free moves
keep R from the walls.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from circumnav.world.geometry.layout import build_layout
from circumnav.world.maps.model import Map
from circumnav.world.motion.disc.bodies import Body
from circumnav.world.motion.disc.give_way import blockers, sidestep
from circumnav.world.motion.disc.resolve import Proposal, resolve, swept_apart
from circumnav.world.motion.disc.walls import Walls

coord = st.integers(-3_000_000, 3_000_000).map(lambda i: i / 1e6)
point = st.tuples(coord, coord)


def sampled_min(a0, a1, b0, b1, n=2001):
    s = np.linspace(0.0, 1.0, n)
    ax = a0[0] + s * (a1[0] - a0[0])
    ay = a0[1] + s * (a1[1] - a0[1])
    bx = b0[0] + s * (b1[0] - b0[0])
    by = b0[1] + s * (b1[1] - b0[1])
    return float(np.hypot(ax - bx, ay - by).min())


@given(point, point, point, point, st.floats(0.05, 2.0))
@settings(max_examples=400, deadline=None)
def test_swept_apart_matches_sampling(a0, a1, b0, b1, limit):
    start = math.hypot(a0[0] - b0[0], a0[1] - b0[1])
    want = min(limit, start)
    sampled = sampled_min(a0, a1, b0, b1)
    got = swept_apart(a0, a1, b0, b1, limit)
    # Sampling can only overestimate the true minimum, by at most the step's travel.
    step = (math.hypot(a1[0] - a0[0] - b1[0] + b0[0], a1[1] - a0[1] - b1[1] + b0[1])) / 2000
    if sampled < want * (1 - 1e-9) - step:
        assert not got
    if sampled > want * (1 + 1e-6) + step:
        assert got


def _walls() -> Walls:
    square = ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))
    m = Map(obstacles=(square,), start=(0, 0), name="one")
    return Walls(build_layout(m.obstacles, None))


WALLS = _walls()


@st.composite
def crowds(draw):
    r = draw(st.floats(0.05, 0.3))
    n = draw(st.integers(2, 7))
    pts: list[tuple[float, float]] = []
    for _ in range(60):
        if len(pts) == n:
            break
        p = draw(point)
        if max(abs(p[0]), abs(p[1])) < 0.5 + r:
            continue  # not inside the grown square
        if float(WALLS.clearance(np.array([p]))[0]) < r:
            continue
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) >= 2 * r for q in pts):
            pts.append(p)
    moves = [draw(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))) for _ in pts]
    return r, pts, moves


def _straight(p, d):
    return lambda f: (p[0] + f * d[0], p[1] + f * d[1])


@given(crowds(), st.booleans())
@settings(max_examples=300, deadline=None)
def test_settled_bodies_never_overlap_or_enter_walls(crowd, steered):
    """With ``steered`` the proposals carry their velocity, so moves into the walls slide."""
    r, pts, moves = crowd
    proposals = [
        Proposal(i, p, _straight(p, d), math.hypot(*d), True, d if steered else None)
        for i, (p, d) in enumerate(zip(pts, moves, strict=True))
    ]
    out = resolve(proposals, {}, r, WALLS)
    ends = [out[i][1] for i in range(len(pts))]
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            assert math.hypot(ends[i][0] - ends[j][0], ends[i][1] - ends[j][1]) >= 2 * r * (
                1 - 1e-6
            )
            assert sampled_min(pts[i], ends[i], pts[j], ends[j]) >= 2 * r * (1 - 1e-6) - 1e-3
        seg = np.linspace(0, 1, 200)[:, None]
        path = np.array(pts[i]) + seg * (np.array(ends[i]) - np.array(pts[i]))
        assert float(WALLS.clearance(path).min()) >= r * (1 - 1e-6)


def test_a_body_pushing_into_another_stops_short():
    a = Proposal(0, (0.0, 2.0), lambda f: (f * 1.0, 2.0), 1.0, False)
    out = resolve([a], {1: (0.6, 2.0)}, 0.25, WALLS)
    f, end = out[0]
    assert f < 1.0 and math.hypot(end[0] - 0.6, end[1] - 2.0) >= 0.5


def test_a_move_into_a_wall_slides_along_it():
    """A robot next to the square's top wall, driving down-right, slides right."""
    r = 0.2
    start = (0.0, 0.5 + r)
    d = (0.1, -0.1)
    stopped = resolve([Proposal(0, start, _straight(start, d), math.hypot(*d), True)], {}, r, WALLS)
    slid = resolve([Proposal(0, start, _straight(start, d), math.hypot(*d), True, d)], {}, r, WALLS)
    assert stopped[0][1] == start  # without its velocity the move just stops
    end = slid[0][1]
    assert end[0] == pytest.approx(0.1) and end[1] == pytest.approx(0.5 + r)


@st.composite
def huddles(draw):
    """A standing body with others packed round it (each within a step of touching) and a
    mover heading its way."""
    r = draw(st.floats(0.05, 0.3))
    body = draw(point)
    assume(max(abs(body[0]), abs(body[1])) >= 0.5 + r)
    assume(float(WALLS.clearance(np.array([body]))[0]) >= r)
    others: list[tuple[float, float]] = []
    for _ in range(draw(st.integers(1, 5))):
        a = draw(st.floats(0.0, 2.0 * math.pi))
        d = 2.0 * r + draw(st.floats(0.0, 0.15))
        q = (body[0] + d * math.cos(a), body[1] + d * math.sin(a))
        if all(math.hypot(q[0] - o[0], q[1] - o[1]) >= 2 * r for o in others):
            others.append(q)
    a = draw(st.floats(0.0, 2.0 * math.pi))
    mover = (body[0] + 3 * r * math.cos(a), body[1] + 3 * r * math.sin(a))
    return r, body, others, mover


@given(huddles())
@settings(max_examples=400, deadline=None)
def test_a_sidestep_keeps_clear_of_bodies_and_walls(huddle):
    """Whatever the huddle, a standing body's sidestep (if any) ends and sweeps a diameter from
    every other body and R from the walls (checked by sampling, independently of the code)."""
    r, at, others, mover = huddle
    body = Body(0, *at)
    got = sidestep(body, mover, at, 0.1, others, r, WALLS)
    if got is None:
        return
    assert math.hypot(got[0] - at[0], got[1] - at[1]) == pytest.approx(0.1)
    for q in others:
        assert sampled_min(at, got, q, q) >= 2 * r * (1 - 1e-6) - 1e-4
    seg = np.linspace(0, 1, 200)[:, None]
    path = np.array(at) + seg * (np.array(got) - np.array(at))
    assert float(WALLS.clearance(path).min()) >= r * (1 - 1e-6)


def test_a_standing_body_in_the_way_is_found_and_steps_across():
    r = 0.2
    standing = [Body(1, 1.0, 2.0), Body(2, 1.0, 3.0)]
    found = blockers((0.0, 2.0), (1.5, 2.0), standing, r)
    assert [b.rid for b in found] == [1]
    got = sidestep(standing[0], (0.0, 2.0), (1.5, 2.0), 0.1, [(1.0, 3.0)], r, WALLS)
    assert (
        got is not None and got[0] == pytest.approx(1.0) and abs(got[1] - 2.0) == pytest.approx(0.1)
    )
