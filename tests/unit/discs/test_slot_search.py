"""The slot search tests its candidates in batches (world/motion/disc/field.py): it must find
the slot, and the walk there, that the search one cell at a time finds (the reference below,
``find_slot`` as it was), on random crowds with lanes, sight lines and budgets."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from circumnav.world.geometry.layout import build_layout
from circumnav.world.maps.generators import generate
from circumnav.world.motion.disc.field import NoRoom, SlotField, _off_lanes

R = 0.3


def _field(kind: str, n: int, seed: int) -> SlotField:
    m = generate(kind, obstacles=n, seed=seed)
    return SlotField(build_layout(m.obstacles, m.boundary), R, R, 12)


FIELDS = [_field("grid", 9, 0), _field("random", 8, 2)]


def reference(f: SlotField, station, normal, taken, *, avoid=(), relaxed=False, lanes=None,
              see=None, through=(), budget=60_000):  # fmt: skip
    r = f.radius
    pitch, stand = 2.0 * r + f.gap, 3.0 * r + 0.5 * f.gap
    if relaxed:
        pitch, stand = 2.0 * r, 3.0 * r
    walk = r + 0.5 * f.cell
    others = np.asarray(list(taken), dtype=np.float64).reshape(-1, 2)
    passing = np.vstack([others, np.asarray(list(avoid), dtype=np.float64).reshape(-1, 2)])
    apart = np.vstack([passing, np.asarray(list(through), dtype=np.float64).reshape(-1, 2)])
    seed = f._seed(station, normal, walk)
    if seed is None:
        raise NoRoom("no free cell next to the station")
    parent = {seed: None}
    queue = deque([seed])
    visits = 0
    while queue and visits < budget:
        c = queue.popleft()
        visits += 1
        p = f.centre(c)
        away = math.hypot(p[0] - station[0], p[1] - station[1]) >= pitch + r
        if (
            f.clear[c] >= stand
            and away
            and f._apart(p, apart, pitch)
            and (relaxed or _off_lanes(p, lanes, pitch))
            and f._sees(p, see)
        ):
            return p, f._walk(station, c, parent, walk, passing)
        for n in f._open_neighbours(c, parent, walk):
            if f._apart(f.centre(n), passing, 2.0 * r):
                parent[n] = c
                queue.append(n)
    raise NoRoom(f"no slot within {visits} cells of the station")


unit = st.floats(0.0, 1.0)


@given(
    st.sampled_from(range(len(FIELDS))),
    st.integers(0, 1_000),
    st.lists(st.tuples(unit, unit), max_size=25),
    st.lists(st.tuples(unit, unit, unit, unit), max_size=4),
    st.lists(st.tuples(unit, unit), max_size=4),
    st.booleans(),
    st.sampled_from([60_000, 4_000, 300, 20]),
    st.sampled_from([2.5, 8.0]),
)
@settings(max_examples=100, deadline=None)
def test_batched_search_finds_the_slot_of_the_plain_search(
    which, vertex, crowd, lanes, see, relaxed, budget, spread
):
    f = FIELDS[which]
    pts = f.walls.layout.points
    q = pts[vertex % len(pts)]
    # A station R off a wall vertex, away from its obstacle's centre.
    centre = pts[f.walls.owner == f.walls.owner[vertex % len(pts)]].mean(axis=0)
    nx, ny = q[0] - centre[0], q[1] - centre[1]
    n = math.hypot(nx, ny) or 1.0
    normal = (nx / n, ny / n)
    station = (float(q[0]) + R * normal[0], float(q[1]) + R * normal[1])

    def near(u, v):  # within spread / 2 of the station
        return (station[0] + spread * (u - 0.5), station[1] + spread * (v - 0.5))

    bodies = [near(u, v) for u, v in crowd]
    taken, through = bodies[::2], bodies[1::2]
    lane = (
        np.array([near(a, b) for a, b, _, _ in lanes]).reshape(-1, 2),
        np.array([near(c, d) for _, _, c, d in lanes]).reshape(-1, 2),
    )
    sight = np.array([station, *(near(u, v) for u, v in see)])
    kw = dict(lanes=lane, see=sight, through=through, relaxed=relaxed, budget=budget)
    try:
        want = reference(f, station, normal, taken, **kw)
    except NoRoom as e:
        try:
            f.find_slot(station, normal, taken, **kw)
        except NoRoom as got:
            assert str(got) == str(e)
            return
        raise AssertionError("the batched search found a slot the plain one did not") from None
    assert f.find_slot(station, normal, taken, **kw) == want
